"""`gaitsweep.simulate` against `gaitsweep simulate --json` and `--trace`."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import polars as pl
from polars.testing import assert_frame_equal

import gaitsweep
from conftest import SHORT_SPLIT, Cli, without_clock
from gaitsweep import _gaitsweep


def test_simulate_is_simulate_json(cli: Cli) -> None:
    ours = gaitsweep.simulate(strides=120, seed=3)
    theirs = cli.json("simulate", "--strides", 120, "--json", "--seed", 3)
    assert ours.keys() == theirs.keys()
    assert without_clock(ours) == without_clock(theirs)
    assert ours["strides"] == 120 and ours["fell"] is False and len(ours["phases"]) == 4
    assert ours["wall_seconds"] > 0


def test_simulate_takes_the_commands_configuration(cli: Cli, tmp_path: Path) -> None:
    protocol = tmp_path / "short.toml"
    protocol.write_text(SHORT_SPLIT)
    config = tmp_path / "c.toml"
    config.write_text("[learner]\nlearning_rate = 2e-4\n")
    ours = gaitsweep.simulate(
        config=config, preset="seed2021", protocol=str(protocol), set={"learner.exploration_std": 3e-4}, seed=9
    )
    theirs = cli.json(
        "simulate", "--config", config, "--preset", "seed2021", "--protocol", protocol,
        "--set", "learner.exploration_std=0.0003", "--seed", 9, "--json",
    )  # fmt: skip
    assert without_clock(ours) == without_clock(theirs)
    assert ours["protocol"] == "short-split"
    # A fall, as the command line's own test makes one.
    fell = gaitsweep.simulate(strides=50, set={"learner.initial_set_points.0": -0.1})
    assert fell["fell"] is True and fell["fall"]["reason"] == "below_foot" and fell["strides"] == 0


def test_the_trace_is_the_table_trace_writes(cli: Cli, tmp_path: Path) -> None:
    path = tmp_path / "t.parquet"
    cli.ok("simulate", "--strides", 40, "--set", "learner.learning_rate=0.0003", "--trace", path)
    out = gaitsweep.simulate(strides=40, set={"learner.learning_rate": 3e-4}, trace=True)
    assert isinstance(out["trace"], pl.DataFrame)
    assert_frame_equal(out["trace"], pl.read_parquet(path))
    assert out["trace"].height == 40
    # The bytes themselves, metadata (configuration, seed, version, platform) included.
    _, records = _gaitsweep.simulate(None, "reference", "classic-split", ["learner.learning_rate=0.0003"], 1, 40, True)
    assert records == path.read_bytes()
    assert "trace" not in gaitsweep.simulate(strides=40)
    frame = gaitsweep.simulate(strides=40, trace=True, to="pandas")["trace"]
    assert isinstance(frame, pd.DataFrame) and len(frame) == 40
