//! Per-phase switches of a protocol in model time (docs/model.md §7): whether
//! the exoskeletons act, and added leg mass.

/// One phase's switches, from `from` until `until`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchWindow {
    pub from: f64,
    pub until: f64,
    /// The exoskeleton torques act in this phase.
    pub exo: bool,
    /// Inertia ratio of leg 1 and leg 2 (>= 1; 1 = no added mass).
    pub inertia: [f64; 2],
}

/// The switches of every phase. When no phase switches the exoskeleton on,
/// the exoskeleton acts throughout (from its start time).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PhaseSwitches {
    pub windows: Vec<SwitchWindow>,
}

impl PhaseSwitches {
    fn at(&self, t: f64) -> Option<&SwitchWindow> {
        self.windows.iter().find(|w| t >= w.from && t < w.until)
    }

    /// Whether phases decide when the exoskeleton acts.
    pub fn exo_by_phase(&self) -> bool {
        self.windows.iter().any(|w| w.exo)
    }

    /// Whether the phases let the exoskeleton act on `[t, next change)`.
    pub fn exo_allowed(&self, t: f64) -> bool {
        !self.exo_by_phase() || self.at(t).is_some_and(|w| w.exo)
    }

    /// The first phase boundary after `t` where the exoskeleton switch changes.
    pub fn next_exo_change_after(&self, t: f64) -> Option<f64> {
        if !self.exo_by_phase() {
            return None;
        }
        let now = self.exo_allowed(t);
        let mut bounds: Vec<f64> = self.windows.iter().flat_map(|w| [w.from, w.until]).filter(|&b| b > t).collect();
        bounds.sort_by(f64::total_cmp);
        bounds.into_iter().find(|&b| self.exo_allowed(b) != now)
    }

    /// Inertia ratio of a leg (0 = leg 1) at time `t`.
    pub fn inertia(&self, leg: usize, t: f64) -> f64 {
        self.at(t).map_or(1.0, |w| w.inertia[leg])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exo_and_mass_follow_the_phases() {
        let s = PhaseSwitches {
            windows: vec![
                SwitchWindow { from: 0.0, until: 10.0, exo: false, inertia: [1.0, 1.0] },
                SwitchWindow { from: 10.0, until: 20.0, exo: true, inertia: [1.5, 1.0] },
                SwitchWindow { from: 20.0, until: 30.0, exo: true, inertia: [1.0, 1.0] },
                SwitchWindow { from: 30.0, until: 40.0, exo: false, inertia: [1.0, 1.0] },
            ],
        };
        assert!(!s.exo_allowed(5.0) && s.exo_allowed(10.0) && s.exo_allowed(25.0) && !s.exo_allowed(30.0));
        assert_eq!(s.next_exo_change_after(0.0), Some(10.0));
        assert_eq!(s.next_exo_change_after(12.0), Some(30.0));
        assert_eq!(s.next_exo_change_after(35.0), None);
        assert_eq!(s.inertia(0, 15.0), 1.5);
        assert_eq!(s.inertia(0, 25.0), 1.0);
        assert_eq!(s.inertia(1, 15.0), 1.0);
        assert!(PhaseSwitches::default().exo_allowed(3.0));
    }
}
