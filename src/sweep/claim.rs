//! Claiming an output folder for a sweep: every check that can refuse it
//! is made before anything is written (a refusal leaves the folder as it
//! found it), then the folder is created, locked, and its manifest written
//! or published.
//!
//! Who writes the manifest: an unsharded run, `slurm` and `locate` (they
//! own the folder while they run, and may extend the sweep), and the first
//! shard into a new folder (by an exclusive link: see
//! `Store::publish_manifest`). A shard into a claimed folder writes no
//! name but its own: it must run the plan the folder was claimed with.

use std::path::PathBuf;

use super::parts::survey;
use super::run::RunError;
use super::spec::{SweepSpec, apply_overrides, factors, parse};
use super::store::{Locks, Manifest, Store, StoreError};
use super::{Located, Shard};

/// What claiming a folder did besides taking it: the parts found torn
/// and set aside (where each was, and went).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClaimNotes {
    pub set_aside: Vec<(PathBuf, PathBuf)>,
}

/// Claims an output folder for the sweep of manifest `m` and takes the
/// run's locks. Refuses, without writing anything, a folder that holds
/// anything gaitsweep does not write, another sweep's results (unless
/// `fresh`, which discards them; not with a shard), a shard's plan other
/// than the one the folder was claimed with, results of another sweep or
/// platform among the parts, and what `read` (the stored rows) refuses;
/// then creates the folder, takes the locks, sets aside parts found torn,
/// and writes or publishes `m` (checking again what another starter may
/// have published meanwhile).
pub fn claim_folder<T>(
    store: &Store,
    m: &Manifest,
    fresh: bool,
    shard: Shard,
    read: impl FnOnce() -> Result<T, StoreError>,
) -> Result<(Locks, T), RunError> {
    claim_folder_noting(store, m, fresh, shard, read).map(|(locks, read, _)| (locks, read))
}

/// [`claim_folder`], and what it did besides.
pub fn claim_folder_noting<T>(
    store: &Store,
    m: &Manifest,
    fresh: bool,
    shard: Shard,
    read: impl FnOnce() -> Result<T, StoreError>,
) -> Result<(Locks, T, ClaimNotes), RunError> {
    if fresh && shard != Shard::ALL {
        return Err(RunError::FreshWithShard);
    }
    // Read only, up to the locks.
    if let Some(old) = store.precheck()?
        && !fresh
    {
        same_sweep(store, &old, m)?;
        same_plan(store, &old, m, shard)?;
    }
    store.bind(m);
    let mut notes = ClaimNotes::default();
    let mut torn = Vec::new();
    let early = if fresh {
        Err(read)
    } else {
        let found = survey(&store.listing()?, &m.identity)?;
        super::platforms::check_claim(store, &found)?;
        torn = found.torn;
        Ok(read()?)
    };
    let claim = store.claim_lock()?;
    let locks = store.lock(shard)?;
    let read = match early {
        Ok(r) => r,
        Err(read) => {
            store.precheck()?;
            store.clear()?;
            store.bind(m);
            read()?
        }
    };
    for p in &torn {
        if p.symlink_metadata().is_ok() {
            notes.set_aside.push((p.clone(), store.set_aside(p)?));
        }
    }
    publish(store, m, shard)?;
    store.create_parts()?;
    drop(claim);
    Ok((locks, read, notes))
}

/// Writes the manifest as the run's role allows (see the module
/// documentation), checking what another starter may have published since
/// the checks.
fn publish(store: &Store, m: &Manifest, shard: Shard) -> Result<(), RunError> {
    let there = match store.read_manifest()? {
        Some(there) => there,
        None => match store.publish_manifest(m)? {
            None => return Ok(()),
            Some(there) => there,
        },
    };
    same_sweep(store, &there, m)?;
    same_plan(store, &there, m, shard)?;
    store.bind(m);
    if shard == Shard::ALL {
        // The owner of the folder records its spec (a sweep extended) and its platform.
        store.write_manifest(m)?;
    }
    Ok(())
}

/// Refuses a folder whose manifest `old` is of another sweep than `m`,
/// naming the settings that differ.
pub fn same_sweep(store: &Store, old: &Manifest, m: &Manifest) -> Result<(), RunError> {
    if old.identity == m.identity {
        return Ok(());
    }
    Err(RunError::OtherSweep(Box::new(super::run::DifferentSweep {
        dir: store.dir.display().to_string(),
        old_name: old.name.clone(),
        old_identity: old.identity.clone(),
        name: m.name.clone(),
        identity: m.identity.clone(),
        differs: differences(old, m),
    })))
}

/// Refuses a shard whose plan (spec and overrides) is not the one the
/// folder's manifest `old` was claimed with.
fn same_plan(store: &Store, old: &Manifest, m: &Manifest, shard: Shard) -> Result<(), RunError> {
    if shard == Shard::ALL || (old.spec == m.spec && old.overrides == m.overrides) {
        return Ok(());
    }
    Err(RunError::OtherPlan { manifest: store.manifest_path().display().to_string(), spec: m.spec_path.clone() })
}

/// A spec as a manifest stores it, with its overrides applied.
fn stored_spec(m: &Manifest) -> Option<SweepSpec> {
    let mut spec = parse(&m.spec, &m.spec_path).ok()?;
    apply_overrides(&mut spec, &m.overrides).ok()?;
    Some(spec)
}

