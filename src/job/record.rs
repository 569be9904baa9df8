//! The record of one stride, and the one list of its columns: the names a
//! trace writes (`biped::trace`), the names of the golden data
//! (`reference`), and how to read each from a record: its kind and its
//! values in the tables' one type system (`export::cell`).

use crate::export::{Cell, ColumnKind};
use crate::model::SetPoints;

/// Everything about one stride a user may want to plot.
#[derive(Debug, Clone, PartialEq)]
pub struct StrideRecord {
    /// 1-based stride number.
    pub stride: u32,
    pub t_start: f64,
    pub t_end: f64,
    /// Belt speeds at the stride's start.
    pub belt1: f64,
    pub belt2: f64,
    /// `p` as tried (with exploration) and `p_good` after its update.
    pub p_tried: SetPoints,
    pub p_good: SetPoints,
    /// `J` and `J_hat`.
    pub objective: f64,
    pub objective_measured: f64,
    pub energy_rate: f64,
    /// `E_step` of each step.
    pub step_energy: [f64; 2],
    /// Push-off angles actually reached, odd and even step.
    pub theta_end: [f64; 2],
    /// Step lengths `2 sin(theta_end)`, odd and even step.
    pub step_length: [f64; 2],
    /// Stance times (push-off to push-off; NaN for the first stride's odd step).
    pub stance_time: [f64; 2],
    /// Midstance-to-midstance durations.
    pub step_time: [f64; 2],
    /// Push-off (= heel-strike) times.
    pub t_pushoff: [f64; 2],
    /// Step length and step time asymmetry (docs/model.md §8).
    pub step_length_asymmetry: f64,
    pub step_time_asymmetry: f64,
    /// Midstance state before and after the stride (true, not sensed).
    pub state_before: [f64; 5],
    pub state_after: [f64; 5],
    /// Gradient estimate after this stride's model update, and its norm.
    pub gradient: [f64; 8],
    pub gradient_norm: f64,
    /// RMS residuals of the fit (NaN without a fit).
    pub cost_residual: f64,
    pub dynamics_residual: f64,
    /// The fit failed this stride (rank deficiency, singular dynamics).
    pub fit_failed: bool,
    /// Memory: prediction used, its energy, the cosine `c` (NaN where
    /// undefined) and the weight of the pull towards it.
    pub memory_control: SetPoints,
    pub memory_energy: f64,
    pub memory_cosine: f64,
    pub memory_weight: f64,
    /// Whether the trust region cut this stride's step.
    pub trust_region_clipped: bool,
    /// The context used in this stride.
    pub context: [f64; 2],
    /// The time-periodic exoskeleton's pulse phase at the stride's first
    /// midstance, in [0, 1) (NaN where the pulse does not act).
    pub pulse_phase: f64,
    /// Gradient checks (`analysis.gradient_check_every`): the norm of the
    /// true steady-state gradient and its cosine with the learner's
    /// estimate (NaN on strides without a check).
    pub true_gradient_norm: f64,
    pub gradient_cosine: f64,
}

type Getter = Box<dyn Fn(&StrideRecord) -> Cell + Send + Sync>;

/// One column of the per-stride record.
pub struct RecordColumn {
    /// The trace column's name (listed in docs/guide/src/output.md).
    pub name: String,
    /// The same quantity's column in the golden data, if it has one.
    pub golden: Option<String>,
    pub kind: ColumnKind,
    get: Getter,
}

impl RecordColumn {
    /// This column's value in `r`.
    pub fn get(&self, r: &StrideRecord) -> Cell {
        (self.get)(r)
    }
}

impl std::fmt::Debug for RecordColumn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordColumn").field("name", &self.name).field("golden", &self.golden).finish()
    }
}

fn col(
    name: &str,
    golden: Option<&str>,
    kind: ColumnKind,
    get: impl Fn(&StrideRecord) -> Cell + Send + Sync + 'static,
) -> RecordColumn {
    RecordColumn { name: name.to_string(), golden: golden.map(str::to_string), kind, get: Box::new(get) }
}

/// A float column read by `get(r)[k]` (`k` fixed).
fn at<const N: usize>(name: &str, golden: Option<&str>, k: usize, get: fn(&StrideRecord) -> [f64; N]) -> RecordColumn {
    col(name, golden, ColumnKind::F64, move |r| Cell::F64(get(r)[k]))
}

fn f64_col(name: &str, golden: Option<&str>, get: fn(&StrideRecord) -> f64) -> RecordColumn {
    col(name, golden, ColumnKind::F64, move |r| Cell::F64(get(r)))
}

fn bool_col(name: &str, get: fn(&StrideRecord) -> bool) -> RecordColumn {
    col(name, None, ColumnKind::Bool, move |r| Cell::Bool(get(r)))
}

/// `prefix_1 .. prefix_8` (golden `golden1 .. golden8`) of an 8-vector.
fn eight(out: &mut Vec<RecordColumn>, prefix: &str, golden: Option<&str>, get: fn(&StrideRecord) -> [f64; 8]) {
    for k in 0..8 {
        let g = golden.map(|g| format!("{g}{}", k + 1));
        out.push(at(&format!("{prefix}_{}", k + 1), g.as_deref(), k, get));
    }
}

