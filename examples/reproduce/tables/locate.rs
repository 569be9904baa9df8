//! The search-against-grid tables (searching.md): per cell, the level
//! `locate` found (`thresholds.parquet`), the half level of the
//! 20-replicate grid (`report/breakdown.csv`, measure `sla`, memory length
//! 30, the default the searches keep) and, for the cells with the trust
//! region on, the independent dense reference's.

use super::data::{Csv, Row};
use super::format::{percent, sig, table, value};
use super::{Error, Outputs, root};

/// One comparison: the search, the grid, the reference, the noise column.
struct Noise {
    search: &'static str,
    grid: &'static str,
    reference: &'static str,
    column: &'static str,
}

const MOTOR: Noise = Noise {
    search: "locate_motor",
    grid: "breakdown_motor_overnight",
    reference: "locate_motor_reference",
    column: "noise.motor_unresolved/learner.exploration_std",
};
const COST: Noise = Noise {
    search: "locate_cost",
    grid: "breakdown_energy_overnight",
    reference: "locate_cost_reference",
    column: "noise.energy_multiplicative",
};

/// The grid's cells the searches keep (its default memory length).
const MEMORY_LENGTH: f64 = 30.0;
const DIGITS: usize = 3;

const RATE: &str = "learner.learning_rate";
const EXPLORATION: &str = "learner.exploration_std";
const TRUST: &str = "learner.trust_region";

/// An answer: where it says the level is, and its 95 % range (`None` where
/// open); `beyond`: past the highest level; `other`: no level (the text).
#[derive(Debug, Clone, PartialEq)]
enum Answer {
    Level { level: f64, low: Option<f64>, high: Option<f64> },
    Beyond { band_from: Option<f64> },
    Other(String),
}

