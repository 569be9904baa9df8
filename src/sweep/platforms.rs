//! Which platform computed a sweep folder's results, so that results of two platforms never mix: recorded
//! in `manifest.json` (`platform`), in every journal line (`platform`) and
//! in the metadata of every part and trace part (`gaitsweep.platform`). A
//! run into a folder that holds results of another fingerprint, and a
//! merge of results of two fingerprints, are refused ([`PlatformError`]).
//!
//! Results without a recorded platform come from an earlier gaitsweep,
//! which used the platform's math: they count as a platform of their own
//! ("unrecorded"), which no other matches.

use std::collections::BTreeSet;
use std::path::PathBuf;

use super::parts::Survey;
use super::store::{Manifest, Store, StoreError, read_error};
use crate::platform::Platform;

/// What the platforms of a folder's results forbid, one variant per cause.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlatformError {
    #[error(
        "{dir}: holds results computed on another platform ({recorded}); this gaitsweep runs on {current}, \
         whose math gives other last bits, so the two must not mix. Finish the sweep on the first platform, or \
         use --fresh to discard its results (or another --out)"
    )]
    OtherPlatform { dir: String, recorded: Platform, current: Platform },
    #[error(
        "{dir}: holds results of an earlier gaitsweep that did not record its platform; this one runs on \
         {current}, and the two must not mix. Finish the sweep with that gaitsweep, or use --fresh to discard \
         its results (or another --out)"
    )]
    Unrecorded { dir: String, current: Platform },
    #[error(
        "{dir}: results of two platforms ({first_file}: {first}; {other_file}: {other}); a merge would mix \
         results that the same seed gives differently. Finish the sweep on one platform (delete the other's \
         parts and run the sweep again there), or run it anew with --fresh"
    )]
    Mixed { dir: String, first_file: String, first: String, other_file: String, other: String },
}

impl From<PlatformError> for StoreError {
    fn from(e: PlatformError) -> Self {
        StoreError::Platform(Box::new(e))
    }
}

/// A recorded platform, or the words for none.
fn describe(p: &Option<Platform>) -> String {
    p.as_ref().map_or_else(|| "an earlier gaitsweep that did not record its platform".to_string(), |p| p.to_string())
}

/// `manifest.json`'s text: the manifest and, as `platform`, the platform
/// of this process (the one that claims the folder).
pub fn manifest_text(m: &Manifest) -> String {
    let mut v = serde_json::to_value(m).expect("manifest serializes");
    v["platform"] = serde_json::to_value(Platform::current()).expect("platform serializes");
    serde_json::to_string_pretty(&v).expect("manifest serializes")
}

/// `metadata` and, as [`METADATA_KEY`], this process's platform: the
/// metadata of a part or a trace part it writes.
pub fn with_platform(metadata: &[(String, String)]) -> Vec<(String, String)> {
    let mut out = metadata.to_vec();
    out.push(Platform::current().metadata());
    out
}

/// The platform `manifest.json` records, if any (none from an earlier gaitsweep).
pub fn manifest_platform(store: &Store) -> Result<Option<Platform>, StoreError> {
    let p = store.manifest_path();
    let bytes = super::layout::read_regular(&p).map_err(read_error(&p))?;
    let bad = |source| StoreError::BadManifest { path: p.display().to_string(), source };
    let v: serde_json::Value = serde_json::from_slice(&bytes).map_err(bad)?;
    match v.get("platform") {
        None => Ok(None),
        Some(x) => serde_json::from_value(x.clone()).map(Some).map_err(bad),
    }
}

/// The manifest's platform (if there is a manifest) then every result
/// file's, refused if two fingerprints are among them.
fn common(store: &Store, survey: &Survey) -> Result<Vec<(PathBuf, Option<Platform>)>, StoreError> {
    let manifest = store.manifest_path();
    let mut all = Vec::new();
    if manifest.exists() {
        all.push((manifest, manifest_platform(store)?));
    }
    all.extend(survey.platforms.iter().cloned());
    let fingerprint = |p: &Option<Platform>| p.as_ref().map(|p| p.fingerprint.clone());
    if let Some((first_file, first)) = all.first()
        && let Some((other_file, other)) = all.iter().find(|(_, p)| fingerprint(p) != fingerprint(first))
    {
        return Err(PlatformError::Mixed {
            dir: store.dir.display().to_string(),
            first_file: first_file.display().to_string(),
            first: describe(first),
            other_file: other_file.display().to_string(),
            other: describe(other),
        }
        .into());
    }
    Ok(all)
}

