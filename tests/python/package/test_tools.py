"""`locate`, `fit`, `optimum`, `report` and `load`, each on a small case,
against the command that does the same."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd
import polars as pl
import pytest
from polars.testing import assert_frame_equal

import gaitsweep
from conftest import SHORT_SPLIT, Cli, Folders

# One cell of sweeps/locate_cost.toml, searched with few jobs.
SMALL_SEARCH = {
    "grid.learner.learning_rate": [1e-4],
    "grid.learner.exploration_std": [2e-4],
    "grid.learner.trust_region": [0.25],
    "locate.replicates": 2,
    "locate.per_round": 2,
    "locate.precision": 0.5,
    "locate.max_jobs": 16,
}


def test_locate_is_the_commands_search(cli: Cli, tmp_path: Path, repo: Path) -> None:
    spec = repo / "sweeps" / "locate_cost.toml"
    sets = [a for k, v in SMALL_SEARCH.items() for a in ("--set", f"{k}={json.dumps(v)}")]
    cli.ok("locate", spec, "--out", tmp_path / "cli", *sets)
    thresholds = gaitsweep.locate(spec, out=tmp_path / "api", set=SMALL_SEARCH)
    assert thresholds.height == 1
    assert {"level", "level_low", "level_high", "status", "probes", "jobs"} <= set(thresholds.columns)
    assert_frame_equal(thresholds, pl.read_parquet(tmp_path / "cli" / "thresholds.parquet"))
    assert_frame_equal(gaitsweep.load(tmp_path / "api", "thresholds"), thresholds)
    for name in ["thresholds.parquet", "summary.parquet"]:
        assert (tmp_path / "api" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    # Again: resumed, nothing left to run, the same answer.
    assert_frame_equal(gaitsweep.locate(spec, out=tmp_path / "api", set=SMALL_SEARCH, to="polars"), thresholds)
    assert isinstance(gaitsweep.locate(spec, out=tmp_path / "api", set=SMALL_SEARCH, to="pandas"), pd.DataFrame)


@pytest.fixture(scope="module")
def measured(tmp_path_factory: pytest.TempPathFactory, cli: Cli) -> tuple[Path, Path, pl.DataFrame]:
    """A short split walked at a known learning rate, as data to fit: the
    protocol file, the CSV and the same data as a DataFrame."""
    root = tmp_path_factory.mktemp("fit")
    protocol = root / "short.toml"
    protocol.write_text(SHORT_SPLIT)
    trace = gaitsweep.simulate(protocol=str(protocol), set={"learner.learning_rate": 6e-5}, seed=1000, trace=True)
    strides = pl.col("stride") - pl.col("stride").min() + 1
    data = (
        trace["trace"]
        .select(strides.alias("stride"), pl.col("step_length_asymmetry"))
        .gather_every(5)
        .with_columns(pl.lit(0.005).alias("step_length_asymmetry_sd"))
    )
    csv = root / "data.csv"
    data.write_csv(csv)
    return protocol, csv, data


FIT = {"replicates": 2, "start_points": 4, "max_iters": 10}


def test_fit_is_fit_json(cli: Cli, measured: tuple[Path, Path, pl.DataFrame]) -> None:
    protocol, csv, data = measured
    free = {"learner.learning_rate": (1e-5, 1e-3)}
    theirs = cli.json(
        "fit", csv, "--protocol", protocol, "--free", "learner.learning_rate=1e-05..0.001",
        "--replicates", 2, "--start-points", 4, "--max-iters", 10, "--json",
    )  # fmt: skip
    ours = gaitsweep.fit(csv, free=free, protocol=str(protocol), **FIT)  # type: ignore[arg-type]
    assert ours == theirs
    rate = ours["parameters"]["learner.learning_rate"]
    assert rate["low"] <= rate["value"] <= rate["high"]
    # The same data as DataFrames: the same fit, named <DataFrame>.
    for frame in [data, data.to_pandas()]:
        answer = gaitsweep.fit(frame, free=free, protocol=str(protocol), **FIT)  # type: ignore[arg-type]
        assert answer["data"] == "<DataFrame>"
        assert {k: v for k, v in answer.items() if k != "data"} == {k: v for k, v in ours.items() if k != "data"}


def test_a_data_frames_errors_name_it(measured: tuple[Path, Path, pl.DataFrame]) -> None:
    protocol, _, data = measured
    bad = data.rename({"step_length_asymmetry": "step_length_asymetry"})
    with pytest.raises(gaitsweep.BadInput) as e:
        gaitsweep.fit(bad, free={"learner.learning_rate": (1e-5, 1e-3)}, protocol=str(protocol))
    message = str(e.value)
    assert message.startswith("<DataFrame>: column `step_length_asymetry` is not a trace column"), message
    assert "gaitsweep-fit-" not in message


def test_a_failed_fit_is_a_runtime_error_and_infinite_starts_a_warning(
    cli: Cli, measured: tuple[Path, Path, pl.DataFrame]
) -> None:
    """Without the trust region the fastest learning rates fall: some start
    points (a warning, as the command prints it), or all (no fit: the
    model's failure, exit 1, a RuntimeError, not an OSError)."""
    protocol, csv, _ = measured
    budget = {"replicates": 2, "start_points": 5, "max_iters": 10}

    def command(low: str, high: str) -> list[object]:
        return [
            "fit", csv, "--protocol", protocol, "--set", "learner.trust_region=0",
            "--free", f"learner.learning_rate={low}..{high}",
            "--replicates", 2, "--start-points", 5, "--max-iters", 10, "--json",
        ]  # fmt: skip

    def fit(low: float, high: float) -> dict[str, Any]:
        free = {"learner.learning_rate": (low, high)}
        return gaitsweep.fit(csv, free=free, protocol=str(protocol), set={"learner.trust_region": 0}, **budget)  # type: ignore[arg-type]

    theirs = cli(*command("1e-05", "0.001"))
    assert theirs.returncode == 0 and theirs.stderr.startswith("warning: "), theirs.stderr
    with pytest.warns(RuntimeWarning) as caught:
        ours = fit(1e-5, 1e-3)
    assert [str(w.message) for w in caught] == [theirs.stderr[len("warning: ") :].rstrip("\n")]
    assert ours == json.loads(theirs.stdout) and ours["infinite_starts"] == 2
    expected = cli.error(*command("0.003", "0.03"), code=1)
    assert expected.startswith("no fit: the objective is infinite at every point searched"), expected
    with pytest.raises(RuntimeError) as e:
        fit(3e-3, 3e-2)
    assert type(e.value) is RuntimeError and str(e.value) == expected


def test_optimum_is_optimum_json(cli: Cli, tmp_path: Path) -> None:
    theirs = cli.json("optimum", "--learn-strides", 2000, "--max-iters", 300, "--json")
    ours = gaitsweep.optimum(learn_strides=2000, max_iters=300)
    assert ours == theirs
    assert set(ours) >= {"speeds", "start", "optimum", "iterations", "learned"}
    # With the landscape, into one folder in turn: the same answer and files.
    walk = ["--landscape", tmp_path / "l", "--landscape-points", 2, "--landscape-step", 0.05]
    theirs = cli.json(
        "optimum", "--belt1", -0.5, "--belt2", -0.25, "--learn-strides", 0, "--max-iters", 300, "--json", *walk
    )
    ours = gaitsweep.optimum(
        belt1=-0.5, belt2=-0.25, learn_strides=0, max_iters=300, landscape=tmp_path / "l", landscape_points=2,
        landscape_step=0.05,
    )  # fmt: skip
    assert ours == theirs and ours["landscape"]["points"] > 0


def test_report_writes_what_the_command_writes(cli: Cli, tmp_path: Path, quick_runs: Folders) -> None:
    import shutil

    folder = tmp_path / "quick"
    shutil.copytree(quick_runs.api, folder)
    cli.ok("report", folder)
    written = {p.relative_to(folder): p.read_bytes() for p in sorted((folder / "report").rglob("*")) if p.is_file()}
    assert any(p.suffix == ".png" for p in written) and Path("report/report.md") in written
    assert gaitsweep.report(folder) == folder / "report"
    again = {p.relative_to(folder): p.read_bytes() for p in sorted((folder / "report").rglob("*")) if p.is_file()}
    assert again.keys() == written.keys()
    for p, data in written.items():
        assert again[p] == data, f"{p}: the package's bytes differ from the command's"


def test_report_where_is_the_commands_where(cli: Cli, tmp_path: Path, quick_runs: Folders) -> None:
    import shutil

    folder = tmp_path / "quick"
    shutil.copytree(quick_runs.api, folder)
    cli.ok("report", folder, "--where", "learner.exploration_std=[1e-4, 2e-4]")
    md = (folder / "report" / "report.md").read_text()
    assert "--where learner.exploration_std = 1e-4 or 2e-4: the figures draw the chosen panels" in md
    gaitsweep.report(folder, where={"learner.exploration_std": [1e-4, 2e-4]})
    assert (folder / "report" / "report.md").read_text() == md
    with pytest.raises(gaitsweep.BadInput) as e:
        gaitsweep.report(folder, where={"learner.exploration_std": 3e-4})
    assert str(e.value) == "--where learner.exploration_std=0.0003: no job has this value (its values: 1e-4, 2e-4, 4e-4)"
    with pytest.raises(TypeError):
        gaitsweep.report(folder, where={"learner.exploration_std": object()})


def test_load_reads_the_folders_tables(quick_runs: Folders) -> None:
    folder = quick_runs.api
    for table, file in [
        ("summary", "summary.parquet"),
        ("timings", "timings.parquet"),
        ("traces", "traces/traces.parquet"),
    ]:
        assert_frame_equal(gaitsweep.load(folder, table), pl.read_parquet(folder / file))  # type: ignore[call-overload]
    assert_frame_equal(gaitsweep.load(folder), quick_runs.frame)
    assert isinstance(gaitsweep.load(folder, "traces", to="pandas"), pd.DataFrame)
    with pytest.raises(gaitsweep.BadInput) as e:
        gaitsweep.load(folder, "thresholds")
    assert str(e.value) == f"{folder}: no thresholds.parquet: not the folder of a search (gaitsweep.locate)"


def test_tables_read_through_pyarrow_are_the_same(quick_runs: Folders, monkeypatch: pytest.MonkeyPatch) -> None:
    """Where Polars is too old to read gaitsweep's files (Python 3.9), the
    tables are read through pyarrow: the same frames."""
    folder = quick_runs.api
    native = {table: gaitsweep.load(folder, table) for table in ["summary", "traces"]}  # type: ignore[call-overload]
    walked = gaitsweep.simulate(strides=40, trace=True)
    monkeypatch.setattr(gaitsweep, "_read_through_pyarrow", lambda: True)
    for table, frame in native.items():
        assert_frame_equal(gaitsweep.load(folder, table), frame)  # type: ignore[call-overload]
    assert_frame_equal(gaitsweep.simulate(strides=40, trace=True)["trace"], walked["trace"])
