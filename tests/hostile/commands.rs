//! The "writes nothing" table's cases of `fit` and `locate`, and of this
//! round's refusals in the other commands: seeds beyond a TOML integer,
//! more shards than jobs, folders that are not there or are files,
//! protocols that cannot be walked and protocol names near a built-in.

use std::path::Path;

use super::{Case, SPEC, case, done, none, write};

/// A measured course of three strides.
const DATA: &str = "stride,step_length_asymmetry\n1,0.1\n2,0.2\n3,0.1\n";

fn data(d: &Path) {
    write(d, "d.csv", DATA);
}

fn data_and_file(d: &Path) {
    data(d);
    write(d, "taken", "x");
}

/// `SPEC` with a `[locate]` table over unresolved motor noise.
fn search(d: &Path) {
    let text = format!(
        "{SPEC}[locate]\naxis = \"noise.motor_unresolved\"\nrange = [1e-4, 1e-2]\nreplicates = 2\nmax_jobs = 20\n\
         per_round = 2\n"
    );
    write(d, "l.toml", &text);
}

fn search_and_done(d: &Path) {
    search(d);
    done(d);
}

fn search_and_file(d: &Path) {
    search(d);
    write(d, "taken", "x");
}

/// A protocol of one phase with `belt1` = `speed`.
fn protocol_at(d: &Path, speed: &str, duration: &str) {
    let text = format!("name = \"p\"\n[[phases]]\nduration = {duration}\nbelt1 = {speed}\nbelt2 = -0.35\n");
    write(d, "p.toml", &text);
}

pub fn fit_cases() -> Vec<Case> {
    vec![
        case(
            "fit without a free parameter",
            data,
            &["fit", "{d}/d.csv", "--set", "protocol.strides=20"],
            2,
            &["no free parameter: give at least one --free PATH=LO..HI"],
        ),
        case(
            "fit of a missing data file",
            none,
            &["fit", "{d}/none.csv", "--free", "learner.learning_rate=1e-5..1e-3"],
            2,
            &["/none.csv: cannot read: "],
        ),
        case(
            "fit a free path also set",
            data,
            &["fit", "{d}/d.csv", "--set", "learner.learning_rate=1e-4", "--free", "learner.learning_rate=1e-5..1e-3"],
            2,
            &[
                "--free learner.learning_rate is also fixed by --set learner.learning_rate=1e-4: a fitted setting takes \
               its values from the search; remove one of them",
            ],
        ),
        case(
            "fit a seed beyond a TOML integer",
            data,
            &["fit", "{d}/d.csv", "--free", "learner.learning_rate=1e-5..1e-3", "--seed", "9223372036854775808"],
            2,
            &["'9223372036854775808' for '--seed <SEED>': must be at most 9223372036854775807 (2^63 - 1)"],
        ),
        case(
            "fit --out at a file",
            data_and_file,
            &["fit", "{d}/d.csv", "--free", "learner.learning_rate=1e-5..1e-3", "--out", "{d}/taken"],
            2,
            &["--out ", "/taken: exists and is not a folder"],
        ),
        case(
            "fit no replicates",
            data,
            &["fit", "{d}/d.csv", "--free", "learner.learning_rate=1e-5..1e-3", "--replicates", "0"],
            2,
            &["--replicates 0: must be at least 1 and at most 1000"],
        ),
        case(
            "fit data of missing values only",
            |d| write(d, "d.csv", "stride,energy_rate\n1,NA\n2,\n"),
            &["fit", "{d}/d.csv", "--free", "learner.learning_rate=1e-5..1e-3", "--set", "protocol.strides=20"],
            2,
            &["/d.csv: column `energy_rate` has no values (every cell is missing)"],
        ),
        case(
            "fit on a protocol that stands still",
            |d| {
                data(d);
                protocol_at(d, "0.0", "60.0");
            },
            &["fit", "{d}/d.csv", "--free", "learner.learning_rate=1e-5..1e-3", "--protocol", "{d}/p.toml"],
            2,
            &["`protocol.phases.0.belt1` = 0: must be a finite speed in [-1, 0)"],
        ),
        // Every replicate falls at every point: no fit (exit 1), and no --out folder.
        case(
            "fit where every evaluation falls",
            data,
            &[
                "fit",
                "{d}/d.csv",
                "--set",
                "protocol.strides=20",
                "--set",
                "noise.motor_unresolved=0.1",
                "--free",
                "learner.learning_rate=1e-5..1e-3",
                "--replicates",
                "2",
                "--start-points",
                "3",
                "--max-iters",
                "2",
                "--out",
                "{d}/fitted",
            ],
            1,
            &[
                "no fit: the objective is infinite at every point searched (3 start points and the local searches",
                "at the first start point, learner.learning_rate = 2.15e-5: 2 of 2 replicates fell",
            ],
        ),
    ]
}

