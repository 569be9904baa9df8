# The compiled module (python/src/lib.rs): the commands' bodies. Private:
# call the functions of `gaitsweep` instead, which convert the arguments.
from os import PathLike
from pathlib import Path
from typing import Callable

from typing_extensions import TypeAlias

_Path: TypeAlias = str | PathLike[str]

__version__: str

class BadInput(ValueError):
    """The user's input is wrong (a spec, an argument, a folder): the message
    is the command line's."""

def main(argv: list[str]) -> int: ...
def plan(spec: _Path, text: str | None, set: list[str], threads: int | None, yes: bool) -> str: ...
def run(
    spec: _Path,
    text: str | None,
    set: list[str],
    out: _Path | None,
    threads: int | None,
    shard: str | None,
    max_jobs: int | None,
    fresh: bool,
    yes: bool,
    progress: Callable[[int, int], object] | None,
) -> tuple[Path | None, bytes | None, str | None]: ...
def locate(
    spec: _Path,
    text: str | None,
    set: list[str],
    out: _Path | None,
    threads: int | None,
    fresh: bool,
) -> Path: ...
def simulate(
    config: _Path | None,
    preset: str | None,
    protocol: str | None,
    set: list[str],
    seed: int,
    strides: int | None,
    trace: bool,
) -> tuple[str, bytes | None]: ...
def fit(
    data: _Path,
    free: list[str],
    config: _Path | None,
    preset: str | None,
    protocol: str | None,
    set: list[str],
    replicates: int,
    seed: int,
    start_points: int | None,
    max_iters: int | None,
    out: _Path | None,
) -> tuple[str, str | None]: ...
def optimum(
    config: _Path | None,
    preset: str | None,
    protocol: str | None,
    set: list[str],
    belt1: float,
    belt2: float,
    learn_strides: int,
    seed: int,
    max_iters: int,
    landscape: _Path | None,
    landscape_points: int,
    landscape_step: float,
) -> str: ...
def report(
    folder: _Path,
    noise: str | None,
    rate: str | None,
    conditions: tuple[list[str], list[str]],
    lock_threshold: float | None,
    measures: list[str],
) -> Path: ...
