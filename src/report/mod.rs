//! `gaitsweep report DIR`: statistics and figures from a sweep's summary
//! (and traces): per-cell means with 95 % confidence intervals, learning
//! relative to the noise-free cell, the unresolved-noise level at which
//! learning halves, and figures (plotters, SVG and PNG).

pub mod figures;
pub mod stats;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::export::{Column, Table, read_parquet, write_parquet};
use crate::sweep::store::{Manifest, Store};
use stats::{MeanCi, crossing, mean_ci};

/// Options of `gaitsweep report`.
#[derive(Debug, Clone, Default)]
pub struct ReportOptions {
    /// The swept path (or `path/of` multiplier column) that is the
    /// unresolved noise; by default the first swept `noise.*` axis that
    /// includes 0.
    pub noise: Option<String>,
    /// The learning-rate axis (default `learner.learning_rate`).
    pub rate: Option<String>,
    /// Cells for the learning curves: swept column = value conditions (all
    /// must hold); by default replicate 0 without and with the most noise.
    pub curves: Vec<(String, f64)>,
}

/// Errors of a report; all are the user's input.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ReportError(pub String);

/// The two measures of how well learning worked in a job: the change of
/// step length asymmetry and the energy reduction over the adaptation phase.
pub const MEASURES: [(&str, &str); 2] = [
    ("sla", "change of step length asymmetry over the adaptation phase"),
    ("energy", "energy-rate reduction over the adaptation phase"),
];

/// One group's breakdown: where relative learning falls to one half.
#[derive(Debug, Clone, PartialEq)]
pub struct Breakdown {
    pub measure: String,
    /// The group: every swept value but the noise's.
    pub group: Vec<(String, f64)>,
    /// Absolute learning in the noise-free cell.
    pub noise_free: MeanCi,
    /// Noise level at half of the noise-free learning, and its 95 % range
    /// (from the confidence band); None beyond the tested levels.
    pub half: Option<f64>,
    pub half_low: Option<f64>,
    pub half_high: Option<f64>,
}

/// What a report produced.
#[derive(Debug, Clone, Default)]
pub struct Report {
    pub files: Vec<PathBuf>,
    pub breakdown: Vec<Breakdown>,
    pub noise_axis: Option<String>,
    pub notes: Vec<String>,
}

/// Figures per measure at most (one per combination of the other axes).
const MAX_FIGURE_GROUPS: usize = 8;

fn err(m: impl Into<String>) -> ReportError {
    ReportError(m.into())
}

/// Sort keys of numbers, NaN last.
fn cmp_keys(a: &[f64], b: &[f64]) -> std::cmp::Ordering {
    for (x, y) in a.iter().zip(b) {
        match x.total_cmp(y) {
            std::cmp::Ordering::Equal => continue,
            o => return o,
        }
    }
    std::cmp::Ordering::Equal
}

