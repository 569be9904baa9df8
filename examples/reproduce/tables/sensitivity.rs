//! `sensitivity_sla` (designs.md): the Sobol' indices of the split's
//! learning over the shipped study's five factors, from
//! `sweeps/sensitivity.toml`'s `report/sensitivity.csv` (measure `sla`).

use super::format::table;
use super::{Error, Outputs};

pub fn sla(out: &Outputs) -> Result<String, Error> {
    let t = out.report("sensitivity", "sensitivity")?;
    let mut rows = Vec::new();
    let mut counts = None;
    for r in t.rows() {
        if r.text("measure")? != "sla" || !r.text("parameter_2")?.is_empty() {
            continue;
        }
        let (s1, st) = (r.value("S1")?, r.value("ST")?);
        let cells = vec![
            format!("`{}`", r.text("parameter")?),
            format!("{s1:.3} ± {:.3}", r.value("S1_conf")?),
            format!("{st:.3} ± {:.3}", r.value("ST_conf")?),
            format!("{:.3}", st - s1),
        ];
        rows.push((st, cells));
        let left_out = ["samples", "samples_dropped", "replicates_fallen", "replicates_failed"].map(|c| r.value(c));
        counts = Some(left_out);
    }
    rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    let rows: Vec<Vec<String>> = rows.into_iter().map(|(_, r)| r).collect();
    let mut text = table(&["factor", "S1 (95 %)", "ST (95 %)", "ST − S1"], &rows);
    if let Some([samples, dropped, fallen, failed]) = counts {
        text.push_str(&format!(
            "\n{} samples, {} left out; {} replicates fell, {} failed.\n",
            samples?, dropped?, fallen?, failed?
        ));
    }
    Ok(text)
}
