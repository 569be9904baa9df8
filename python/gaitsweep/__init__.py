"""gaitsweep: reproducible parameter sweeps of an exploration-based model of
human locomotor adaptation, from Python.

The functions are the commands of the ``gaitsweep`` command line, run by
the same compiled code: :func:`run` writes the folder ``gaitsweep run``
writes, byte for byte, and returns its summary; :func:`simulate`,
:func:`plan`, :func:`fit` and :func:`optimum` return the object the
command's ``--json`` prints. Keyword arguments are the command's flags.

* ``spec`` is a path to a sweep TOML, or a dict of the same structure
  (``{"name": "quick", "replicates": 4, "grid": {...}, ...}``);
* ``set`` is a dict of dotted paths to values, each one ``--set PATH=VALUE``
  (``{"replicates": 2, "learner.learning_rate": 5e-4}``);
* tables are Polars DataFrames; ``to="pandas"`` gives pandas ones.

Bad input raises :class:`BadInput` (a ``ValueError``) with the command
line's message; a failure of the file system raises ``OSError``. While a
sweep runs, other Python threads keep running, Ctrl-C (a kernel interrupt)
stops it cleanly once the jobs in flight are recorded (call :func:`run`
again to resume),
and a tqdm bar shows progress when tqdm is installed.
"""

from __future__ import annotations

import importlib.util
import io
import json
import os
import re
import tempfile
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Union, overload

from . import _gaitsweep as _native
from ._gaitsweep import BadInput, __version__
from ._progress import Progress, ProgressCallback
from ._progress import reporter as _reporter
from ._toml import assignments as _assignments
from ._toml import document as _document

if TYPE_CHECKING:
    import pandas as pd
    import polars as pl
    from typing_extensions import TypeAlias

__all__ = [
    "BadInput",
    "Progress",
    "ProgressCallback",
    "__version__",
    "fit",
    "load",
    "locate",
    "optimum",
    "plan",
    "report",
    "run",
    "simulate",
]

PathLike: TypeAlias = Union[str, "os.PathLike[str]"]
Spec: TypeAlias = Union[str, "os.PathLike[str]", Mapping[str, object]]
"""A path to a sweep TOML, or a dict of the same structure (its values
bools, ints, floats, strings, and lists and dicts of them)."""
Settings: TypeAlias = Mapping[str, object]
"""Dotted paths to values (bools, ints, floats, strings, lists, dicts):
each one a ``--set PATH=VALUE``."""
Shard: TypeAlias = Union[str, tuple[int, int]]
"""``"I/N"`` or ``(I, N)``: the I-th of N shards, 1 <= I <= N."""
Data: TypeAlias = Union[str, "os.PathLike[str]", "pl.DataFrame", "pd.DataFrame"]
"""A measured time course: a CSV file as ``gaitsweep fit`` reads it, or a
DataFrame with the same columns."""
Table: TypeAlias = Literal["summary", "timings", "traces", "thresholds"]

# The name a spec given as a dict goes by in messages and in its folder's
# manifest; the paths inside it are relative to the working directory.
_SPEC_DICT = "<spec dict>"
# The name a DataFrame given to `fit` goes by in messages and its answer.
_DATA_FRAME = "<DataFrame>"

_TABLES = {
    "summary": ("summary.parquet",),
    "timings": ("timings.parquet",),
    "traces": ("traces", "traces.parquet"),
    "thresholds": ("thresholds.parquet",),
}


def _source(spec: Spec) -> tuple[str, str | None]:
    """The spec's path for the compiled module, and its TOML if a dict."""
    if isinstance(spec, Mapping):
        return _SPEC_DICT, _document(spec)
    if isinstance(spec, (str, os.PathLike)):
        return os.fspath(spec), None
    raise TypeError(f"spec: a path to a sweep TOML or a dict of the same structure, not {type(spec).__name__}")


def _path(p: PathLike | None, name: str) -> str | None:
    if p is None:
        return None
    if not isinstance(p, (str, os.PathLike)):
        raise TypeError(f"{name}: a path, not {type(p).__name__}")
    return os.fspath(p)