/// Compact number formatting for labels.
pub fn fmt_num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.abs() < 1e-3 || x.abs() >= 1e4 {
        let s = format!("{x:.2e}");
        // 1.00e-4 -> 1e-4, 2.50e-4 -> 2.5e-4
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        format!("{m}e{e}")
    } else {
        let s = format!("{x:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

struct Data {
    table: Table,
    swept: Vec<String>,
    rows: usize,
    ok: Vec<bool>,
    replicate: Vec<f64>,
}

impl Data {
    fn load(dir: &Path) -> Result<(Data, Manifest), ReportError> {
        let store = Store::new(dir);
        let manifest = store
            .read_manifest()
            .map_err(|e| err(e.to_string()))?
            .ok_or_else(|| err(format!("{}: no manifest.json; not a gaitsweep sweep folder", dir.display())))?;
        let path = store.summary_path();
        if !path.exists() {
            return Err(err(format!(
                "{}: no summary.parquet yet; run `gaitsweep merge {}` first",
                dir.display(),
                dir.display()
            )));
        }
        let (table, _) = read_parquet(&path).map_err(|e| err(format!("{}: {e}", path.display())))?;
        let names: Vec<&str> = manifest.schema.iter().map(|c| c.name.as_str()).collect();
        let (a, b) = match (names.iter().position(|n| *n == "seed"), names.iter().position(|n| *n == "status")) {
            (Some(a), Some(b)) => (a, b),
            _ => return Err(err(format!("{}: not a gaitsweep summary", path.display()))),
        };
        let swept: Vec<String> = names[a + 1..b].iter().map(|s| s.to_string()).collect();
        let rows = table.rows();
        let ok = match table.get("status") {
            Some(Column::Str(v)) => v.iter().map(|s| s == "ok").collect(),
            _ => return Err(err(format!("{}: no status column", path.display()))),
        };
        let replicate = table.numbers("replicate").ok_or_else(|| err("no replicate column"))?;
        Ok((Data { table, swept, rows, ok, replicate }, manifest))
    }

    fn col(&self, name: &str) -> Vec<f64> {
        self.table.numbers(name).unwrap_or_else(|| vec![f64::NAN; self.rows])
    }
}

/// Builds the report of the sweep in `dir` into `dir/report/`.
pub fn report(dir: &Path, opts: &ReportOptions) -> Result<Report, ReportError> {
    let (data, manifest) = Data::load(dir)?;
    let out = dir.join("report");
    std::fs::create_dir_all(out.join("figures")).map_err(|e| err(format!("{}: {e}", out.display())))?;
    let mut rep = Report::default();
    if data.rows == 0 {
        return Err(err(format!("{}: the summary has no rows", dir.display())));
    }

    // The noise axis, and the swept columns that vary with it.
    let noise = match &opts.noise {
        Some(n) => {
            if !data.swept.contains(n) {
                return Err(err(format!("--noise {n}: not a swept column (swept: {})", data.swept.join(", "))));
            }
            Some(n.clone())
        }
        None => data
            .swept
            .iter()
            .find(|c| c.starts_with("noise.") && c.contains('/'))
            .or_else(|| data.swept.iter().find(|c| c.starts_with("noise.") && data.col(c).contains(&0.0)))
            .cloned(),
    };
    let rate = opts.rate.clone().unwrap_or_else(|| "learner.learning_rate".into());
    if opts.rate.is_some() && !data.swept.contains(&rate) {
        return Err(err(format!("--rate {rate}: not a swept column (swept: {})", data.swept.join(", "))));
    }
    let tied: Vec<String> = match &noise {
        Some(n) => {
            let nv = data.col(n);
            data.swept
                .iter()
                .filter(|c| *c != n)
                .filter(|c| {
                    // The path behind a multiplier, and columns zipped with the noise.
                    if let Some((path, _)) = n.split_once('/')
                        && *c == path
                    {
                        return true;
                    }
                    let cv = data.col(c);
                    let varies = cv.iter().any(|x| *x != cv[0]);
                    let mut by_noise: Vec<(f64, f64)> = Vec::new();
                    for (a, b) in nv.iter().zip(&cv) {
                        match by_noise.iter().find(|(k, _)| k == a) {
                            Some((_, v)) if v != b => return false,
                            Some(_) => {}
                            None => by_noise.push((*a, *b)),
                        }
                    }
                    varies && c.starts_with("noise.")
                })
                .cloned()
                .collect()
        }
        None => Vec::new(),
    };
    rep.noise_axis = noise.clone();
    for (c, _) in &opts.curves {
        if !data.swept.contains(c) && c != "replicate" {
            return Err(err(format!(
                "--curve {c}=...: not a swept column (swept: {}, or replicate)",
                data.swept.join(", ")
            )));
        }
    }

    // Learning measures per job (ok jobs only).
    let split = manifest.schema.iter().find_map(|c| c.name.strip_suffix(".sla_tau").map(str::to_string));
    let measures: Vec<(String, Vec<f64>)> = match &split {
        Some(s) => {
            let (late, early) = (data.col(&format!("{s}.sla_late")), data.col(&format!("{s}.sla_early")));
            let energy = data.col(&format!("{s}.energy_reduction"));
            let mask = |v: Vec<f64>| -> Vec<f64> {
                v.into_iter().zip(&data.ok).map(|(x, ok)| if *ok { x } else { f64::NAN }).collect()
            };
            vec![
                ("sla".into(), mask(late.iter().zip(&early).map(|(l, e)| l - e).collect())),
                ("energy".into(), mask(energy)),
            ]
        }
        None => {
            rep.notes.push("the protocol has no split phase: no learning measures, no breakdown".into());
            Vec::new()
        }
    };

    // Cells: every swept value; groups: every swept value but the noise's.
    let swept_vals: Vec<Vec<f64>> = data.swept.iter().map(|c| data.col(c)).collect();
    let key_of = |i: usize, skip: &dyn Fn(&str) -> bool| -> Vec<f64> {
        data.swept.iter().zip(&swept_vals).filter(|(c, _)| !skip(c)).map(|(_, v)| v[i]).collect()
    };
    let is_noise = |c: &str| noise.as_deref() == Some(c) || tied.iter().any(|t| t == c);
    let mut cells: Vec<Vec<f64>> = (0..data.rows).map(|i| key_of(i, &|_| false)).collect();
    cells.sort_by(|a, b| cmp_keys(a, b));
    cells.dedup_by(|a, b| cmp_keys(a, b).is_eq());
    let cell_rows: Vec<Vec<usize>> = cells
        .iter()
        .map(|k| (0..data.rows).filter(|&i| cmp_keys(&key_of(i, &|_| false), k).is_eq()).collect())
        .collect();

    // Relative learning: paired with the noise-free cell of the same group and replicate.
    let noise_col = noise.as_ref().map(|n| data.col(n));
    let mut relative: Vec<(String, Vec<f64>)> = Vec::new();
    if let Some(nv) = &noise_col {
        let mut zero_cells = 0;
        for (name, vals) in &measures {
            let mut base: BTreeMap<(Vec<u64>, u64), f64> = BTreeMap::new();
            for i in 0..data.rows {
                if nv[i] == 0.0 {
                    let g: Vec<u64> = key_of(i, &is_noise).iter().map(|x| x.to_bits()).collect();
                    base.insert((g, data.replicate[i].to_bits()), vals[i]);
                }
            }
            zero_cells = base.len();
            let rel = (0..data.rows)
                .map(|i| {
                    let g: Vec<u64> = key_of(i, &is_noise).iter().map(|x| x.to_bits()).collect();
                    base.get(&(g, data.replicate[i].to_bits())).map_or(f64::NAN, |b| vals[i] / b)
                })
                .collect();
            relative.push((format!("{name}_rel"), rel));
        }
        if zero_cells == 0 {
            rep.notes
                .push(format!("no cell has {} = 0: learning cannot be normalised", noise.as_deref().unwrap_or("")));
        }
    } else {
        rep.notes.push("no unresolved-noise axis (a swept noise.* path including 0): no breakdown".into());
    }

    // The aggregate table.
    let start = manifest.schema.iter().position(|c| c.name == "status_reason").map_or(0, |p| p + 1);
    let metrics: Vec<String> = manifest.schema[start..].iter().map(|c| c.name.clone()).collect();
    let mut agg = Table::default();
    for (j, c) in data.swept.iter().enumerate() {
        agg.push(c.clone(), Column::F64(cells.iter().map(|k| k[j]).collect()));
    }
    agg.push("n_jobs", Column::I64(cell_rows.iter().map(|r| r.len() as i64).collect()));
    agg.push("n_ok", Column::I64(cell_rows.iter().map(|r| r.iter().filter(|&&i| data.ok[i]).count() as i64).collect()));
    let mut add_stat = |name: &str, vals: &[f64]| {
        let s: Vec<MeanCi> = cell_rows.iter().map(|r| mean_ci(r.iter().map(|&i| vals[i]))).collect();
        agg.push(format!("{name}.mean"), Column::F64(s.iter().map(|m| m.mean).collect()));
        agg.push(format!("{name}.ci95"), Column::F64(s.iter().map(|m| m.half_width).collect()));
    };
    for (name, vals) in measures.iter().chain(&relative) {
        add_stat(&format!("learning_{name}"), vals);
    }
    for m in &metrics {
        let vals: Vec<f64> = data
            .col(m)
            .into_iter()
            .zip(&data.ok)
            .map(|(x, ok)| if *ok || m == "fell" { x } else { f64::NAN })
            .collect();
        add_stat(m, &vals);
    }
    let meta = vec![
        ("gaitsweep.report_of".to_string(), manifest.name.clone()),
        ("gaitsweep.sweep_spec".to_string(), manifest.spec.clone()),
        ("gaitsweep.version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
    ];
    let p = out.join("aggregate.parquet");
    write_parquet(&p, &agg, &meta).map_err(|e| err(format!("{}: {e}", p.display())))?;
    let c = out.join("aggregate.csv");
    agg.write_csv(&c).map_err(|e| err(format!("{}: {e}", c.display())))?;
    rep.files.extend([p, c]);

    // Breakdown: per group, relative learning against the noise level.
    let Some(nv) = noise_col else {
        learning_curves(dir, &data, &manifest, &rate, None, &opts.curves, &mut rep)?;
        write_notes(&out, &rep)?;
        return Ok(rep);
    };
    let noise_name = noise.clone().expect("with noise_col");
    let group_names: Vec<String> = data.swept.iter().filter(|c| !is_noise(c)).cloned().collect();
    let mut groups: Vec<Vec<f64>> = (0..data.rows).map(|i| key_of(i, &is_noise)).collect();
    groups.sort_by(|a, b| cmp_keys(a, b));
    groups.dedup_by(|a, b| cmp_keys(a, b).is_eq());
    let mut levels: Vec<f64> = nv.clone();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    // Per measure: each group's key and its points along the noise levels.
    type Curves = BTreeMap<String, Vec<(Vec<f64>, Vec<MeanCi>)>>;
    let mut curves: Curves = BTreeMap::new();
    for (name, rel) in &relative {
        let measure = name.trim_end_matches("_rel").to_string();
        let abs = &measures.iter().find(|(n, _)| *n == measure).expect("measure").1;
        for g in &groups {
            let in_group = |i: usize| cmp_keys(&key_of(i, &is_noise), g).is_eq();
            let points: Vec<MeanCi> = levels
                .iter()
                .map(|l| mean_ci((0..data.rows).filter(|&i| in_group(i) && nv[i] == *l).map(|i| rel[i])))
                .collect();
            let mean: Vec<f64> = points.iter().map(|p| p.mean).collect();
            // The low side of the band crosses first, the high side last.
            let low: Vec<f64> =
                points.iter().map(|p| if p.half_width.is_finite() { p.low() } else { p.mean }).collect();
            let high: Vec<f64> =
                points.iter().map(|p| if p.half_width.is_finite() { p.high() } else { p.mean }).collect();
            rep.breakdown.push(Breakdown {
                measure: measure.clone(),
                group: group_names.iter().cloned().zip(g.iter().copied()).collect(),
                noise_free: mean_ci((0..data.rows).filter(|&i| in_group(i) && nv[i] == 0.0).map(|i| abs[i])),
                half: crossing(&levels, &mean, 0.5),
                half_low: crossing(&levels, &low, 0.5),
                half_high: crossing(&levels, &high, 0.5),
            });
            curves.entry(measure.clone()).or_default().push((g.clone(), points));
        }
    }
    let mut bt = Table::default();
    bt.push("measure", Column::Str(rep.breakdown.iter().map(|b| b.measure.clone()).collect()));
    for (j, g) in group_names.iter().enumerate() {
        bt.push(g.clone(), Column::F64(rep.breakdown.iter().map(|b| b.group[j].1).collect()));
    }
    bt.push("noise_free_learning.mean", Column::F64(rep.breakdown.iter().map(|b| b.noise_free.mean).collect()));
    bt.push("noise_free_learning.ci95", Column::F64(rep.breakdown.iter().map(|b| b.noise_free.half_width).collect()));
    let opt = |f: fn(&Breakdown) -> Option<f64>| {
        Column::F64(rep.breakdown.iter().map(|b| f(b).unwrap_or(f64::NAN)).collect())
    };
    bt.push("half_level", opt(|b| b.half));
    bt.push("half_level_low", opt(|b| b.half_low));
    bt.push("half_level_high", opt(|b| b.half_high));
    bt.push("beyond_tested_levels", Column::Bool(rep.breakdown.iter().map(|b| b.half.is_none()).collect()));
    for ext in ["parquet", "csv"] {
        let p = out.join(format!("breakdown.{ext}"));
        if ext == "parquet" {
            write_parquet(&p, &bt, &meta).map_err(|e| err(format!("{}: {e}", p.display())))?;
        } else {
            bt.write_csv(&p).map_err(|e| err(format!("{}: {e}", p.display())))?;
        }
        rep.files.push(p);
    }

    // Figures.
    let rate_pos = group_names.iter().position(|g| *g == rate);
    let x_label = match noise_name.split_once('/') {
        Some((path, of)) => format!("{path} / {of} (ratio)"),
        None => match noise_name.as_str() {
            "noise.energy_multiplicative" => format!("{noise_name} (fraction of the cost)"),
            "noise.energy_additive" => format!("{noise_name} (cost units)"),
            _ => format!("{noise_name} (model units)"),
        },
    };
    for (measure, list) in &curves {
        let description = MEASURES.iter().find(|(m, _)| m == measure).map_or("", |(_, d)| d);
        // Figures per combination of the axes other than the rate.
        let mut others: Vec<Vec<f64>> = list.iter().map(|(g, _)| drop_at(g, rate_pos)).collect();
        others.sort_by(|a, b| cmp_keys(a, b));
        others.dedup_by(|a, b| cmp_keys(a, b).is_eq());
        if others.len() > MAX_FIGURE_GROUPS {
            rep.notes.push(format!(
                "{measure}: {} combinations of the other axes; figures for the first {MAX_FIGURE_GROUPS}",
                others.len()
            ));
        }
        for (fi, other) in others.iter().take(MAX_FIGURE_GROUPS).enumerate() {
            let other_names: Vec<&String> =
                group_names.iter().enumerate().filter(|(j, _)| Some(*j) != rate_pos).map(|(_, n)| n).collect();
            let suffix: String = other_names
                .iter()
                .zip(other)
                .map(|(n, v)| format!("{} = {}", short(n), fmt_num(*v)))
                .collect::<Vec<_>>()
                .join(", ");
            let mut series = Vec::new();
            let mut rates = Vec::new();
            let mut z = Vec::new();
            for (g, points) in list.iter().filter(|(g, _)| cmp_keys(&drop_at(g, rate_pos), other).is_eq()) {
                let r = rate_pos.map_or(f64::NAN, |p| g[p]);
                rates.push(r);
                z.push(points.iter().map(|p| p.mean).collect::<Vec<_>>());
                series.push(figures::Series {
                    label: if rate_pos.is_some() { format!("α = {}", fmt_num(r)) } else { "learning".into() },
                    x: levels.clone(),
                    y: points.iter().map(|p| p.mean).collect(),
                    y_low: Some(points.iter().map(|p| p.low()).collect()),
                    y_high: Some(points.iter().map(|p| p.high()).collect()),
                });
            }
            let axes = figures::Axes {
                title: format!(
                    "Learning vs unresolved noise ({description}){}",
                    if suffix.is_empty() { String::new() } else { format!("\n{suffix}") }
                ),
                x_label: x_label.clone(),
                y_label: "learning / noise-free learning".into(),
                log_x: true,
                log_y: false,
            };
            let stem = out.join("figures").join(format!("breakdown_{measure}_{fi}"));
            let v_lines =
                if noise_name.contains('/') { vec![(1.0, "noise = exploration".to_string())] } else { Vec::new() };
            figures::line_chart(&stem, &axes, &series, &[(0.5, "half of noise-free learning".into())], &v_lines)
                .map_err(|e| err(format!("{}: {e}", stem.display())))?;
            rep.files.extend([stem.with_extension("svg"), stem.with_extension("png")]);
            if rate_pos.is_some() {
                let stem = out.join("figures").join(format!("heatmap_{measure}_{fi}"));
                figures::heat_map(
                    &stem,
                    &format!(
                        "Relative learning ({measure}){}",
                        if suffix.is_empty() { String::new() } else { format!(", {suffix}") }
                    ),
                    &x_label,
                    "learning rate α",
                    "learning / noise-free learning",
                    &levels,
                    &rates,
                    &z,
                )
                .map_err(|e| err(format!("{}: {e}", stem.display())))?;
                rep.files.extend([stem.with_extension("svg"), stem.with_extension("png")]);
            }
        }
    }
    learning_curves(dir, &data, &manifest, &rate, Some(&noise_name), &opts.curves, &mut rep)?;
    write_notes(&out, &rep)?;
    Ok(rep)
}

fn drop_at(g: &[f64], pos: Option<usize>) -> Vec<f64> {
    g.iter().enumerate().filter(|(j, _)| Some(*j) != pos).map(|(_, v)| *v).collect()
}

/// The last part of a dotted path, for labels.
fn short(path: &str) -> &str {
    path.rsplit('.').next().unwrap_or(path)
}

/// Learning curves of step length and step time asymmetry for chosen cells
/// (replicate 0 of each learning rate, without and with the most noise, or
/// every traced cell of replicate 0 without a noise axis; at most 6), from
/// the traces.
fn learning_curves(
    dir: &Path,
    data: &Data,
    manifest: &Manifest,
    rate: &str,
    noise: Option<&str>,
    curves: &[(String, f64)],
    rep: &mut Report,
) -> Result<(), ReportError> {
    let out = dir.join("report");
    let traces = Store::new(dir).traces_path();
    if !traces.exists() {
        rep.notes.push("no traces in this sweep (output.traces): no learning curves".into());
        return Ok(());
    }
    let (t, _) = read_parquet(&traces).map_err(|e| err(format!("{}: {e}", traces.display())))?;
    let ids = match t.get("job_id") {
        Some(Column::Str(v)) => v.clone(),
        _ => return Err(err(format!("{}: no job_id column", traces.display()))),
    };
    let (stride, sla, sta) = (
        t.numbers("stride").unwrap_or_default(),
        t.numbers("step_length_asymmetry").unwrap_or_default(),
        t.numbers("step_time_asymmetry").unwrap_or_default(),
    );
    let t_start = t.numbers("t_start").unwrap_or_default();
    let job_ids = match data.table.get("job_id") {
        Some(Column::Str(v)) => v.clone(),
        _ => return Ok(()),
    };
    let nv = noise.map_or_else(|| vec![0.0; data.rows], |n| data.col(n));
    let rv = data.col(rate);
    let max_noise = nv.iter().cloned().filter(|x| x.is_finite()).fold(f64::NEG_INFINITY, f64::max);
    // Without a noise axis, label by every swept value that differs between the cells.
    let others: Vec<(String, Vec<f64>)> = data
        .swept
        .iter()
        .filter(|c| *c != rate && Some(c.as_str()) != noise)
        .map(|c| (short(c).to_string(), data.col(c)))
        .filter(|(_, v)| v.iter().any(|x| *x != v[0]))
        .collect();
    let conditions: Vec<(Vec<f64>, f64)> = curves.iter().map(|(c, v)| (data.col(c), *v)).collect();
    let wanted = |i: usize| {
        if conditions.is_empty() {
            data.replicate[i] == 0.0 && (nv[i] == 0.0 || nv[i] == max_noise)
        } else {
            conditions.iter().all(|(col, v)| (col[i] - v).abs() <= 1e-12 * v.abs().max(1e-300))
        }
    };
    let mut chosen: Vec<(String, String)> = Vec::new();
    for i in 0..data.rows {
        let traced = ids.iter().any(|id| *id == job_ids[i]);
        if traced && wanted(i) && chosen.len() < 6 {
            let mut label = if rv[i].is_finite() { format!("α = {}", fmt_num(rv[i])) } else { String::new() };
            if noise.is_some() {
                label += &format!(", noise = {}", fmt_num(nv[i]));
            } else {
                for (name, v) in &others {
                    label += &format!("{}{name} = {}", if label.is_empty() { "" } else { ", " }, fmt_num(v[i]));
                }
            }
            if !chosen.iter().any(|(_, l)| *l == label) {
                chosen.push((job_ids[i].clone(), label));
            }
        }
    }
    if chosen.is_empty() {
        rep.notes.push("no traced job matches the learning-curve cells: no learning curves".into());
        return Ok(());
    }
    let series_of = |vals: &[f64]| -> Vec<figures::Series> {
        chosen
            .iter()
            .map(|(id, label)| {
                let idx: Vec<usize> = (0..ids.len()).filter(|&k| ids[k] == *id).collect();
                figures::Series {
                    label: label.clone(),
                    x: idx.iter().map(|&k| stride[k]).collect(),
                    y: idx.iter().map(|&k| vals[k]).collect(),
                    y_low: None,
                    y_high: None,
                }
            })
            .collect()
    };
    // Phase bands in strides, from the first traced job's times.
    let base: crate::config::Config =
        toml::from_str(&manifest.base_config).map_err(|e| err(format!("manifest base_config: {e}")))?;
    let first: Vec<usize> = (0..ids.len()).filter(|&k| ids[k] == chosen[0].0).collect();
    let to_stride = |time: f64| first.iter().find(|&&k| t_start[k] >= time).map_or(f64::NAN, |&k| stride[k]);
    let phases: Vec<(f64, f64, String)> = base
        .protocol
        .spans()
        .iter()
        .map(|p| {
            (to_stride(p.start), to_stride(p.end).min(first.last().map_or(f64::NAN, |&k| stride[k])), p.label.clone())
        })
        .filter(|(a, b, _)| a.is_finite() && b.is_finite() && b > a)
        .collect();
    let stem = out.join("figures").join("learning_curves");
    figures::learning_curves(
        &stem,
        "Step length and step time asymmetry, replicate 0",
        "stride",
        "step length asymmetry",
        &series_of(&sla),
        "step time asymmetry",
        &series_of(&sta),
        &phases,
    )
    .map_err(|e| err(format!("{}: {e}", stem.display())))?;
    rep.files.extend([stem.with_extension("svg"), stem.with_extension("png")]);
    Ok(())
}

/// `report.md`: what was found, in words.
fn write_notes(out: &Path, rep: &Report) -> Result<(), ReportError> {
    let mut s = String::from("# gaitsweep report\n\n");
    if let Some(n) = &rep.noise_axis {
        s += &format!(
            "Unresolved noise axis: `{n}`. Learning is relative to the noise-free cell of the same group and replicate.\n\n"
        );
        s += "| measure | group | noise-free learning | half-learning noise level (95 % range) |\n| --- | --- | --- | --- |\n";
        for b in &rep.breakdown {
            let group: Vec<String> = b.group.iter().map(|(k, v)| format!("{} = {}", short(k), fmt_num(*v))).collect();
            let f = |x: Option<f64>| x.map_or("beyond".to_string(), fmt_num);
            s += &format!(
                "| {} | {} | {} ± {} | {} ({} – {}) |\n",
                b.measure,
                group.join(", "),
                fmt_num(b.noise_free.mean),
                fmt_num(b.noise_free.half_width),
                f(b.half),
                f(b.half_low),
                f(b.half_high)
            );
        }
    }
    for n in &rep.notes {
        s += &format!("\nNote: {n}\n");
    }
    let p = out.join("report.md");
    crate::export::write_atomic(&p, |f| std::io::Write::write_all(f, s.as_bytes()))
        .map_err(|e| err(format!("{}: {e}", p.display())))
}
