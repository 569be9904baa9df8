//! Per-stride traces as Parquet: one typed column per recorded quantity
//! (arrays split into numbered columns), the configuration in the metadata.

use super::{Column, Table};
use crate::job::StrideRecord;

/// Key of the configuration (TOML) in a trace's key-value metadata.
pub const CONFIG_KEY: &str = "gaitsweep.config";

/// The trace of one job as a table (column names are listed in the README).
pub fn trace_table(records: &[StrideRecord]) -> Table {
    let mut t = Table::default();
    let f = |g: &dyn Fn(&StrideRecord) -> f64| Column::F64(records.iter().map(g).collect());
    let b = |g: &dyn Fn(&StrideRecord) -> bool| Column::Bool(records.iter().map(g).collect());
    t.push("stride", Column::U32(records.iter().map(|r| r.stride).collect()));
    t.push("t_start", f(&|r| r.t_start));
    t.push("t_end", f(&|r| r.t_end));
    t.push("belt1", f(&|r| r.belt1));
    t.push("belt2", f(&|r| r.belt2));
    for k in 0..8 {
        t.push(format!("p_tried_{}", k + 1), f(&|r| r.p_tried[k]));
    }
    for k in 0..8 {
        t.push(format!("p_good_{}", k + 1), f(&|r| r.p_good[k]));
    }
    t.push("objective", f(&|r| r.objective));
    t.push("objective_measured", f(&|r| r.objective_measured));
    t.push("energy_rate", f(&|r| r.energy_rate));
    let steps = ["odd", "even"];
    for (k, s) in steps.iter().enumerate() {
        t.push(format!("step_energy_{s}"), f(&|r| r.step_energy[k]));
        t.push(format!("theta_end_{s}"), f(&|r| r.theta_end[k]));
        t.push(format!("step_length_{s}"), f(&|r| r.step_length[k]));
        t.push(format!("stance_time_{s}"), f(&|r| r.stance_time[k]));
        t.push(format!("step_time_{s}"), f(&|r| r.step_time[k]));
        t.push(format!("t_pushoff_{s}"), f(&|r| r.t_pushoff[k]));
    }
    t.push("step_length_asymmetry", f(&|r| r.step_length_asymmetry));
    t.push("step_time_asymmetry", f(&|r| r.step_time_asymmetry));
    let state = ["theta", "theta_dot", "y_foot", "sum_y", "v_swing"];
    for (k, s) in state.iter().enumerate() {
        t.push(format!("{s}_before"), f(&|r| r.state_before[k]));
    }
    for (k, s) in state.iter().enumerate() {
        t.push(format!("{s}_after"), f(&|r| r.state_after[k]));
    }
    for k in 0..8 {
        t.push(format!("gradient_{}", k + 1), f(&|r| r.gradient[k]));
    }
    t.push("gradient_norm", f(&|r| r.gradient_norm));
    t.push("cost_residual", f(&|r| r.cost_residual));
    t.push("dynamics_residual", f(&|r| r.dynamics_residual));
    t.push("fit_failed", b(&|r| r.fit_failed));
    for k in 0..8 {
        t.push(format!("memory_control_{}", k + 1), f(&|r| r.memory_control[k]));
    }
    t.push("memory_energy", f(&|r| r.memory_energy));
    t.push("memory_cosine", f(&|r| r.memory_cosine));
    t.push("memory_weight", f(&|r| r.memory_weight));
    t.push("trust_region_clipped", b(&|r| r.trust_region_clipped));
    t.push("context1", f(&|r| r.context[0]));
    t.push("context2", f(&|r| r.context[1]));
    t.push("pulse_phase", f(&|r| r.pulse_phase));
    t.push("true_gradient_norm", f(&|r| r.true_gradient_norm));
    t.push("gradient_cosine", f(&|r| r.gradient_cosine));
    t
}
