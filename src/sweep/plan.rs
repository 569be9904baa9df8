//! Planning: the deterministic expansion of a spec into jobs, their stable
//! ids and seeds, and shards.
//!
//! Order: the product of the factors (grid axes in the order written, then
//! zip groups), the last factor varying fastest, and within each cell the
//! replicates 0, 1, ... A job's id is a hash of its canonical swept values
//! and its replicate (adding a value to an axis renumbers nothing); its seed
//! depends on the master seed and the replicate only, so all cells of a
//! replicate share their noise draws.

use sha2::{Digest, Sha256};

use super::Model;
use super::spec::{Factor, SweepSpec, TraceMode, factors};

/// Above this many jobs, `run` and `plan` want `--yes`.
pub const MAX_JOBS_WITHOUT_YES: usize = 1_000_000;

/// One job of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct JobSpec {
    /// Position in the plan (0-based).
    pub index: usize,
    /// Stable id: 16 hex digits.
    pub id: String,
    pub replicate: u32,
    pub seed: u64,
    /// Every swept path and its (canonical, final) value.
    pub assignments: Vec<(String, toml::Value)>,
    /// For axes given as multiples of another path: (path, multiplier).
    pub multipliers: Vec<(String, f64)>,
    /// Whether this job keeps its per-stride trace.
    pub traced: bool,
}

/// A sweep expanded into jobs.
#[derive(Debug, Clone)]
pub struct Plan {
    pub name: String,
    pub factors: Vec<Factor>,
    pub replicates: u32,
    pub master_seed: u64,
    pub jobs: Vec<JobSpec>,
    /// Swept paths in column order, and the paths given as multiples.
    pub swept: Vec<String>,
    pub multiple_paths: Vec<(String, String)>,
    pub trace_every: usize,
}

/// The seed of replicate `r`: SplitMix64 of the master seed and `r`, kept
/// below 2^63 so that every table reader takes it as a signed integer.
pub fn replicate_seed(master: u64, replicate: u32) -> u64 {
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    mix(master ^ mix(replicate as u64 + 1)) >> 1
}

/// Canonical text of a value (shortest round-trip formatting).
pub fn canonical_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("{f:?}"),
        toml::Value::Integer(i) => format!("{i}"),
        toml::Value::Boolean(b) => format!("{b}"),
        other => other.to_string(),
    }
}

/// The stable id of a job: the first 16 hex digits of SHA-256 over its
/// sorted canonical assignments and replicate.
pub fn job_id(assignments: &[(String, toml::Value)], replicate: u32) -> String {
    let mut sorted: Vec<_> = assignments.iter().map(|(p, v)| format!("{p}={}", canonical_text(v))).collect();
    sorted.sort();
    let text = format!("gaitsweep job v1\n{}\nreplicate={replicate}", sorted.join("\n"));
    hex16(&text)
}