def _whole(name: str, n: object) -> None:
    """Refuses a count that is not a whole number >= 0 (the command line's
    flags cannot be given one); the range is checked where the command
    checks it."""
    if n is None:
        return
    if isinstance(n, bool) or not isinstance(n, int):
        raise TypeError(f"{name}: a whole number, not {type(n).__name__} {n!r}")
    if n < 0:
        raise BadInput(f"{name} = {n}: must be a whole number, at least 0")


def _shard(shard: Shard | None) -> str | None:
    if shard is None or isinstance(shard, str):
        return shard
    if isinstance(shard, tuple) and len(shard) == 2 and all(isinstance(k, int) for k in shard):
        return f"{shard[0]}/{shard[1]}"
    raise TypeError(f'shard: "I/N" or a pair (I, N), not {shard!r}')


def _check_to(to: str) -> None:
    """Refuses an unknown `to`, and pandas without pandas and pyarrow, before
    anything runs."""
    if to == "polars":
        return
    if to != "pandas":
        raise BadInput(f'to = {to!r}: expected "polars" or "pandas"')
    if importlib.util.find_spec("pandas") is None or importlib.util.find_spec("pyarrow") is None:
        raise ImportError("to=\"pandas\" needs pandas and pyarrow: pip install 'gaitsweep[pandas]'")


# The oldest Polars that reads the Parquet files gaitsweep writes: earlier
# ones refuse their footer (1.42: "ColumnOrder union has no variant set";
# 1.37 to 1.40: "Invalid thrift: bad data"), which pyarrow reads. Python
# 3.9 gets no Polars after 1.36, so there the package depends on pyarrow
# too and reads through it (pyproject.toml).
POLARS_READING_GAITSWEEP = (1, 43, 2)


def _version(text: str) -> tuple[int, ...]:
    """A version's leading numbers: "1.43.2" and "1.43.2rc1" give (1, 43, 2)."""
    numbers = []
    for part in text.split(".")[:3]:
        digits = re.match(r"\d*", part)
        numbers.append(int(digits.group()) if digits and digits.group() else 0)
    return tuple(numbers)


def _read_through_pyarrow() -> bool:
    import polars as pl

    return _version(pl.__version__) < POLARS_READING_GAITSWEEP


def _frame(source: str | Path | bytes, to: str) -> Any:
    """The Parquet table at `source` (a path, or the bytes of one) as `to`."""
    import polars as pl

    data = io.BytesIO(source) if isinstance(source, bytes) else source
    frame = pl.read_parquet(data, use_pyarrow=_read_through_pyarrow())
    return frame if to == "polars" else frame.to_pandas()


def _object(text: str) -> dict[str, Any]:
    """A command's JSON object."""
    out: dict[str, Any] = json.loads(text)
    return out


def _number(x: object, where: str) -> str:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise TypeError(f"{where}: a number, not {type(x).__name__} {x!r}")
    return int.__repr__(int(x)) if isinstance(x, int) else float.__repr__(float(x))