/// Most differing settings a refusal names.
const SHOWN: usize = 4;

/// In words, what makes the sweep of `old` another than that of `new`
/// (the parts of the identity: version, seed, swept paths, output options,
/// design, base configuration).
pub fn differences(old: &Manifest, new: &Manifest) -> String {
    let mut out = Vec::new();
    let pair = |what: String, there: String, here: String| format!("{what} ({there} there, {here} here)");
    if old.version != new.version {
        out.push(pair("the gaitsweep version".into(), old.version.clone(), new.version.clone()));
    }
    if let (Some(a), Some(b)) = (stored_spec(old), stored_spec(new)) {
        if a.seed != b.seed {
            out.push(pair("seed".into(), a.seed.to_string(), b.seed.to_string()));
        }
        let swept = |s: &SweepSpec| -> String {
            let axes = factors(s).unwrap_or_default();
            let names: Vec<String> = axes
                .iter()
                .flat_map(|f| f.axes.iter())
                .map(|a| match &a.multiples_of {
                    Some(of) => format!("{} (x {of})", a.path),
                    None => a.path.clone(),
                })
                .collect();
            if names.is_empty() { "none".into() } else { names.join(", ") }
        };
        let (sa, sb) = (swept(&a), swept(&b));
        if sa != sb {
            out.push(pair("the swept paths".into(), sa, sb));
        }
        let flat = |o: &super::spec::OutputSpec| {
            flatten("output", &toml::Value::try_from(o).unwrap_or(toml::Value::Boolean(false)))
        };
        out.extend(changed(&flat(&a.output), &flat(&b.output), &pair));
        let design =
            |s: &SweepSpec| s.design.as_ref().map_or(Vec::new(), |d| flatten("design", &toml::Value::Table(d.clone())));
        out.extend(changed(&design(&a), &design(&b), &pair));
    }
    let base =
        |t: &str| flatten("", &t.parse::<toml::Table>().map(toml::Value::Table).unwrap_or(toml::Value::Boolean(false)));
    out.extend(changed(&base(&old.base_config), &base(&new.base_config), &pair));
    if out.is_empty() {
        return "its base configuration, swept paths, seed or output options differ".into();
    }
    let more = out.len().saturating_sub(SHOWN);
    out.truncate(SHOWN);
    let tail = if more > 0 { format!(" and {more} more") } else { String::new() };
    format!("they differ in {}{tail}", out.join(", "))
}

/// The settings whose values differ between two flattened tables.
fn changed(
    a: &[(String, String)],
    b: &[(String, String)],
    pair: &dyn Fn(String, String, String) -> String,
) -> Vec<String> {
    let get = |t: &[(String, String)], k: &str| t.iter().find(|(p, _)| p == k).map(|(_, v)| v.clone());
    let mut keys: Vec<&String> = a.iter().chain(b).map(|(k, _)| k).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter_map(|k| {
            let (x, y) = (get(a, k), get(b, k));
            (x != y).then(|| {
                pair(format!("`{k}`"), x.unwrap_or_else(|| "unset".into()), y.unwrap_or_else(|| "unset".into()))
            })
        })
        .collect()
}

/// A TOML value as dotted paths and values (arrays whole).
fn flatten(prefix: &str, v: &toml::Value) -> Vec<(String, String)> {
    match v {
        toml::Value::Table(t) => t
            .iter()
            .flat_map(|(k, v)| flatten(&if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }, v))
            .collect(),
        other => vec![(prefix.to_string(), other.to_string())],
    }
}

/// An error of a manifest's stored spec, located at the manifest.
pub fn at_manifest<E>(store: &Store, e: Located<E>) -> Located<E> {
    Located { origin: format!("{} (its stored {})", store.manifest_path().display(), e.origin), error: e.error }
}

#[cfg(test)]
mod tests {
    use super::super::store::tests::manifest;
    use super::*;

    #[test]
    fn the_refusal_of_another_sweep_names_the_settings_that_differ() {
        let mut a = manifest(Vec::new());
        a.spec = "name = \"t\"\nseed = 3\n[grid]\n\"learner.learning_rate\" = [1e-4]\n".into();
        a.base_config = "[learner]\nlearning_rate = 1e-4\nmemory_length = 30\n[noise]\nmotor_unresolved = 0.0\n".into();
        let mut b = a.clone();
        b.spec = "name = \"t\"\nseed = 4\n[grid]\n\"noise.state\" = [0.0]\n[output]\ntraces = \"all\"\n".into();
        b.base_config = "[learner]\nlearning_rate = 2e-4\nmemory_length = 30\n".into();
        b.version = "9.9.9".into();
        assert_eq!(
            differences(&a, &b),
            "they differ in the gaitsweep version (0 there, 9.9.9 here), seed (3 there, 4 here), the swept paths \
             (learner.learning_rate there, noise.state here), `output.traces` (\"none\" there, \"all\" here) and 2 more"
        );
        let mut c = a.clone();
        c.base_config = a.base_config.replace("1e-4", "3e-4");
        assert_eq!(differences(&a, &c), "they differ in `learner.learning_rate` (0.0001 there, 0.0003 here)");
        assert_eq!(differences(&a, &a), "its base configuration, swept paths, seed or output options differ");
    }
}