/// Refuses to run on this platform into a folder whose results (as
/// `survey` found them) another fingerprint (or an earlier gaitsweep)
/// computed. A folder without results is anyone's: the run records its
/// own platform.
pub fn check_claim(store: &Store, survey: &Survey) -> Result<(), StoreError> {
    if survey.platforms.is_empty() {
        return Ok(());
    }
    let all = common(store, survey)?;
    let Some((_, recorded)) = all.into_iter().next() else {
        return Ok(());
    };
    let current = Platform::current().clone();
    let dir = store.dir.display().to_string();
    match recorded {
        None => Err(PlatformError::Unrecorded { dir, current }.into()),
        Some(recorded) if recorded.fingerprint != current.fingerprint => {
            Err(PlatformError::OtherPlatform { dir, recorded, current }.into())
        }
        Some(_) => Ok(()),
    }
}

/// The platforms that computed a folder's results (as `survey` found
/// them), for a merge: all of one fingerprint with the manifest's, or
/// refused naming two files. Sorted.
pub fn platforms_of(store: &Store, survey: &Survey) -> Result<Vec<Platform>, StoreError> {
    let all = common(store, survey)?;
    let manifest = store.manifest_path();
    let parts = all.into_iter().filter(|(f, _)| *f != manifest).filter_map(|(_, p)| p);
    Ok(parts.collect::<BTreeSet<_>>().into_iter().collect())
}

/// [`platforms_of`] the folder's results now, of the sweep whose manifest
/// `store` read or wrote (a result of another sweep is refused by name).
pub fn check_parts(store: &Store) -> Result<Vec<Platform>, StoreError> {
    let identity = store.sweep_identity().unwrap_or_default();
    let survey = super::parts::survey(&store.listing()?, &identity)?;
    platforms_of(store, &survey)
}