/// First 16 hex digits of SHA-256 of `text`.
pub fn hex16(text: &str) -> String {
    let d = Sha256::digest(text.as_bytes());
    d.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The number of jobs a spec expands to, without expanding it.
pub fn job_count(spec: &SweepSpec) -> Result<usize, String> {
    factors(spec)?
        .iter()
        .map(|f| f.len())
        .try_fold(spec.replicates as usize, |acc, n| acc.checked_mul(n))
        .ok_or_else(|| "the sweep has more jobs than this machine can count".to_string())
}

/// Refuses sweeps over a million jobs unless `yes`.
pub fn check_job_count(spec: &SweepSpec, yes: bool) -> Result<usize, String> {
    let n = job_count(spec)?;
    if n > MAX_JOBS_WITHOUT_YES && !yes {
        return Err(format!(
            "the sweep would produce {n} jobs, more than {MAX_JOBS_WITHOUT_YES}; pass --yes if you mean it"
        ));
    }
    Ok(n)
}

impl Plan {
    /// Expands `spec` into jobs, checking every axis value against the model.
    pub fn new(spec: &SweepSpec, model: &dyn Model) -> Result<Plan, String> {
        let factors = factors(spec)?;
        // Check and canonicalise every value once.
        let mut canon: Vec<Vec<Vec<toml::Value>>> = Vec::new();
        for f in &factors {
            let mut per_axis = Vec::new();
            for a in &f.axes {
                let mut vals = Vec::new();
                for v in &a.values {
                    if a.multiples_of.is_some() {
                        vals.push(v.clone());
                    } else {
                        vals.push(model.canonical(&a.path, v).map_err(|e| format!("axis `{}`: {e}", a.path))?);
                    }
                }
                if let Some(of) = &a.multiples_of {
                    model.base_value(of).ok_or_else(|| format!("{}: multiples_of `{of}` is not a setting", a.path))?;
                    // Probe the axis path itself.
                    model.base_value(&a.path).ok_or_else(|| format!("unknown setting `{}`", a.path))?;
                }
                per_axis.push(vals);
            }
            canon.push(per_axis);
        }
        let cells: usize =
            factors.iter().map(|f| f.len()).try_fold(1usize, |acc, n| acc.checked_mul(n)).ok_or("too many jobs")?;
        let total = cells.checked_mul(spec.replicates as usize).ok_or("too many jobs")?;
        let swept: Vec<String> = factors.iter().flat_map(|f| f.axes.iter().map(|a| a.path.clone())).collect();
        let multiple_paths: Vec<(String, String)> = factors
            .iter()
            .flat_map(|f| f.axes.iter().filter_map(|a| a.multiples_of.clone().map(|m| (a.path.clone(), m))))
            .collect();
        let mut plan = Plan {
            name: spec.name.clone(),
            factors,
            replicates: spec.replicates,
            master_seed: spec.seed,
            jobs: Vec::new(),
            swept,
            multiple_paths,
            trace_every: spec.output.trace_every,
        };
        plan.jobs.reserve(total);
        let dims: Vec<usize> = plan.factors.iter().map(|f| f.len()).collect();
        for cell in 0..cells {
            // Mixed-radix digits, last factor fastest.
            let mut rem = cell;
            let mut digit = vec![0; dims.len()];
            for (k, d) in dims.iter().enumerate().rev() {
                digit[k] = rem % d;
                rem /= d;
            }
            let mut assignments = Vec::new();
            let mut pending = Vec::new();
            for (k, f) in plan.factors.iter().enumerate() {
                for (a_i, a) in f.axes.iter().enumerate() {
                    let v = canon[k][a_i][digit[k]].clone();
                    match &a.multiples_of {
                        None => assignments.push((a.path.clone(), v)),
                        Some(of) => pending.push((a.path.clone(), of.clone(), as_f64(&v).expect("checked numeric"))),
                    }
                }
            }
            let mut multipliers = Vec::new();
            for (path, of, m) in pending {
                let reference = assignments
                    .iter()
                    .find(|(p, _)| *p == of)
                    .map(|(_, v)| v.clone())
                    .or_else(|| model.base_value(&of))
                    .and_then(|v| as_f64(&v))
                    .ok_or_else(|| format!("{path}: multiples_of `{of}` is not a numeric setting"))?;
                let value = model
                    .canonical(&path, &toml::Value::Float(m * reference))
                    .map_err(|e| format!("axis `{path}` ({m} x `{of}`): {e}"))?;
                assignments.push((path.clone(), value));
                multipliers.push((path, m));
            }
            // Keep the column order of `swept`.
            assignments.sort_by_key(|(p, _)| plan.swept.iter().position(|s| s == p));
            for r in 0..spec.replicates {
                let traced = match spec.output.traces {
                    TraceMode::None => false,
                    TraceMode::All => true,
                    TraceMode::Subset => {
                        spec.output.trace_replicates.as_ref().is_none_or(|rs| rs.contains(&r))
                            && matches_where(&spec.output.trace_where, &assignments)
                    }
                };
                plan.jobs.push(JobSpec {
                    index: plan.jobs.len(),
                    id: job_id(&assignments, r),
                    replicate: r,
                    seed: replicate_seed(spec.seed, r),
                    assignments: assignments.clone(),
                    multipliers: multipliers.clone(),
                    traced,
                });
            }
        }
        let mut ids: Vec<&str> = plan.jobs.iter().map(|j| j.id.as_str()).collect();
        ids.sort_unstable();
        if ids.windows(2).any(|w| w[0] == w[1]) {
            return Err("two jobs have the same parameters (an axis lists a value twice)".into());
        }
        Ok(plan)
    }

    /// Number of parameter cells (jobs / replicates).
    pub fn cells(&self) -> usize {
        self.jobs.len() / self.replicates.max(1) as usize
    }

    /// The jobs of shard `i` of `n` (1-based): every n-th job, a balanced
    /// and deterministic split.
    pub fn shard(&self, shard: Shard) -> impl Iterator<Item = &JobSpec> {
        self.jobs.iter().filter(move |j| j.index % shard.count == shard.index - 1)
    }
}

fn matches_where(filter: &toml::Table, assignments: &[(String, toml::Value)]) -> bool {
    filter.iter().all(|(path, want)| {
        let Some((_, have)) = assignments.iter().find(|(p, _)| p == path) else {
            return false;
        };
        let eq = |w: &toml::Value| match (as_f64(w), as_f64(have)) {
            (Some(a), Some(b)) => a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs()),
            _ => w == have,
        };
        match want {
            toml::Value::Array(options) => options.iter().any(eq),
            w => eq(w),
        }
    })
}

/// `--shard I/N`: the I-th of N shards, 1 <= I <= N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 1, count: 1 };
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("shard `{s}`: expected I/N with 1 <= I <= N, e.g. 2/8");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if n == 0 || i == 0 || i > n {
            return Err(bad());
        }
        Ok(Shard { index: i, count: n })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_depend_on_master_and_replicate_only() {
        assert_eq!(replicate_seed(1, 0), replicate_seed(1, 0));
        assert_ne!(replicate_seed(1, 0), replicate_seed(1, 1));
        assert_ne!(replicate_seed(1, 0), replicate_seed(2, 0));
        assert!(replicate_seed(u64::MAX, 7) < 1 << 63);
    }

    #[test]
    fn ids_ignore_assignment_order_but_not_values() {
        let a = vec![("x".to_string(), toml::Value::Float(1e-4)), ("y".to_string(), toml::Value::Integer(3))];
        let b = vec![a[1].clone(), a[0].clone()];
        assert_eq!(job_id(&a, 0), job_id(&b, 0));
        assert_ne!(job_id(&a, 0), job_id(&a, 1));
        let c = vec![("x".to_string(), toml::Value::Float(2e-4)), a[1].clone()];
        assert_ne!(job_id(&a, 0), job_id(&c, 0));
        assert_eq!(job_id(&a, 0).len(), 16);
    }

    #[test]
    fn shard_specs() {
        assert_eq!("2/3".parse::<Shard>().unwrap(), Shard { index: 2, count: 3 });
        for bad in ["3/2", "0/0", "0/2", "1", "a/b", "1/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
