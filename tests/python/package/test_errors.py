"""Errors: bad input is `gaitsweep.BadInput` (a ValueError) with the command
line's message and nothing written; a failure of the file system is an
OSError; the model's own failure a RuntimeError; and each has the
command's message."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import polars as pl
import pytest

import gaitsweep
from conftest import Cli, Folders


def raised(call: Callable[[], Any], kind: type[BaseException]) -> str:
    with pytest.raises(kind) as e:
        call()
    assert type(e.value) is kind, f"{type(e.value).__name__}: {e.value}"
    return str(e.value)


def test_bad_input_is_a_value_error_with_the_commands_message(cli: Cli, tmp_path: Path, quick: Path) -> None:
    assert issubclass(gaitsweep.BadInput, ValueError)
    assert gaitsweep.BadInput.__module__ == "gaitsweep"
    bad_spec = tmp_path / "bad.toml"
    bad_spec.write_text('name = "bad"\n[grid]\n"learner.learning_rat" = [1e-4]\n')
    out = tmp_path / "out"
    cases: list[tuple[Callable[[], Any], list[object]]] = [
        (lambda: gaitsweep.simulate(set={"learner.learning_rat": 1}), ["simulate", "--set", "learner.learning_rat=1"]),
        (
            lambda: gaitsweep.simulate(set={"noise.energy_additive": -1}),
            ["simulate", "--set", "noise.energy_additive=-1"],
        ),
        (lambda: gaitsweep.simulate(preset="nope"), ["simulate", "--preset", "nope"]),
        (lambda: gaitsweep.simulate(protocol="nope"), ["simulate", "--protocol", "nope"]),
        (lambda: gaitsweep.simulate(strides=0), ["simulate", "--strides", "0"]),
        (lambda: gaitsweep.run(bad_spec, out=out, progress=False), ["run", bad_spec, "--out", out]),
        (
            lambda: gaitsweep.run(quick, out=out, threads=0, progress=False),
            ["run", quick, "--out", out, "--threads", 0],
        ),
        (
            lambda: gaitsweep.run(quick, out=out, shard="3/2", progress=False),
            ["run", quick, "--out", out, "--shard", "3/2"],
        ),
        (
            lambda: gaitsweep.run(quick, out=out, set={"replicates": 0}),
            ["run", quick, "--out", out, "--set", "replicates=0"],
        ),
        (lambda: gaitsweep.plan(tmp_path / "nope.toml"), ["plan", tmp_path / "nope.toml"]),
        (lambda: gaitsweep.locate(quick, out=out), ["locate", quick, "--out", out]),
        (lambda: gaitsweep.optimum(belt1=0.1), ["optimum", "--belt1", "0.1", "--json"]),
        (
            lambda: gaitsweep.fit(tmp_path / "nope.csv", free={"learner.learning_rate": (1e-5, 1e-3)}),
            ["fit", tmp_path / "nope.csv", "--free", "learner.learning_rate=1e-05..0.001"],
        ),
        (
            lambda: gaitsweep.fit(tmp_path / "nope.csv", free={"learner.learning_rate": (1e-3, 1e-5)}),
            ["fit", tmp_path / "nope.csv", "--free", "learner.learning_rate=0.001..1e-05"],
        ),
        (lambda: gaitsweep.report(tmp_path), ["report", tmp_path]),
    ]
    for call, args in cases:
        expected = cli.error(*args)
        assert raised(call, gaitsweep.BadInput) == expected, args
    assert not out.exists(), "bad input writes nothing"


def test_the_package_refuses_what_the_command_line_could_not_be_given(tmp_path: Path, quick: Path) -> None:
    out = tmp_path / "out"
    assert raised(lambda: gaitsweep.run(quick, out=out, to="numpy"), gaitsweep.BadInput) == (  # type: ignore[call-overload]
        'to = \'numpy\': expected "polars" or "pandas"'
    )
    assert (
        raised(lambda: gaitsweep.simulate(seed=-1), gaitsweep.BadInput)
        == "seed = -1: must be a whole number, at least 0"
    )
    assert "set['learner.learning_rate']: object" in raised(
        lambda: gaitsweep.simulate(set={"learner.learning_rate": object()}),
        TypeError,
    )
    assert raised(lambda: gaitsweep.run(quick, out=out, progress=3), TypeError).startswith(  # type: ignore[call-overload]
        "progress: None, True, False or a callable"
    )
    assert raised(lambda: gaitsweep.load(out, "nope"), gaitsweep.BadInput).startswith(  # type: ignore[call-overload]
        "table = 'nope': expected one of"
    )
    assert raised(lambda: gaitsweep.load(out), gaitsweep.BadInput) == f"{out}: no such folder"
    assert not out.exists()


def test_a_file_system_failure_is_an_os_error_with_the_commands_message(
    cli: Cli, tmp_path: Path, quick_runs: Folders
) -> None:
    # A fit whose file cannot be written: a folder where fit.json goes.
    walked = gaitsweep.simulate(strides=300, trace=True)["trace"]
    data = tmp_path / "data.csv"
    walked.select(
        (pl.col("stride") - pl.col("stride").min() + 1).alias("stride"), "step_length_asymmetry"
    ).gather_every(10).with_columns(pl.lit(0.005).alias("step_length_asymmetry_sd")).write_csv(data)
    out = tmp_path / "fitted"
    (out / "fit.json").mkdir(parents=True)
    budget = ["--replicates", 1, "--start-points", 2, "--max-iters", 3, "--set", "protocol.strides=300"]
    expected = cli.error("fit", data, "--free", "learner.learning_rate=1e-05..0.001", "--out", out, *budget, code=1)
    assert expected.endswith("fit.json: Is a directory (os error 21)"), expected
    message = raised(
        lambda: gaitsweep.fit(
            data,
            free={"learner.learning_rate": (1e-5, 1e-3)},
            out=out,
            replicates=1,
            start_points=2,
            max_iters=3,
            set={"protocol.strides": 300},
        ),
        OSError,
    )
    assert message == expected
    # A file where the report's folder goes is the user's to move: bad input, as for the command.
    folder = tmp_path / "copy"
    shutil.copytree(quick_runs.api, folder)
    (folder / "report").write_text("a file where the report's folder goes")
    expected = cli.error("report", folder, code=2)
    assert raised(lambda: gaitsweep.report(folder), gaitsweep.BadInput) == expected


def test_the_models_own_failure_is_a_runtime_error_with_the_commands_message(cli: Cli) -> None:
    # Set-points behind the body: the walker falls at the starting point.
    setting = "learner.initial_set_points.0"
    expected = cli.error("optimum", "--set", f"{setting}=-0.1", "--learn-strides", 0, "--json", code=1)
    message = raised(lambda: gaitsweep.optimum(set={setting: -0.1}, learn_strides=0), RuntimeError)
    assert message == expected