pub fn locate_cases() -> Vec<Case> {
    vec![
        case(
            "locate a spec without [locate]",
            none,
            &["locate", "{d}/s.toml", "--out", "{d}/o"],
            2,
            &["the spec has no [locate] table: `gaitsweep locate` searches the axis it names"],
        ),
        case(
            "locate an unknown key",
            search,
            &["locate", "{d}/l.toml", "--out", "{d}/o", "--set", "locate.axs=1"],
            2,
            &["locate: unknown key `axs` (did you mean `axis`?)"],
        ),
        case(
            "locate no threads",
            search,
            &["locate", "{d}/l.toml", "--out", "{d}/o", "--threads", "0"],
            2,
            &["--threads must be at least 1"],
        ),
        case(
            "locate too many threads",
            search,
            &["locate", "{d}/l.toml", "--out", "{d}/o", "--threads", "100000"],
            2,
            &["--threads 100000: at most"],
        ),
        case(
            "locate a measure that is no column",
            search,
            &["locate", "{d}/l.toml", "--out", "{d}/o", "--set", "locate.measure=\"nope\""],
            2,
            &["l.toml: locate.measure = \"nope\": not a numeric summary column"],
        ),
        case(
            "locate one replicate",
            search,
            &["locate", "{d}/l.toml", "--out", "{d}/o", "--set", "locate.replicates=1"],
            2,
            &["locate.replicates = 1: must be at least 2"],
        ),
        case(
            "locate into a file",
            search_and_file,
            &["locate", "{d}/l.toml", "--out", "{d}/taken"],
            2,
            &["/taken: exists and is not a folder"],
        ),
        case(
            "locate into another sweep's folder",
            search_and_done,
            &["locate", "{d}/l.toml", "--out", "{d}/done"],
            2,
            &["/done: holds results of a different sweep"],
        ),
    ]
}

pub fn other_cases() -> Vec<Case> {
    vec![
        case(
            "run more shards than jobs",
            none,
            &["run", "{d}/s.toml", "--out", "{d}/o", "--shard", "500/1000"],
            2,
            &["--shard 500/1000: the sweep has 2 jobs, fewer than 1000 shards, so shards 3 to 1000 would run none"],
        ),
        case(
            "run a seed beyond a TOML integer",
            none,
            &["run", "{d}/s.toml", "--out", "{d}/o", "--set", "seed=18446744073709551615"],
            2,
            &["`seed` = 18446744073709551615: must be at most 9223372036854775807 (2^63 - 1)"],
        ),
        case(
            "simulate a seed beyond a TOML integer",
            none,
            &["simulate", "--seed", "18446744073709551615"],
            2,
            &["must be at most 9223372036854775807 (2^63 - 1)"],
        ),
        case(
            "status of no folder",
            none,
            &["status", "{d}/nowhere"],
            2,
            &["/nowhere: no such folder; give the output folder"],
        ),
        case(
            "status of a spec",
            none,
            &["status", "{d}/s.toml"],
            2,
            &["/s.toml: is a file, not a sweep folder; status reads"],
        ),
        case(
            "status of a folder without a manifest",
            |d| std::fs::create_dir_all(d.join("o/parts")).unwrap(),
            &["status", "{d}/o"],
            2,
            &["/o: no manifest.json: not a sweep folder"],
        ),
        case(
            "status of a folder with another sweep's journal",
            |d| {
                done(d);
                let m = d.join("done/manifest.json");
                let text = std::fs::read_to_string(&m).unwrap();
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                let identity = v["identity"].as_str().unwrap().to_string();
                std::fs::write(&m, text.replace(&identity, "00000000000000aa")).unwrap();
            },
            &["status", "{d}/done"],
            2,
            &["results of another sweep (identity ", "this folder's sweep is 00000000000000aa)"],
        ),
        case("report of no folder", none, &["report", "{d}/nowhere"], 2, &["/nowhere: no such folder"]),
        case("report of a spec", none, &["report", "{d}/s.toml"], 2, &["/s.toml: is a file, not a sweep folder"]),
        case(
            "a protocol name near a built-in",
            |d| {
                write(
                    d,
                    "p.toml",
                    "name = \"p\"\n[base]\nprotocol = \"classic_split\"\n[grid]\n\"learner.learning_rate\" = [1e-4]\n",
                )
            },
            &["plan", "{d}/p.toml"],
            2,
            &[
                "base.protocol: unknown protocol `classic_split`: not a built-in (did you mean `classic-split`?",
                "/classic_split does not exist)",
            ],
        ),
        case(
            "a protocol faster than walking",
            |d| protocol_at(d, "-1e6", "60.0"),
            &["simulate", "--protocol", "{d}/p.toml"],
            2,
            &["`protocol.phases.0.belt1` = -1000000: must be a finite speed in [-1, 0)"],
        ),
        case(
            "a protocol belt moving forwards",
            |d| protocol_at(d, "0.3", "60.0"),
            &["simulate", "--protocol", "{d}/p.toml"],
            2,
            &["`protocol.phases.0.belt1` = 0.3: must be a finite speed in [-1, 0)"],
        ),
        case(
            "a protocol too short for one stride",
            |d| protocol_at(d, "-0.35", "20.0"),
            &["simulate", "--protocol", "{d}/p.toml"],
            2,
            &["`protocol.phases` = 20 s in all: the run-length rule (docs/model.md §1.3) gives 0 strides"],
        ),
    ]
}
