"""The Python package's tests: `gaitsweep` as installed by `pip install .`
(tests/python_package.rs installs it into target/python-package-venv and
runs this suite), checked against the command line built from the same
source. Every comparison runs the binary and the package on the same
inputs: the package must give the command's bytes, objects and messages.

Environment (set by tests/python_package.rs):
GAITSWEEP_BIN      the `gaitsweep` binary cargo built
GAITSWEEP_REPO     the repository (sweeps/, protocols/)
GAITSWEEP_VERSION  the crate's version
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

import gaitsweep


@dataclass
class Cli:
    """The binary, run as a test runs a command."""

    exe: str

    def __call__(self, *args: object, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [self.exe, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600, check=False
        )

    def ok(self, *args: object, cwd: Path | None = None) -> str:
        o = self(*args, cwd=cwd)
        assert o.returncode == 0, f"gaitsweep {args}: exit {o.returncode}\n{o.stdout}{o.stderr}"
        return o.stdout

    def json(self, *args: object, cwd: Path | None = None) -> Any:
        return json.loads(self.ok(*args, cwd=cwd))

    def error(self, *args: object, code: int = 2, cwd: Path | None = None) -> str:
        """The message the command prints after `error: ` (it must fail with `code`)."""
        o = self(*args, cwd=cwd)
        assert o.returncode == code, f"gaitsweep {args}: exit {o.returncode}, not {code}\n{o.stdout}{o.stderr}"
        assert o.stderr.startswith("error: ") and o.stderr.endswith("\n"), o.stderr
        return o.stderr[len("error: ") : -1]


def _env(name: str) -> str:
    value = os.environ.get(name)
    if not value:
        pytest.exit(f"{name} is not set: run this suite through `cargo test --test python_package`", returncode=2)
    return value


@pytest.fixture(scope="session")
def cli() -> Cli:
    return Cli(_env("GAITSWEEP_BIN"))


@pytest.fixture(scope="session")
def repo() -> Path:
    return Path(_env("GAITSWEEP_REPO"))


@pytest.fixture(scope="session")
def quick(repo: Path) -> Path:
    return repo / "sweeps" / "quick.toml"


@dataclass
class Folders:
    """sweeps/quick.toml run once by the command line and once by the package."""

    cli: Path
    api: Path
    frame: Any  # what gaitsweep.run returned


@pytest.fixture(scope="session")
def quick_runs(tmp_path_factory: pytest.TempPathFactory, cli: Cli, quick: Path) -> Iterator[Folders]:
    root = tmp_path_factory.mktemp("quick")
    cli.ok("run", quick, "--out", root / "cli")
    frame = gaitsweep.run(quick, out=root / "api", progress=False)
    yield Folders(cli=root / "cli", api=root / "api", frame=frame)
    shutil.rmtree(root)


def without_clock(v: dict[str, Any]) -> dict[str, Any]:
    """A `simulate` object without the wall-clock figures (they differ run to run)."""
    return {k: x for k, x in v.items() if k not in ("wall_seconds", "us_per_stride")}


# The short split of tests/fit.rs: 20 s tied, 600 s split, about 590 strides.
SHORT_SPLIT = """
name = "short-split"
transition = 10.0
[[phases]]
label = "baseline"
duration = 20.0
belt1 = -0.375
belt2 = -0.375
[[phases]]
label = "split"
duration = 600.0
belt1 = -0.5
belt2 = -0.25
"""