@overload
def run(
    spec: Spec,
    *,
    out: PathLike | None = None,
    threads: int | None = None,
    set: Settings | None = None,
    shard: Shard | None = None,
    max_jobs: int | None = None,
    fresh: bool = False,
    yes: bool = False,
    progress: Progress = None,
    to: Literal["polars"] = "polars",
) -> pl.DataFrame: ...
@overload
def run(
    spec: Spec,
    *,
    out: PathLike | None = None,
    threads: int | None = None,
    set: Settings | None = None,
    shard: Shard | None = None,
    max_jobs: int | None = None,
    fresh: bool = False,
    yes: bool = False,
    progress: Progress = None,
    to: Literal["pandas"],
) -> pd.DataFrame: ...
def run(
    spec: Spec,
    *,
    out: PathLike | None = None,
    threads: int | None = None,
    set: Settings | None = None,
    shard: Shard | None = None,
    max_jobs: int | None = None,
    fresh: bool = False,
    yes: bool = False,
    progress: Progress = None,
    to: Literal["polars", "pandas"] = "polars",
) -> pl.DataFrame | pd.DataFrame:
    """Runs or resumes a sweep as ``gaitsweep run`` does (the same folder,
    ``out`` or ``results/<name>``, the same bytes) and returns its merged
    summary, one row per job.

    Jobs already recorded in the folder are not run again; ``fresh=True``
    discards them. A run that merges nothing (one ``shard`` of several, or
    one stopped by ``max_jobs``) returns the summary's columns without rows;
    the run that finishes the sweep merges it (with shards: ``run`` without
    ``shard`` once every shard is done, or ``gaitsweep merge``).

    ``progress``: ``None`` draws a tqdm bar if tqdm is installed, ``False``
    draws nothing, a callable is called as ``progress(done, total)``.
    Ctrl-C stops the run cleanly: the jobs in flight finish and are
    recorded, then ``KeyboardInterrupt`` is raised; calling ``run`` again
    resumes. Damaged journal lines (their jobs run again) are reported as a
    ``RuntimeWarning``.
    """
    _check_to(to)
    path, text = _source(spec)
    _whole("threads", threads)
    _whole("max_jobs", max_jobs)
    settings, folder, which = _assignments(set), _path(out, "out"), _shard(shard)
    with _reporter(progress) as report:
        summary, empty, warning = _native.run(
            path, text, settings, folder, threads, which, max_jobs, fresh, yes, report
        )
    if warning is not None:
        warnings.warn(warning, RuntimeWarning, stacklevel=2)
    source = summary if summary is not None else empty
    assert source is not None, "the compiled module returns one of the two"
    frame: pl.DataFrame | pd.DataFrame = _frame(source, to)
    return frame


def plan(spec: Spec, *, set: Settings | None = None, threads: int | None = None, yes: bool = False) -> dict[str, Any]:
    """The sweep's plan as ``gaitsweep plan --json`` prints it: ``jobs``,
    ``axes``, ``cells``, ``estimated_seconds`` (from a calibration run of
    sampled jobs on ``threads``), ``estimated_bytes``, ..."""
    path, text = _source(spec)
    _whole("threads", threads)
    return _object(_native.plan(path, text, _assignments(set), threads, yes))


def simulate(
    *,
    config: PathLike | None = None,
    preset: str | None = "reference",
    protocol: str | None = "classic-split",
    set: Settings | None = None,
    seed: int = 1,
    strides: int | None = None,
    trace: bool = False,
    to: Literal["polars", "pandas"] = "polars",
) -> dict[str, Any]:
    """One job, as ``gaitsweep simulate --json`` prints it: ``strides``,
    ``fell``, ``fall``, ``phases`` (early and late means per phase), ...
    With ``trace=True`` also ``"trace"``: a DataFrame of every stride's
    record (the table ``--trace`` writes).

    The configuration is the ``preset``, then the ``config`` file, then the
    ``protocol`` (a built-in name or a protocol TOML), then ``set``;
    ``protocol=None`` keeps the protocol of the config file (or preset).
    """
    _check_to(to)
    _whole("seed", seed)
    _whole("strides", strides)
    summary, records = _native.simulate(
        _path(config, "config"), preset, protocol, _assignments(set), seed, strides, trace
    )
    out = _object(summary)
    if records is not None:
        out["trace"] = _frame(records, to)
    return out


@overload
def load(folder: PathLike, table: Table = "summary", *, to: Literal["polars"] = "polars") -> pl.DataFrame: ...
@overload
def load(folder: PathLike, table: Table = "summary", *, to: Literal["pandas"]) -> pd.DataFrame: ...
def load(
    folder: PathLike, table: Table = "summary", *, to: Literal["polars", "pandas"] = "polars"
) -> pl.DataFrame | pd.DataFrame:
    """A table of a sweep's folder: ``"summary"`` (one row per job),
    ``"timings"``, ``"traces"`` (per-stride records of the traced jobs) or
    ``"thresholds"`` (a search's answer, :func:`locate`)."""
    _check_to(to)
    if table not in _TABLES:
        raise BadInput(f'table = {table!r}: expected one of "summary", "timings", "traces", "thresholds"')
    root = Path(os.fspath(folder))
    if not root.is_dir():
        raise BadInput(f"{root}: no such folder")
    path = root.joinpath(*_TABLES[table])
    if not path.is_file():
        why = {
            "summary": "the sweep has not been run to its end and merged yet",
            "timings": "the sweep has not been run to its end and merged yet",
            "traces": "the sweep keeps no traces ([output] traces), or has not been merged yet",
            "thresholds": "not the folder of a search (gaitsweep.locate)",
        }[table]
        raise BadInput(f"{root}: no {'/'.join(_TABLES[table])}: {why}")
    frame: pl.DataFrame | pd.DataFrame = _frame(path, to)
    return frame


