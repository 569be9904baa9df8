"""`gaitsweep.run` and `gaitsweep.plan` against `gaitsweep run` and `plan --json`."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import polars as pl
import pytest
from polars.testing import assert_frame_equal

import gaitsweep
from conftest import Cli, Folders

QUICK_JOBS = 36


def test_run_writes_the_folder_of_the_command_and_returns_its_summary(quick_runs: Folders) -> None:
    # (timings.parquet holds each job's wall time: not the same twice.)
    for name in ["summary.parquet", "traces/traces.parquet", "manifest.json"]:
        cli, api = (quick_runs.cli / name).read_bytes(), (quick_runs.api / name).read_bytes()
        assert cli == api, f"{name}: the package's bytes differ from the command's"
    frame = quick_runs.frame
    assert isinstance(frame, pl.DataFrame)
    assert frame.height == QUICK_JOBS
    assert_frame_equal(frame, pl.read_parquet(quick_runs.cli / "summary.parquet"))


def test_run_again_resumes_the_folder_and_returns_the_same_summary(quick_runs: Folders, quick: Path) -> None:
    calls: list[tuple[int, int]] = []
    again = gaitsweep.run(quick, out=quick_runs.api, progress=lambda done, total: calls.append((done, total)))
    assert_frame_equal(again, quick_runs.frame)
    # Every job was found done: the first report says so, and nothing ran.
    assert calls and calls[0] == (QUICK_JOBS, QUICK_JOBS) and calls[-1] == (QUICK_JOBS, QUICK_JOBS), calls


def test_a_spec_dict_runs_the_sweep_of_the_same_file(tmp_path: Path, quick_runs: Folders, repo: Path) -> None:
    spec = {
        "name": "quick",
        "replicates": 4,
        "seed": 2024,
        "base": {"preset": "reference", "protocol": "classic-split"},
        "set": {"learner.memory_length": 30},
        "grid": {
            "learner.learning_rate": {"logspace": [1e-5, 1e-4, 3]},
            "learner.exploration_std": [1e-4, 2e-4, 4e-4],
        },
        "output": {
            "traces": "subset",
            "trace_where": {"learner.exploration_std": 2e-4},
            "trace_replicates": [0],
            "trace_every": 5,
        },
    }
    frame = gaitsweep.run(spec, out=tmp_path / "dict", progress=False)
    assert_frame_equal(frame, quick_runs.frame)
    manifest = (tmp_path / "dict" / "manifest.json").read_text()
    assert '"spec_path": "<spec dict>"' in manifest, manifest[:400]


def test_set_is_the_commands_set(tmp_path: Path, cli: Cli, quick: Path) -> None:
    # The package writes each value as the command line would be given it
    # (the overrides are kept in the folder's manifest and tables).
    cli.ok(
        "run",
        quick,
        "--out",
        tmp_path / "cli",
        "--set",
        "replicates=1",
        "--set",
        "grid.learner.exploration_std=[0.0002]",
    )
    # (2e-4: the exploration quick.toml's traces are kept at.)
    frame = gaitsweep.run(
        quick,
        out=tmp_path / "api",
        set={"replicates": 1, "grid.learner.exploration_std": [2e-4]},
        progress=False,
    )
    assert frame.height == 3
    assert (tmp_path / "api" / "summary.parquet").read_bytes() == (tmp_path / "cli" / "summary.parquet").read_bytes()


def test_a_run_that_merges_nothing_returns_the_columns_without_rows(
    tmp_path: Path, quick: Path, quick_runs: Folders
) -> None:
    out = tmp_path / "part"
    partial = gaitsweep.run(quick, out=out, max_jobs=5, progress=False)
    assert partial.height == 0
    assert partial.schema == quick_runs.frame.schema
    assert not (out / "summary.parquet").exists()
    shard = gaitsweep.run(quick, out=tmp_path / "shards", shard=(1, 2), progress=False)
    assert shard.height == 0 and shard.schema == quick_runs.frame.schema
    gaitsweep.run(quick, out=tmp_path / "shards", shard="2/2", progress=False)
    # The run without a shard finds every job done and merges them.
    merged = gaitsweep.run(quick, out=tmp_path / "shards", progress=False)
    assert_frame_equal(merged, quick_runs.frame)
    finished = gaitsweep.run(quick, out=out, progress=False)
    assert_frame_equal(finished, quick_runs.frame)


def test_to_pandas_gives_pandas(quick_runs: Folders, quick: Path) -> None:
    frame = gaitsweep.run(quick, out=quick_runs.api, progress=False, to="pandas")
    assert isinstance(frame, pd.DataFrame)
    assert len(frame) == QUICK_JOBS
    pd.testing.assert_frame_equal(frame, quick_runs.frame.to_pandas())


def test_damaged_journal_lines_are_a_warning(tmp_path: Path, quick: Path) -> None:
    out = tmp_path / "hurt"
    gaitsweep.run(quick, out=out, max_jobs=2, progress=False)
    journal = out / "parts" / "journal-torn.jsonl"
    journal.write_text('{"id": "torn')
    with pytest.warns(RuntimeWarning) as caught:
        frame = gaitsweep.run(quick, out=out, progress=False)
    assert frame.height == QUICK_JOBS
    message = str(caught[0].message)
    assert message == (
        f"skipped 1 damaged journal line(s) ({journal} line 1: not a complete line); "
        "their jobs count as not done and run again"
    ), message


def test_plan_is_plan_json(cli: Cli, quick: Path) -> None:
    timing = {"seconds_per_job", "estimated_seconds", "estimated_bytes"}
    ours = gaitsweep.plan(quick, threads=2)
    theirs = cli.json("plan", quick, "--json", "--threads", 2)
    assert ours.keys() == theirs.keys()
    assert {k: v for k, v in ours.items() if k not in timing} == {k: v for k, v in theirs.items() if k not in timing}
    assert ours["jobs"] == QUICK_JOBS and ours["estimated_seconds"] > 0
    assert [a["path"] for a in ours["axes"]] == ["learner.learning_rate", "learner.exploration_std"]
    small = gaitsweep.plan(quick, set={"replicates": 1})
    assert small["jobs"] == 9
