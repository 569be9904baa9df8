"""A `[design]` and names as values from Python: a spec dict with a Sobol'
design inside a grid of learner variants named by their names plans, runs
and reports as the command does with the same spec as a file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import polars as pl
import pytest
from polars.testing import assert_frame_equal

import gaitsweep
from conftest import Cli

SPEC: dict[str, Any] = {
    "name": "design",
    "replicates": 2,
    "seed": 5,
    "base": {"preset": "reference", "protocol": "classic-split"},
    "set": {"protocol.strides": 300, "protocol.phases.0.duration": 60.0, "protocol.phases.1.duration": 20.0},
    "grid": {"learner.model_update": ["window", "rls"]},
    "design": {
        "kind": "sobol",
        "samples": 4,
        "second_order": False,
        "scramble": False,
        "parameters": {
            "learner.exploration_std": {"range": [1e-4, 4e-4]},
            "noise.motor_unresolved": {"range": [0.0, 1e-3]},
        },
    },
}

# The same spec as the command line reads it.
SPEC_FILE = """name = "design"
replicates = 2
seed = 5
[base]
preset = "reference"
protocol = "classic-split"
[set]
"protocol.strides" = 300
"protocol.phases.0.duration" = 60.0
"protocol.phases.1.duration" = 20.0
[grid]
"learner.model_update" = ["window", "rls"]
[design]
kind = "sobol"
samples = 4
second_order = false
scramble = false
[design.parameters]
"learner.exploration_std" = { range = [1e-4, 4e-4] }
"noise.motor_unresolved" = { range = [0.0, 1e-3] }
"""

# 2 grid cells x 4 samples x (2 + 2) rows x 2 replicates.
JOBS = 64


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory, cli: Cli) -> tuple[Path, Path, pl.DataFrame]:
    """The spec run by the command (from the file) and by the package (from the dict)."""
    root = tmp_path_factory.mktemp("design")
    spec = root / "design.toml"
    spec.write_text(SPEC_FILE)
    cli.ok("run", spec, "--out", root / "cli")
    frame = gaitsweep.run(SPEC, out=root / "api", progress=False)
    return root / "cli", root / "api", frame


def test_a_design_dict_plans_as_the_file_does(cli: Cli, tmp_path: Path) -> None:
    spec = tmp_path / "design.toml"
    spec.write_text(SPEC_FILE)
    ours = gaitsweep.plan(SPEC, threads=2)
    theirs = cli.json("plan", spec, "--json", "--threads", 2)
    assert ours["design"] == theirs["design"]
    assert ours["design"]["kind"] == "sobol" and ours["design"]["rows"] == 16
    assert ours["jobs"] == theirs["jobs"] == JOBS
    assert gaitsweep.plan(SPEC, set={"design.samples": 8})["jobs"] == 2 * JOBS
    # A protocol axis builds each job from its protocol: the union of their summary columns.
    protocols = {**SPEC, "grid": {"protocol": ["classic-split", "split-savings"]}}
    axis = '"protocol" = ["classic-split", "split-savings"]'
    spec.write_text(SPEC_FILE.replace('"learner.model_update" = ["window", "rls"]', axis))
    ours, theirs = gaitsweep.plan(protocols, threads=2), cli.json("plan", spec, "--json", "--threads", 2)
    assert ours["columns"] == theirs["columns"] and ours["jobs"] == theirs["jobs"] == JOBS
    assert ours["columns"] > gaitsweep.plan(SPEC, threads=2)["columns"], "split1.* and split2.* beside split.*"


def test_a_design_dict_runs_the_jobs_of_the_file_with_names_as_strings(
    folders: tuple[Path, Path, pl.DataFrame],
) -> None:
    cli, api, frame = folders
    assert frame.height == JOBS
    assert_frame_equal(frame, pl.read_parquet(cli / "summary.parquet"))
    assert frame.schema["learner.model_update"] == pl.String
    assert sorted(frame["learner.model_update"].unique()) == ["rls", "window"]
    assert frame.schema["design.row"] == pl.Int64
    assert sorted(frame["design.row"].unique()) == list(range(16))


def test_report_of_a_design_writes_the_commands_sensitivity_table(
    cli: Cli, folders: tuple[Path, Path, pl.DataFrame]
) -> None:
    cli_dir, api_dir, _ = folders
    cli.ok("report", cli_dir, "--measure", "sla", "--measure", "fell")
    assert gaitsweep.report(api_dir, measures=["sla", "fell"]) == api_dir / "report"
    ours = pl.read_parquet(api_dir / "report" / "sensitivity.parquet")
    assert_frame_equal(ours, pl.read_parquet(cli_dir / "report" / "sensitivity.parquet"))
    assert sorted(ours["measure"].unique()) == ["fell", "sla"]
    csv = [d / "report" / "sensitivity.csv" for d in (api_dir, cli_dir)]
    assert csv[0].read_bytes() == csv[1].read_bytes()
    with pytest.raises(TypeError, match="measures: a list of column names"):
        gaitsweep.report(api_dir, measures="sla")
    with pytest.raises(gaitsweep.BadInput) as e:
        gaitsweep.report(api_dir, measures=["split.sla_lat"])
    assert str(e.value) == cli.error("report", cli_dir, "--measure", "split.sla_lat")