@overload
def locate(
    spec: Spec,
    *,
    out: PathLike | None = None,
    threads: int | None = None,
    set: Settings | None = None,
    fresh: bool = False,
    to: Literal["polars"] = "polars",
) -> pl.DataFrame: ...
@overload
def locate(
    spec: Spec,
    *,
    out: PathLike | None = None,
    threads: int | None = None,
    set: Settings | None = None,
    fresh: bool = False,
    to: Literal["pandas"],
) -> pd.DataFrame: ...
def locate(
    spec: Spec,
    *,
    out: PathLike | None = None,
    threads: int | None = None,
    set: Settings | None = None,
    fresh: bool = False,
    to: Literal["polars", "pandas"] = "polars",
) -> pl.DataFrame | pd.DataFrame:
    """Runs or resumes the search of the spec's ``[locate]`` table as
    ``gaitsweep locate`` does and returns its answer, ``thresholds.parquet``:
    per cell, the level of the searched axis where the measure crosses its
    target, with its 95 % range. Ctrl-C stops it cleanly (call again to
    resume); no progress is drawn."""
    _check_to(to)
    path, text = _source(spec)
    _whole("threads", threads)
    answer = _native.locate(path, text, _assignments(set), _path(out, "out"), threads, fresh)
    frame: pl.DataFrame | pd.DataFrame = _frame(answer, to)
    return frame


def _data_file(data: Data, folder: str) -> tuple[str, str | None]:
    """The CSV `fit` reads: `data` itself if a path, else the DataFrame
    written into `folder`; and the name that file goes by."""
    if isinstance(data, (str, os.PathLike)):
        return os.fspath(data), None
    import polars as pl

    path = os.path.join(folder, "data.csv")
    if isinstance(data, pl.DataFrame):
        data.write_csv(path)
    elif type(data).__module__.partition(".")[0] == "pandas" and hasattr(data, "to_csv"):
        # Its module is given as "pandas" (pandas 3) or "pandas.core.frame".
        data.to_csv(path, index=False)
    else:
        raise TypeError(f"data: a CSV path or a polars or pandas DataFrame, not {type(data).__name__}")
    return path, _DATA_FRAME


def fit(
    data: Data,
    *,
    free: Mapping[str, tuple[float, float]],
    config: PathLike | None = None,
    preset: str | None = "reference",
    protocol: str | None = "classic-split",
    set: Settings | None = None,
    replicates: int = 8,
    seed: int = 1,
    start_points: int | None = None,
    max_iters: int | None = None,
    out: PathLike | None = None,
) -> dict[str, Any]:
    """Calibrates the ``free`` parameters (dotted path to ``(low, high)``
    bounds) so that the mean of ``replicates`` runs matches the measured
    time course, as ``gaitsweep fit --json`` prints it: ``parameters`` (each
    ``value`` with its 95 % range ``low`` .. ``high``), ``objective``,
    ``residual_rms``, ... With ``out``, also writes fit.json, fit.parquet
    and the figure into that folder. A DataFrame ``data`` goes by
    ``<DataFrame>`` in messages and in the answer's ``data``."""
    if not isinstance(free, Mapping):
        raise TypeError(f"free: a dict of dotted paths to (low, high), not {type(free).__name__}")
    bounds = []
    for path, pair in free.items():
        if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
            raise TypeError(f"free[{path!r}]: a pair (low, high), not {pair!r}")
        low, high = (_number(x, f"free[{path!r}]") for x in pair)
        bounds.append(f"{path}={low}..{high}")
    for arg, n in [
        ("replicates", replicates),
        ("seed", seed),
        ("start_points", start_points),
        ("max_iters", max_iters),
    ]:
        _whole(arg, n)
    settings, config_file, folder = _assignments(set), _path(config, "config"), _path(out, "out")
    with tempfile.TemporaryDirectory(prefix="gaitsweep-fit-") as scratch:
        file, name = _data_file(data, scratch)
        try:
            answer, warning = _native.fit(
                file,
                bounds,
                config_file,
                preset,
                protocol,
                settings,
                replicates,
                seed,
                start_points,
                max_iters,
                folder,
            )
        except BadInput as e:
            if name is None:
                raise
            raise BadInput(str(e).replace(file, name)) from None
    if warning is not None:
        warnings.warn(warning if name is None else warning.replace(file, name), RuntimeWarning, stacklevel=2)
    result = _object(answer)
    if name is not None:
        result["data"] = name
    return result