/// A level with three significant digits, trailing zeros dropped ("4.9", "0.0602").
fn short(x: f64) -> String {
    let s = sig(x, DIGITS);
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// A sweep's tested range (lowest, highest) of the noise.
struct Range(f64, f64);

impl Answer {
    fn text(&self, range: &Range) -> String {
        match self {
            Answer::Level { level, low, high } => format!(
                "{} [{}, {}]",
                short(*level),
                low.map_or(format!("<{}", value(range.0)), short),
                high.map_or(format!(">{}", value(range.1)), short)
            ),
            Answer::Beyond { band_from: Some(x) } => {
                format!("beyond {} (band from {})", value(range.1), short(*x))
            }
            Answer::Beyond { band_from: None } => format!("beyond {}", value(range.1)),
            Answer::Other(t) => t.clone(),
        }
    }

    fn level(&self) -> Option<f64> {
        if let Answer::Level { level, .. } = self { Some(*level) } else { None }
    }

    /// The interval it allows: its finite part (a range open above ends
    /// at the level; beyond has none), or (`open`) with what is open above
    /// taken to infinity.
    fn interval(&self, range: &Range, open: bool) -> Option<(f64, f64)> {
        match self {
            Answer::Level { level, low, high } => {
                Some((low.unwrap_or(range.0), high.unwrap_or(if open { f64::INFINITY } else { *level })))
            }
            Answer::Beyond { .. } if open => Some((range.1, f64::INFINITY)),
            Answer::Beyond { .. } | Answer::Other(_) => None,
        }
    }
}

/// `locate`'s answer in a cell.
fn searched(r: &Row) -> Result<Answer, Error> {
    let status = r.text("status")?;
    Ok(if status.starts_with("found") {
        Answer::Level { level: r.value("level")?, low: r.number("level_low")?, high: r.number("level_high")? }
    } else if status.starts_with("beyond") {
        Answer::Beyond { band_from: None }
    } else {
        Answer::Other(status.to_string())
    })
}

/// A grid's (or the reference's) answer in a cell (its `breakdown.csv` row).
fn gridded(r: &Row) -> Result<Answer, Error> {
    Ok(match r.text("status")? {
        "halves" => Answer::Level {
            level: r.value("half_level")?,
            low: r.number("half_level_low")?,
            high: r.number("half_level_high")?,
        },
        "beyond_tested_levels" => Answer::Beyond { band_from: r.number("half_level_low")? },
        _ => Answer::Other("not measurable".to_string()),
    })
}

/// Whether two answers agree: their ranges overlap, or both say beyond.
fn same(a: &Answer, b: &Answer, ra: &Range, rb: &Range) -> String {
    let overlap = |open: bool| match (a.interval(ra, open), b.interval(rb, open)) {
        (Some(x), Some(y)) => x.0 <= y.1 && y.0 <= x.1,
        _ => false,
    };
    match (a, b) {
        (Answer::Other(t), _) | (_, Answer::Other(t)) => format!("no: {t}"),
        (Answer::Beyond { .. }, Answer::Beyond { .. }) => "yes".to_string(),
        _ if overlap(false) => "yes".to_string(),
        _ if overlap(true) => "yes (range open above)".to_string(),
        _ => "no".to_string(),
    }
}

/// The `[locate]` range of a shipped search spec.
fn search_range(spec: &str) -> Result<Range, Error> {
    let path = root().join("sweeps").join(format!("{spec}.toml"));
    let text = std::fs::read_to_string(&path).map_err(|source| Error::Io { path: path.clone(), source })?;
    let v: toml::Table =
        toml::from_str(&text).map_err(|e| Error::Io { path: path.clone(), source: std::io::Error::other(e) })?;
    let r = v.get("locate").and_then(|l| l.get("range")).and_then(|r| r.as_array());
    let n = |i: usize| r.and_then(|r| r.get(i)).and_then(toml::Value::as_float);
    match (n(0), n(1)) {
        (Some(a), Some(b)) => Ok(Range(a, b)),
        _ => Err(Error::Column { path, column: "locate.range".into() }),
    }
}

/// A grid sweep: its breakdown, its aggregate and its tested range.
struct Grid {
    breakdown: Csv,
    aggregate: Csv,
    range: Range,
    memory: bool,
}

impl Grid {
    fn of(out: &Outputs, sweep: &str, column: &str, memory: bool) -> Result<Grid, Error> {
        let aggregate = out.report(sweep, "aggregate")?;
        let levels: Vec<f64> = aggregate.levels(column)?.into_iter().filter(|l| *l > 0.0).collect();
        let range = Range(levels.first().copied().unwrap_or(0.0), levels.last().copied().unwrap_or(0.0));
        Ok(Grid { breakdown: out.report(sweep, "breakdown")?, aggregate, range, memory })
    }

    fn cell(&self, rate: f64, exploration: f64, trust: f64) -> Vec<(&'static str, f64)> {
        let mut c = vec![(RATE, rate), (EXPLORATION, exploration), (TRUST, trust)];
        if self.memory {
            c.push(("learner.memory_length", MEMORY_LENGTH));
        }
        c
    }

    /// The cell's answer and its jobs.
    fn answer(&self, rate: f64, exploration: f64, trust: f64) -> Result<(Answer, f64), Error> {
        let cell = self.cell(rate, exploration, trust);
        let answer = gridded(&self.breakdown.one(&cell, &[("measure", "sla")])?)?;
        let rows = self.aggregate.matching(&cell)?;
        let mut jobs = 0.0;
        for r in &rows {
            jobs += r.value("n_jobs")?;
        }
        Ok((answer, jobs))
    }
}

/// The tested levels just below and above `level` ("levels 4–8").
fn around(levels: &[f64], level: f64) -> String {
    let below = levels.iter().copied().rfind(|l| *l <= level);
    let above = levels.iter().copied().find(|l| *l >= level);
    match (below, above) {
        (Some(a), Some(b)) => format!(" (levels {}–{})", value(a), value(b)),
        _ => String::new(),
    }
}

fn grid_table(out: &Outputs, noise: &Noise) -> Result<String, Error> {
    let search = out.thresholds(noise.search)?;
    let range = search_range(noise.search)?;
    let grid = Grid::of(out, noise.grid, noise.column, true)?;
    let levels = grid.aggregate.levels(noise.column)?;
    let rates = grid.breakdown.levels(RATE)?;
    let mut rows = Vec::new();
    let mut cells = Vec::new();
    for r in search.rows() {
        cells.push(((r.value(RATE)?, r.value(EXPLORATION)?, r.value(TRUST)?), r));
    }
    cells.sort_by(|a, b| (a.0.0, a.0.1, a.0.2).partial_cmp(&(b.0.0, b.0.1, b.0.2)).expect("finite cell values"));
    for ((rate, exploration, trust), r) in cells {
        if !rates.contains(&rate) {
            continue;
        }
        let found = searched(&r)?;
        let (g, jobs) = grid.answer(rate, exploration, trust)?;
        let around = g.level().map_or(String::new(), |l| around(&levels, l));
        rows.push(vec![
            value(rate),
            value(exploration),
            value(trust),
            found.text(&range),
            format!("{}{around}", g.text(&grid.range)),
            format!("{} / {}", r.value("jobs")?, jobs),
            same(&found, &g, &range, &grid.range),
        ]);
    }
    let header = [
        "learning rate",
        "exploration",
        "trust region",
        "locate: level [95 % range]",
        "grid: half level [95 % range] (tested levels around it)",
        "jobs locate / grid",
        "same answer",
    ];
    Ok(table(&header, &rows))
}

/// The error of `a` against the reference's level, and whether `a`'s
/// range covers it (blank where either has no level).
fn judged(a: &Answer, reference: &Answer) -> (String, String) {
    let (Some(level), Some(truth)) = (a.level(), reference.level()) else { return (String::new(), String::new()) };
    let Answer::Level { low, high, .. } = a else { return (String::new(), String::new()) };
    let covers = low.is_none_or(|l| l <= truth) && high.is_none_or(|h| truth <= h);
    (percent(level / truth - 1.0), if covers { "yes" } else { "no" }.to_string())
}

fn reference_table(out: &Outputs, noise: &Noise) -> Result<String, Error> {
    let search = out.thresholds(noise.search)?;
    let range = search_range(noise.search)?;
    let grid = Grid::of(out, noise.grid, noise.column, true)?;
    let reference = Grid::of(out, noise.reference, noise.column, false)?;
    let mut rows = Vec::new();
    for r in reference.breakdown.rows() {
        if r.text("measure")? != "sla" {
            continue;
        }
        let (rate, exploration, trust) = (r.value(RATE)?, r.value(EXPLORATION)?, r.value(TRUST)?);
        let truth = gridded(&r)?;
        let s = search.one(&[(RATE, rate), (EXPLORATION, exploration), (TRUST, trust)], &[])?;
        let found = searched(&s)?;
        let (g, jobs) = grid.answer(rate, exploration, trust)?;
        let (se, sc) = judged(&found, &truth);
        let (ge, gc) = judged(&g, &truth);
        rows.push(vec![
            value(rate),
            value(exploration),
            truth.text(&reference.range),
            found.text(&range),
            s.value("jobs")?.to_string(),
            se,
            sc,
            g.text(&grid.range),
            jobs.to_string(),
            ge,
            gc,
        ]);
    }
    let header = [
        "learning rate",
        "exploration",
        "reference [95 %]",
        "search [95 %]",
        "jobs",
        "error",
        "covers",
        "grid [95 %]",
        "jobs",
        "error",
        "covers",
    ];
    Ok(table(&header, &rows))
}

pub fn motor_grid(out: &Outputs) -> Result<String, Error> {
    grid_table(out, &MOTOR)
}

pub fn cost_grid(out: &Outputs) -> Result<String, Error> {
    grid_table(out, &COST)
}

pub fn motor_reference(out: &Outputs) -> Result<String, Error> {
    reference_table(out, &MOTOR)
}

pub fn cost_reference(out: &Outputs) -> Result<String, Error> {
    reference_table(out, &COST)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_agree_where_their_ranges_overlap() {
        let (r, g) = (Range(0.125, 8.0), Range(0.0625, 8.0));
        let level = |level, low, high| Answer::Level { level, low, high };
        assert_eq!(same(&level(4.9, Some(0.139), None), &level(5.13, Some(0.06), None), &r, &g), "yes");
        assert_eq!(
            same(&level(2.18, Some(1.24), None), &Answer::Beyond { band_from: None }, &r, &g),
            "yes (range open above)"
        );
        assert_eq!(same(&level(3.0, Some(2.9), Some(3.1)), &level(3.5, Some(3.4), Some(3.6)), &r, &g), "no");
        assert_eq!(
            same(&Answer::Other("too many falls".into()), &level(3.5, None, None), &r, &g),
            "no: too many falls"
        );
        assert_eq!(
            judged(&level(4.13, Some(2.72), Some(7.93)), &level(4.48, None, None)),
            ("-8 %".to_string(), "yes".to_string())
        );
        let beyond = |band_from| Answer::Beyond { band_from };
        assert_eq!(same(&beyond(None), &beyond(Some(2.5)), &r, &g), "yes");
        assert_eq!([short(4.9012), short(6.0), short(0.06017), short(2.7996)], ["4.9", "6", "0.0602", "2.8"]);
    }
}
