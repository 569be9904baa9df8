"""Every function of the gaitsweep Python package, on small cases, typed so
that `mypy --strict` accepts it (tests/python_package.rs checks it, and
runs it).

    pip install .            # in the repository; or pip install gaitsweep-*.whl
    python examples/python_api.py

It writes into results/python-api/ under the working folder and takes about
half a minute on two cores.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import polars as pl

import gaitsweep

SWEEPS = Path(__file__).resolve().parent.parent / "sweeps"
OUT = Path("results") / "python-api"


def sweep() -> Path:
    """A sweep of sweeps/quick.toml with one replicate: plan, run, load, report."""
    quick = SWEEPS / "quick.toml"
    plan = gaitsweep.plan(quick, set={"replicates": 1})
    print(f"{plan['jobs']} jobs in {plan['cells']} cells, about {plan['estimated_seconds']:.1f} s")
    folder = OUT / "quick"
    summary: pl.DataFrame = gaitsweep.run(quick, out=folder, set={"replicates": 1}, progress=False)
    learning = (
        summary.filter(pl.col("status") == "ok")
        .with_columns((pl.col("split.sla_late") - pl.col("split.sla_early")).alias("learning"))
        .group_by("learner.learning_rate", "learner.exploration_std")
        .agg(pl.col("learning").mean())
        .sort("learner.learning_rate", "learner.exploration_std")
    )
    print(learning)
    traces = gaitsweep.load(folder, "traces")
    print(f"{traces.height} traced strides; the report is in {gaitsweep.report(folder)}")
    return folder


def one_job() -> pl.DataFrame:
    """One job, its summary and its per-stride trace; and a bad setting."""
    job = gaitsweep.simulate(strides=600, set={"learner.learning_rate": 6e-5}, seed=3, trace=True)
    print(f"walked {job['strides']} strides, fell: {job['fell']}")
    for phase in job["phases"]:
        print(f"  {phase['label']:<9} late step length asymmetry {phase['late']['step_length_asymmetry']}")
    try:
        gaitsweep.simulate(set={"learner.learning_rat": 1e-4})
    except gaitsweep.BadInput as e:
        print(f"bad input, as the command line says it: {e}")
    trace: pl.DataFrame = job["trace"]
    return trace


def search() -> pl.DataFrame:
    """One cell of sweeps/locate_cost.toml, searched with few jobs."""
    return gaitsweep.locate(
        SWEEPS / "locate_cost.toml",
        out=OUT / "locate",
        set={
            "grid.learner.learning_rate": [1e-4],
            "grid.learner.exploration_std": [2e-4],
            "grid.learner.trust_region": [0.25],
            "locate.replicates": 2,
            "locate.per_round": 2,
            "locate.precision": 0.5,
            "locate.max_jobs": 16,
        },
    )


def calibrate(trace: pl.DataFrame) -> dict[str, Any]:
    """The learning rate fitted to a 'measured' time course (the trace, every
    5th stride), on the same 600 strides."""
    data = (
        trace.select((pl.col("stride") - pl.col("stride").min() + 1).alias("stride"), "step_length_asymmetry")
        .gather_every(5)
        .with_columns(pl.lit(0.005).alias("step_length_asymmetry_sd"))
    )
    return gaitsweep.fit(
        data,
        free={"learner.learning_rate": (1e-5, 1e-3)},
        set={"protocol.strides": 600},
        replicates=2,
        start_points=4,
        max_iters=10,
    )


def main() -> None:
    print(f"gaitsweep {gaitsweep.__version__}")
    sweep()
    trace = one_job()
    thresholds = search()
    print(thresholds.select("level", "level_low", "level_high", "status"))
    fitted = calibrate(trace)
    rate = fitted["parameters"]["learner.learning_rate"]
    print(f"fitted learning rate {rate['value']:.3g} (95 % range {rate['low']:.3g} .. {rate['high']:.3g})")
    best = gaitsweep.optimum(learn_strides=0, max_iters=300)
    print(f"steady-state optimum: cost {best['optimum']['objective']:.6f} after {best['iterations']} iterations")
    as_pandas = gaitsweep.load(OUT / "quick", to="pandas")
    print(f"{len(as_pandas)} rows as pandas")


if __name__ == "__main__":
    main()