def optimum(
    *,
    config: PathLike | None = None,
    preset: str | None = "reference",
    protocol: str | None = "classic-split",
    set: Settings | None = None,
    belt1: float = -0.35,
    belt2: float = -0.35,
    learn_strides: int = 20000,
    seed: int = 1,
    max_iters: int = 4000,
    landscape: PathLike | None = None,
    landscape_points: int = 10,
    landscape_step: float = 0.02,
) -> dict[str, Any]:
    """The set-points minimising the steady-state cost at constant belt
    speeds (docs/model.md §10), compared with where a learning run of
    ``learn_strides`` ends, as ``gaitsweep optimum --json`` prints it. With
    ``landscape``, also walks the cost landscape through the optimum and
    writes it into that folder. The optimizer's own failures (an optimum
    that falls) raise ``RuntimeError``."""
    for arg, n in [("learn_strides", learn_strides), ("seed", seed), ("max_iters", max_iters)]:
        _whole(arg, n)
    _whole("landscape_points", landscape_points)
    answer = _native.optimum(
        _path(config, "config"),
        preset,
        protocol,
        _assignments(set),
        belt1,
        belt2,
        learn_strides,
        seed,
        max_iters,
        _path(landscape, "landscape"),
        landscape_points,
        landscape_step,
    )
    return _object(answer)


def report(
    folder: PathLike,
    *,
    noise: str | None = None,
    rate: str | None = None,
    curve: Mapping[str, float | bool] | None = None,
    lock_threshold: float | None = None,
    measures: Sequence[str] = (),
    where: Mapping[str, float | bool | str | Sequence[float | bool | str]] | None = None,
) -> Path:
    """Writes the statistics and figures of a sweep's folder (a search's:
    the boundary figure; a ``[design]`` sweep's: its sensitivity indices,
    ``report/sensitivity.parquet``) into ``folder/report`` as ``gaitsweep
    report`` does, and returns that folder. ``noise`` and ``rate`` name the
    unresolved-noise and learning-rate columns; ``curve`` picks the traced
    cells of the learning curves (column = value, all must hold);
    ``measures`` are a design's measures, each one ``--measure COLUMN``
    (a numeric summary column, ``"sla"`` or ``"fell"``; empty: the default
    set); ``where`` chooses the panels drawn, each column = a value or a
    list of values (any of them), as ``--where COLUMN=VALUE``."""
    curves = []
    for column, v in (curve or {}).items():
        text = ("true" if v else "false") if isinstance(v, bool) else _number(v, f"curve[{column!r}]")
        curves.append(f"{column}={text}")
    if not isinstance(folder, (str, os.PathLike)):
        raise TypeError(f"folder: a path, not {type(folder).__name__}")
    if isinstance(measures, str) or not all(isinstance(m, str) for m in measures):
        raise TypeError(f"measures: a list of column names, not {measures!r}")
    wheres = [f"{column}={_where_text(v, column)}" for column, v in (where or {}).items()]
    return Path(_native.report(os.fspath(folder), noise, rate, (curves, wheres), lock_threshold, list(measures)))


def _where_text(v: object, column: str) -> str:
    """A ``where`` value as ``--where`` reads it (TOML: a string quoted, a list bracketed)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_where_text(x, column) for x in v) + "]"
    return _number(v, f"where[{column!r}]")
