//! Morris trajectories for elementary effects, as SALib 1.6's
//! `SALib.sample.morris.sample(problem, N, num_levels)` builds them without
//! groups and without optimal trajectory selection (M. D. Morris,
//! "Factorial sampling plans for preliminary computational experiments",
//! Technometrics 33, 161-174, 1991).
//!
//! The grid has `p` levels `0, 1/(p-1), .., 1`; the jump is
//! `delta = p / (2 (p - 1))`. A trajectory is `D + 1` rows: a start `x*` with
//! each coordinate drawn from the lower half of the grid
//! (`linspace(0, 1 - delta, p / 2)`, in numpy's arithmetic), a random order
//! in which the parameters move and a random direction for each; a
//! parameter moving up starts at `x*_j` and ends at `x*_j + delta`, one
//! moving down starts at `x*_j + delta` and ends at `x*_j`. Row `k` has the
//! first `k` parameters of the order moved: this is SALib's
//! `B* = J x* + (delta/2) ((2 B P*^T - J) D* + J)`, the same numbers to the
//! bit (`x*_j` or `x*_j + delta`, one rounding).
//!
//! The draws come from ChaCha20 ([`Stream::Morris`]), not numpy's PCG64, so
//! the trajectories are not SALib's for any numpy seed; per trajectory they
//! are drawn in SALib's order: the order (a shuffle of `0..D`: parameter
//! `j` moves at step `order[j]`), then `D` directions, then `D` start
//! levels. Rows are in trajectory order: row `t (D + 1) + k` is row `k` of
//! trajectory `t`.

use super::draw::{Stream, below, shuffle, stream_rng};
use super::{Design, DesignError};

/// Most trajectories of a design.
pub const MAX_TRAJECTORIES: u64 = 1 << 30;

/// Most levels of the grid.
pub const MAX_LEVELS: u64 = 1 << 20;

/// One step of a trajectory: which parameter moves, and whether up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Move {
    pub parameter: usize,
    pub up: bool,
}

/// One trajectory: its start and, per parameter, its step and direction.
#[derive(Debug, Clone, PartialEq)]
struct Trajectory {
    /// `x*`: each parameter's lower level.
    start: Vec<f64>,
    /// The step (0-based) at which each parameter moves.
    step: Vec<usize>,
    /// Whether each parameter moves up.
    up: Vec<bool>,
}

/// A Morris design: `r` trajectories of `D + 1` rows on a `p`-level grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Morris {
    parameters: usize,
    levels: u64,
    delta: f64,
    trajectories: Vec<Trajectory>,
}

/// SALib's `_compute_delta`: the grid jump `p / (2 (p - 1))`.
pub fn grid_jump(levels: u64) -> f64 {
    levels as f64 / (2.0 * (levels as f64 - 1.0))
}

/// numpy's `linspace(0, stop, num)` for `num >= 1`: `k * step` with the
/// last value exactly `stop`.
fn linspace_from_zero(stop: f64, num: usize) -> Vec<f64> {
    if num == 1 {
        return vec![0.0];
    }
    let step = stop / (num - 1) as f64;
    let mut grid: Vec<f64> = (0..num).map(|k| k as f64 * step + 0.0).collect();
    grid[num - 1] = stop;
    grid
}

impl Morris {
    /// `trajectories` (`r >= 2`) trajectories of `parameters` parameters on a
    /// grid of `levels` (`p`, even, `>= 2`) levels, drawn from `seed`.
    pub fn new(parameters: usize, trajectories: u64, levels: u64, seed: u64) -> Result<Morris, DesignError> {
        Morris::check(parameters, trajectories, levels)?;
        let delta = grid_jump(levels);
        let grid = linspace_from_zero(1.0 - delta, (levels / 2) as usize);
        let mut rng = stream_rng(seed, Stream::Morris);
        let trajectories = (0..trajectories)
            .map(|_| {
                let mut step: Vec<usize> = (0..parameters).collect();
                shuffle(&mut rng, &mut step);
                let up: Vec<bool> = (0..parameters).map(|_| below(&mut rng, 2) == 1).collect();
                let start = (0..parameters).map(|_| grid[below(&mut rng, grid.len() as u64) as usize]).collect();
                Trajectory { start, step, up }
            })
            .collect();
        Ok(Morris { parameters, levels, delta, trajectories })
    }

    /// Checks the sizes [`Morris::new`] takes, without drawing the design.
    pub fn check(parameters: usize, trajectories: u64, levels: u64) -> Result<(), DesignError> {
        if parameters == 0 {
            return Err(DesignError::NoParameters);
        }
        if !(2..=MAX_TRAJECTORIES).contains(&trajectories) {
            return Err(DesignError::TrajectoriesOutOfRange { trajectories });
        }
        if !(2..=MAX_LEVELS).contains(&levels) || !levels.is_multiple_of(2) {
            return Err(DesignError::BadLevels { levels });
        }
        Ok(())
    }