/// The midstance state's five components, `{component}_{when}` (golden `{golden}1..5`).
fn state(out: &mut Vec<RecordColumn>, when: &str, golden: &str, get: fn(&StrideRecord) -> [f64; 5]) {
    for (k, s) in ["theta", "theta_dot", "y_foot", "sum_y", "v_swing"].into_iter().enumerate() {
        let g = format!("{golden}{}", k + 1);
        out.push(at(&format!("{s}_{when}"), Some(&g), k, get));
    }
}

fn build() -> Vec<RecordColumn> {
    let mut c = vec![
        col("stride", Some("stride"), ColumnKind::U32, |r| Cell::U32(r.stride)),
        f64_col("t_start", Some("t_start"), |r| r.t_start),
        f64_col("t_end", Some("t_end"), |r| r.t_end),
        f64_col("belt1", None, |r| r.belt1),
        f64_col("belt2", None, |r| r.belt2),
    ];
    eight(&mut c, "p_tried", Some("p_tried"), |r| r.p_tried.0);
    eight(&mut c, "p_good", Some("p_good"), |r| r.p_good.0);
    c.push(f64_col("objective", Some("objective_true"), |r| r.objective));
    c.push(f64_col("objective_measured", Some("objective_measured"), |r| r.objective_measured));
    c.push(f64_col("energy_rate", Some("energy_rate"), |r| r.energy_rate));
    for (k, step) in ["odd", "even"].into_iter().enumerate() {
        let n = k + 1;
        c.push(at(&format!("step_energy_{step}"), Some(&format!("emet{n}")), k, |r| r.step_energy));
        c.push(at(&format!("theta_end_{step}"), Some(&format!("theta_end{n}")), k, |r| r.theta_end));
        c.push(at(&format!("step_length_{step}"), None, k, |r| r.step_length));
        c.push(at(&format!("stance_time_{step}"), None, k, |r| r.stance_time));
        c.push(at(&format!("step_time_{step}"), Some(&format!("t_step{n}")), k, |r| r.step_time));
        c.push(at(&format!("t_pushoff_{step}"), None, k, |r| r.t_pushoff));
    }
    c.push(f64_col("step_length_asymmetry", None, |r| r.step_length_asymmetry));
    c.push(f64_col("step_time_asymmetry", None, |r| r.step_time_asymmetry));
    state(&mut c, "before", "state_before", |r| r.state_before);
    state(&mut c, "after", "state_after", |r| r.state_after);
    eight(&mut c, "gradient", Some("gradient"), |r| r.gradient);
    c.push(f64_col("gradient_norm", None, |r| r.gradient_norm));
    c.push(f64_col("cost_residual", None, |r| r.cost_residual));
    c.push(f64_col("dynamics_residual", None, |r| r.dynamics_residual));
    c.push(bool_col("fit_failed", |r| r.fit_failed));
    eight(&mut c, "memory_control", Some("memory_control"), |r| r.memory_control.0);
    c.push(f64_col("memory_energy", Some("memory_energy"), |r| r.memory_energy));
    c.push(f64_col("memory_cosine", Some("memory_cosine"), |r| r.memory_cosine));
    c.push(f64_col("memory_weight", None, |r| r.memory_weight));
    c.push(bool_col("trust_region_clipped", |r| r.trust_region_clipped));
    c.push(f64_col("context1", Some("context1"), |r| r.context[0]));
    c.push(f64_col("context2", Some("context2"), |r| r.context[1]));
    c.push(f64_col("pulse_phase", None, |r| r.pulse_phase));
    c.push(f64_col("true_gradient_norm", None, |r| r.true_gradient_norm));
    c.push(f64_col("gradient_cosine", None, |r| r.gradient_cosine));
    c
}

/// Every column of the stride record, in the traces' order.
pub fn record_columns() -> &'static [RecordColumn] {
    static COLUMNS: std::sync::OnceLock<Vec<RecordColumn>> = std::sync::OnceLock::new();
    COLUMNS.get_or_init(build)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_names_are_unique_and_the_golden_ones_too() {
        let cols = record_columns();
        let mut names: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
        let n = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), n);
        let mut golden: Vec<&str> = cols.iter().filter_map(|c| c.golden.as_deref()).collect();
        let g = golden.len();
        golden.sort_unstable();
        golden.dedup();
        assert_eq!(golden.len(), g);
        assert_eq!(cols[0].name, "stride");
        // Each column's kind is the kind of the value it reads.
        let mut config = crate::config::Config::default();
        config.protocol.strides = Some(3);
        let (_, records) = crate::job::Job::new(config).unwrap().run_recorded(3);
        for c in cols {
            assert_eq!(Some(c.kind), c.get(&records[0]).kind(), "{}", c.name);
        }
        assert!(cols.iter().any(|c| c.name == "theta_dot_after" && c.golden.as_deref() == Some("state_after2")));
        assert!(cols.iter().any(|c| c.name == "step_energy_even" && c.golden.as_deref() == Some("emet2")));
    }
}