/// The metadata of a merged table: every platform that computed its rows
/// (`gaitsweep.platforms`, a JSON list, all of one fingerprint) and that
/// fingerprint (`gaitsweep.fingerprint`; absent for results of an earlier
/// gaitsweep, which recorded none).
pub fn merged_metadata(platforms: &[Platform]) -> Vec<(String, String)> {
    let mut out = vec![("gaitsweep.platforms".to_string(), serde_json::to_string(platforms).expect("platforms"))];
    if let Some(p) = platforms.first() {
        out.push(("gaitsweep.fingerprint".to_string(), p.fingerprint.clone()));
    }
    out
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicBool;

    use std::path::Path;

    use super::super::layout::Role;
    use super::super::parts::{CHECK_KEY_META, IDENTITY_KEY, JOB_KEY, content_check, survey};
    use super::super::run::{RunOptions, Silent, merge_dir, run};
    use super::super::spec::{LoadedSpec, parse};
    use super::super::{Blame, Model, ModelError, Shard, Toy};
    use super::*;
    use crate::export::{Column, Table, read_parquet, write_parquet};

    /// The parts, journals and trace parts of the folder.
    fn result_files(store: &Store) -> Vec<PathBuf> {
        let listing = store.listing().unwrap();
        let mut out: Vec<PathBuf> = listing
            .found
            .into_iter()
            .filter(|f| matches!(f.role, Role::Journal | Role::RowsPart | Role::TracePart))
            .map(|f| f.path)
            .collect();
        out.sort();
        out
    }

    /// A part (or, with `job`, a trace part) at `p` of one column, of the
    /// sweep `identity`, computed on `platform` (`None`: not recorded).
    fn part_of(p: &Path, identity: &str, job: Option<&str>, platform: Option<&Platform>) {
        let mut t = Table::default();
        t.push("job_id", Column::Str(vec!["x".into()]));
        let batch = t.to_batch().unwrap();
        let check = content_check(batch.schema().as_ref(), &[batch]).unwrap();
        let mut meta = vec![(IDENTITY_KEY.to_string(), identity.to_string()), (CHECK_KEY_META.to_string(), check)];
        meta.extend(job.map(|j| (JOB_KEY.to_string(), j.to_string())));
        meta.extend(platform.map(Platform::metadata));
        write_parquet(p, &t, &meta).unwrap();
    }

    fn identity_of(store: &Store) -> String {
        store.read_manifest().unwrap().unwrap().identity
    }

    /// A fresh folder, removed with its contents when dropped (also on panic).
    fn scratch(name: &str) -> tempfile::TempDir {
        tempfile::Builder::new().prefix(&format!("gaitsweep-platforms-{name}-")).tempdir().unwrap()
    }

    const SPEC: &str = "name = \"t\"\nreplicates = 2\n[grid]\na = [1, 2]\n";

    fn loaded() -> LoadedSpec {
        LoadedSpec { spec: parse(SPEC, "t.toml").unwrap(), path: "t.toml".into(), text: SPEC.into(), overrides: vec![] }
    }

    fn run_toy(out: &Path, max_jobs: Option<usize>, fresh: bool) -> Result<(), StoreError> {
        let o = RunOptions { out: out.into(), threads: 1, shard: Shard::ALL, fresh, yes: false, max_jobs };
        match run(&loaded(), &Toy, &o, &mut Silent, &AtomicBool::new(false)) {
            Ok(_) => Ok(()),
            Err(super::super::run::RunError::Store(e)) => Err(e),
            Err(e) => panic!("{e}"),
        }
    }

    fn toy_model(_: &Manifest) -> Result<Box<dyn Model>, ModelError> {
        Ok(Box::new(Toy))
    }

    fn merge_toy(out: &Path) -> Result<(), StoreError> {
        match merge_dir(out, &toy_model) {
            Ok(_) => Ok(()),
            Err(super::super::run::RunError::Store(e)) => Err(e),
            Err(e) => panic!("{e}"),
        }
    }

    /// Another platform: the current one with another fingerprint.
    fn other() -> Platform {
        Platform { target: "aarch64-apple-darwin".into(), fingerprint: "f".repeat(64), ..Platform::current().clone() }
    }

    /// Rewrites `manifest.json`'s platform (`None`: removes it, as an earlier gaitsweep wrote it).
    fn set_manifest_platform(store: &Store, p: Option<&Platform>) {
        let path = store.manifest_path();
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        match p {
            Some(p) => v["platform"] = serde_json::to_value(p).unwrap(),
            None => {
                v.as_object_mut().unwrap().remove("platform");
            }
        }
        std::fs::write(&path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    }

    /// The error's message with the folder written as `DIR`; it is the user's input.
    fn said(e: StoreError, dir: &Path) -> String {
        assert!(e.is_input(), "{e}");
        e.to_string().replace(&dir.display().to_string(), "DIR")
    }

    #[test]
    fn every_result_and_the_manifest_record_the_platform() {
        let tmp = scratch("recorded");
        let d = tmp.path();
        run_toy(d, Some(3), false).unwrap();
        let store = Store::new(d);
        assert_eq!(manifest_platform(&store).unwrap().as_ref(), Some(Platform::current()));
        // The compacted part and a journal's lines carry it.
        let schema = store.read_manifest().unwrap().unwrap().schema;
        let row = store.read_rows(&schema).unwrap().remove(0);
        let mut journal = super::super::store::PartWriter::new(&store, "j".into(), schema);
        journal.push(row).unwrap();
        let files = result_files(&store);
        let names: Vec<String> = files.iter().map(|f| f.file_name().unwrap().to_string_lossy().into_owned()).collect();
        assert_eq!(names.len(), 2, "{names:?}");
        assert!(names[0].starts_with("journal-j-") && names[1].starts_with("rows-"), "{names:?}");
        let found = survey(&store.listing().unwrap(), &identity_of(&store)).unwrap();
        assert_eq!(
            found.platforms,
            files.into_iter().map(|f| (f, Some(Platform::current().clone()))).collect::<Vec<_>>()
        );
        run_toy(d, None, false).unwrap();
        let (_, meta) = read_parquet(&store.summary_path()).unwrap();
        let get = |k: &str| meta.iter().find(|(key, _)| key == k).map(|(_, v)| v.clone());
        let platforms: Vec<Platform> = serde_json::from_str(&get("gaitsweep.platforms").unwrap()).unwrap();
        assert_eq!(platforms, vec![Platform::current().clone()]);
        assert_eq!(get("gaitsweep.fingerprint").as_deref(), Some(Platform::current().fingerprint.as_str()));
    }

    #[test]
    fn a_run_into_results_of_another_fingerprint_is_refused_and_fresh_starts_over() {
        let tmp = scratch("claim");
        let d = tmp.path();
        run_toy(d, Some(1), false).unwrap();
        let store = Store::new(d);
        set_manifest_platform(&store, Some(&other()));
        // The part says this platform, the manifest another: refused as mixed.
        let e = run_toy(d, None, false).unwrap_err();
        assert!(matches!(&e, StoreError::Platform(p) if matches!(**p, PlatformError::Mixed { .. })), "{e}");
        // Results of the other platform only: refused, naming both platforms.
        for f in result_files(&store) {
            std::fs::remove_file(f).unwrap();
        }
        part_of(&store.parts().join("rows-elsewhere.parquet"), &identity_of(&store), None, Some(&other()));
        let e = run_toy(d, None, false).unwrap_err();
        assert_eq!(
            said(e, d),
            format!(
                "DIR: holds results computed on another platform ({}); this gaitsweep runs on {}, whose math gives \
                 other last bits, so the two must not mix. Finish the sweep on the first platform, or use --fresh \
                 to discard its results (or another --out)",
                other(),
                Platform::current()
            )
        );
        assert!(other().to_string().starts_with("aarch64-apple-darwin, "), "{}", other());
        assert!(other().to_string().ends_with(" math, fingerprint ffffffffffffffff"), "{}", other());
        run_toy(d, None, true).unwrap();
        assert_eq!(manifest_platform(&store).unwrap().as_ref(), Some(Platform::current()));
    }

    #[test]
    fn a_folder_without_results_is_anyones() {
        let tmp = scratch("empty");
        let d = tmp.path();
        let store = Store::new(d);
        store.create().unwrap();
        let l = loaded();
        let m = super::super::run::manifest(&l, &super::super::Plan::new(&l.spec, &Toy).unwrap(), &Toy);
        drop(super::super::run::claim_folder(&store, &m, false, Shard::ALL, || Ok(())).unwrap());
        assert!(result_files(&store).is_empty());
        set_manifest_platform(&store, Some(&other()));
        run_toy(d, None, false).unwrap();
        assert_eq!(manifest_platform(&store).unwrap().as_ref(), Some(Platform::current()));
    }

    #[test]
    fn results_of_an_earlier_gaitsweep_are_refused_but_merge_among_themselves() {
        let tmp = scratch("unrecorded");
        let d = tmp.path();
        run_toy(d, None, false).unwrap();
        let store = Store::new(d);
        set_manifest_platform(&store, None);
        let rows = store.read_rows(&store.read_manifest().unwrap().unwrap().schema).unwrap();
        for f in result_files(&store) {
            std::fs::remove_file(f).unwrap();
        }
        // Journal lines as an earlier gaitsweep wrote them: no platform (but the sweep's identity).
        let identity = identity_of(&store);
        let lines: Vec<String> = rows
            .iter()
            .map(|r| {
                let cells: Vec<serde_json::Value> = r.row.iter().map(|c| c.to_json()).collect();
                let body =
                    serde_json::json!({"id": r.id, "row": cells, "wall_seconds": 0.0, "work": 1, "sweep": identity})
                        .to_string();
                let check = super::super::plan::hex16(&body);
                format!("{},\"check\":\"{check}\"}}\n", &body[..body.len() - 1])
            })
            .collect();
        std::fs::write(store.parts().join("journal-old.jsonl"), lines.concat()).unwrap();
        merge_toy(d).unwrap();
        let (_, meta) = read_parquet(&store.summary_path()).unwrap();
        assert!(meta.contains(&("gaitsweep.platforms".to_string(), "[]".to_string())));
        assert!(!meta.iter().any(|(k, _)| k == "gaitsweep.fingerprint"));
        let e = run_toy(d, None, false).unwrap_err();
        assert_eq!(
            said(e, d),
            format!(
                "DIR: holds results of an earlier gaitsweep that did not record its platform; this one runs on {}, \
                 and the two must not mix. Finish the sweep with that gaitsweep, or use --fresh to discard its \
                 results (or another --out)",
                Platform::current()
            )
        );
    }

    #[test]
    fn a_merge_of_two_fingerprints_is_refused_naming_both_files() {
        let tmp = scratch("mixed");
        let d = tmp.path();
        run_toy(d, None, false).unwrap();
        let store = Store::new(d);
        // A part from another platform, as a shard run elsewhere leaves it.
        let foreign = store.parts().join("rows-s2of2-elsewhere.parquet");
        part_of(&foreign, &identity_of(&store), None, Some(&other()));
        let e = merge_toy(d).unwrap_err();
        assert_eq!(
            said(e, d),
            format!(
                "DIR: results of two platforms (DIR/manifest.json: {}; DIR/parts/rows-s2of2-elsewhere.parquet: {}); \
                 a merge would mix results that the same seed gives differently. Finish the sweep on one platform \
                 (delete the other's parts and run the sweep again there), or run it anew with --fresh",
                Platform::current(),
                other()
            )
        );
        // The manifest changed to the other platform: refused too, naming a part of this one.
        std::fs::remove_file(&foreign).unwrap();
        set_manifest_platform(&store, Some(&other()));
        let e = merge_toy(d).unwrap_err();
        let PlatformError::Mixed { first, other_file, other: second, .. } = (match e {
            StoreError::Platform(p) => *p,
            e => panic!("{e}"),
        }) else {
            panic!("not mixed")
        };
        assert_eq!((first, second), (other().to_string(), Platform::current().to_string()));
        assert!(other_file.contains("/parts/rows-"), "{other_file}");
        // An unrecorded trace part among recorded parts: mixed as well.
        set_manifest_platform(&store, Some(Platform::current()));
        let id = "0123456789abcdef";
        part_of(&store.trace_part(id), &identity_of(&store), Some(id), None);
        let e = merge_toy(d).unwrap_err();
        let message = said(e, d);
        assert!(
            message.contains(&format!(
                "DIR/parts/traces/{id}.parquet: an earlier gaitsweep that did not record its platform"
            )),
            "{message}"
        );
    }
}