    /// `p`, the number of grid levels.
    pub fn levels(&self) -> u64 {
        self.levels
    }

    /// `delta`, the grid jump.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// `r`, the number of trajectories.
    pub fn trajectories(&self) -> usize {
        self.trajectories.len()
    }

    /// The `D` steps of trajectory `t`, in order: step `k` goes from row
    /// `k` to row `k + 1` of the trajectory.
    pub fn moves(&self, t: usize) -> Vec<Move> {
        let tr = &self.trajectories[t];
        let mut moves = vec![Move { parameter: 0, up: true }; self.parameters];
        for (j, &k) in tr.step.iter().enumerate() {
            moves[k] = Move { parameter: j, up: tr.up[j] };
        }
        moves
    }
}

impl Design for Morris {
    fn parameters(&self) -> usize {
        self.parameters
    }

    fn rows(&self) -> usize {
        self.trajectories.len() * (self.parameters + 1)
    }

    fn unit_row(&self, row: usize, out: &mut [f64]) {
        let (t, k) = (row / (self.parameters + 1), row % (self.parameters + 1));
        let tr = &self.trajectories[t];
        for (j, o) in out.iter_mut().enumerate().take(self.parameters) {
            let moved = tr.step[j] < k;
            // Up: x* then x* + delta; down: x* + delta then x*.
            *o = if moved == tr.up[j] { tr.start[j] + self.delta } else { tr.start[j] };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(m: &Morris) -> Vec<Vec<f64>> {
        (0..m.rows())
            .map(|r| {
                let mut x = vec![0.0; m.parameters()];
                m.unit_row(r, &mut x);
                x
            })
            .collect()
    }

    #[test]
    fn each_step_moves_one_parameter_by_the_jump_as_its_move_says() {
        let m = Morris::new(5, 40, 6, 9).unwrap();
        let x = rows(&m);
        let delta = m.delta();
        assert_eq!(delta, 0.6);
        for t in 0..m.trajectories() {
            let moves = m.moves(t);
            let mut seen = [false; 5];
            for (k, mv) in moves.iter().enumerate() {
                let (a, b) = (&x[t * 6 + k], &x[t * 6 + k + 1]);
                for j in 0..5 {
                    if j == mv.parameter {
                        let d = if mv.up { b[j] - a[j] } else { a[j] - b[j] };
                        assert!((d - delta).abs() < 1e-15, "t {t} k {k}: {a:?} -> {b:?}");
                    } else {
                        assert_eq!(a[j], b[j]);
                    }
                }
                seen[mv.parameter] = true;
            }
            assert!(seen.iter().all(|s| *s), "every parameter moves once");
        }
    }

    #[test]
    fn values_lie_on_the_grid_and_use_all_levels() {
        let m = Morris::new(3, 200, 4, 1).unwrap();
        let levels = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0];
        let mut used = [0usize; 4];
        for x in rows(&m).iter().flatten() {
            let i = levels.iter().position(|l| (l - x).abs() < 1e-15).expect("on the grid");
            used[i] += 1;
        }
        assert!(used.iter().all(|u| *u > 100), "{used:?}");
        let dirs: usize = (0..200).flat_map(|t| m.moves(t)).filter(|mv| mv.up).count();
        assert!((250..350).contains(&dirs), "about half the moves go up: {dirs}");
    }

    #[test]
    fn numpys_linspace_ends_exactly_at_the_stop() {
        let g = linspace_from_zero(1.0 - grid_jump(8), 4);
        assert_eq!((g[0], g[3]), (0.0, 1.0 - grid_jump(8)));
        assert!((g[1] - 1.0 / 7.0).abs() < 1e-16 && (g[2] - 2.0 / 7.0).abs() < 1e-16, "{g:?}");
        assert_eq!(linspace_from_zero(0.0, 1), [0.0]);
    }

    #[test]
    fn the_seed_fixes_the_design_and_bad_sizes_are_errors() {
        assert_eq!(Morris::new(4, 10, 4, 3).unwrap(), Morris::new(4, 10, 4, 3).unwrap());
        assert_ne!(Morris::new(4, 10, 4, 3).unwrap(), Morris::new(4, 10, 4, 4).unwrap());
        assert_eq!(
            Morris::new(4, 10, 5, 3).unwrap_err().to_string(),
            "`design.levels` = 5: must be an even number from 2 to 1048576 (the grid jump levels/(2(levels-1)) pairs \
             each level of the lower half with one of the upper half)"
        );
        assert!(Morris::new(4, 10, 0, 3).is_err());
        assert_eq!(
            Morris::new(4, 1, 4, 3).unwrap_err().to_string(),
            "`design.trajectories` = 1: must be at least 2 (sigma is a standard deviation over trajectories) and at \
             most 1073741824"
        );
        let two = Morris::new(2, 3, 2, 0).unwrap();
        assert!(rows(&two).iter().flatten().all(|x| *x == 0.0 || *x == 1.0));
    }
}
