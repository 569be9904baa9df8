"""Checks a gaitsweep design sweep and its report against SALib 1.6.0 (run
by tests/salib_live.rs with tests/python/salib-requirements.txt):

    python check_sensitivity.py SWEEP_DIR EXPECT.json

EXPECT.json says the design (kind, parameters with bounds and scales, and
samples/second_order or levels) and the measures to check. The script

- reads SWEEP_DIR/summary.parquet and takes each design row's output as the
  mean of its replicates that did not fall or fail (NaN if none has a
  value), as gaitsweep says it does;
- for a Sobol' design, checks that the parameters' values in design-row
  order are SALib's `sample.sobol.sample(problem, N, calc_second_order,
  scramble=False)` (linear ranges bit for bit, log ranges to 16 ulps of its
  `logunif`), leaves out the samples with a row without output, and
  compares `analyze.sobol.analyze` on the rest with S1, ST (and S2) of
  SWEEP_DIR/report/sensitivity.parquet to 1e-9;
- for a Morris design, compares `analyze.morris.analyze(problem, X, Y,
  num_levels)` on the complete trajectories with mu, mu_star and sigma.

It prints one line per comparison and exits non-zero on the first that fails.
"""
import json
import sys
import warnings

import numpy as np
import pyarrow.parquet as pq
from SALib.analyze import morris as morris_analyze
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import sobol as sobol_sample

TOL = 1e-9


def close(ours, theirs):
    ours, theirs = np.asarray(ours, dtype=float), np.asarray(theirs, dtype=float)
    return np.all(np.abs(ours - theirs) <= TOL * np.maximum(1.0, np.abs(theirs)))


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


def outputs(summary, measure, rows):
    """Each design row's output: the mean of its replicates' values, those
    that fell or failed left out (for `fell`: the share that fell)."""
    row = summary["design.row"].to_numpy()
    status = summary["status"].to_numpy()
    if measure["kind"] == "fell":
        keep = status != "error"
        value = (status == "fell").astype(float)
    else:
        keep = status == "ok"
        value = summary[measure["late"]].to_numpy(dtype=float)
        if measure["kind"] == "difference":
            value = value - summary[measure["early"]].to_numpy(dtype=float)
    keep = keep & np.isfinite(value)
    sums = np.bincount(row[keep], weights=value[keep], minlength=rows)
    counts = np.bincount(row[keep], minlength=rows)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def problem(expect):
    p = expect["parameters"]
    return {"num_vars": len(p), "names": [q["path"] for q in p], "bounds": [q["range"] for q in p]}


def design_points(summary, expect, rows):
    names = [q["path"] for q in expect["parameters"]]
    first = summary.sort_values(["design.row", "replicate"]).drop_duplicates("design.row")
    if len(first) != rows or not np.array_equal(first["design.row"].to_numpy(), np.arange(rows)):
        fail(f"the summary does not hold every one of the {rows} design rows")
    return first[names].to_numpy(dtype=float)


def check_sobol_layout(x, expect):
    d = len(expect["parameters"])
    lin = [q for q in expect["parameters"] if q["scale"] == "linear"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = sobol_sample.sample(problem(expect), expect["samples"], calc_second_order=expect["second_order"],
                                     scramble=False)
        logs = [j for j, q in enumerate(expect["parameters"]) if q["scale"] == "log"]
        if logs:
            unit = sobol_sample.sample({"num_vars": d, "names": [f"x{j}" for j in range(d)], "bounds": [[0, 1]] * d},
                                       expect["samples"], calc_second_order=expect["second_order"], scramble=False)
    for j, q in enumerate(expect["parameters"]):
        if q["scale"] == "linear":
            if not np.array_equal(x[:, j], theirs[:, j]):
                fail(f"{q['path']}: the design's values are not SALib's sample.sobol.sample")
        else:
            from SALib.util import scale_samples
            logged = scale_samples(unit[:, [j]].copy(), {"num_vars": 1, "names": ["x"], "bounds": [q["range"]],
                                                         "dists": ["logunif"]})[:, 0]
            ulps = np.max(np.abs(x[:, j].view(np.int64) - logged.view(np.int64)))
            if ulps > 16:
                fail(f"{q['path']}: {ulps} ulps from SALib's logunif")
    print(f"ok: the Sobol' layout of {len(x)} rows is SALib's ({len(lin)} linear, {d - len(lin)} log parameters)")


def check_sobol(summary, table, expect, measure, rows):
    d, so = len(expect["parameters"]), expect["second_order"]
    block = 2 * d + 2 if so else d + 2
    y = outputs(summary, measure, rows)
    complete = np.isfinite(y.reshape(-1, block)).all(axis=1)
    kept = y.reshape(-1, block)[complete].ravel()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = sobol_analyze.analyze(problem(expect), kept, calc_second_order=so, seed=1)
    mine = table[(table["measure"] == measure["name"]) & (table["parameter_2"] == "")]
    names = [q["path"] for q in expect["parameters"]]
    mine = mine.set_index("parameter").loc[names]
    for index in ("S1", "ST"):
        if not close(mine[index].to_numpy(), s[index]):
            fail(f"{measure['name']} {index}: gaitsweep {list(mine[index])}, SALib {list(s[index])}")
    if int(mine["samples"].iloc[0]) != int(complete.sum()):
        fail(f"{measure['name']}: {mine['samples'].iloc[0]} samples used, SALib's input has {complete.sum()}")
    if so:
        pairs = table[(table["measure"] == measure["name"]) & (table["parameter_2"] != "")]
        for _, r in pairs.iterrows():
            i, j = names.index(r["parameter"]), names.index(r["parameter_2"])
            if not close([r["S2"]], [s["S2"][i, j]]):
                fail(f"{measure['name']} S2 {r['parameter']} x {r['parameter_2']}: {r['S2']} vs {s['S2'][i, j]}")
    print(f"ok: {measure['name']}: S1, ST{', S2' if so else ''} equal SALib's to {TOL} "
          f"({complete.sum()} samples, {int((~complete).sum())} left out)")


def check_morris(summary, table, expect, measure, rows, x):
    d = len(expect["parameters"])
    y = outputs(summary, measure, rows)
    complete = np.isfinite(y.reshape(-1, d + 1)).all(axis=1)
    xs = x.reshape(-1, d + 1, d)[complete].reshape(-1, d)
    ys = y.reshape(-1, d + 1)[complete].ravel()
    s = morris_analyze.analyze(problem(expect), xs, ys, num_levels=expect["levels"], seed=1)
    mine = table[table["measure"] == measure["name"]].set_index("parameter").loc[[q["path"] for q in expect["parameters"]]]
    for index in ("mu", "mu_star", "sigma"):
        if not close(mine[index].to_numpy(), s[index]):
            fail(f"{measure['name']} {index}: gaitsweep {list(mine[index])}, SALib {list(s[index])}")
    print(f"ok: {measure['name']}: mu, mu_star, sigma equal SALib's to {TOL} ({complete.sum()} trajectories)")
    if int(mine["trajectories"].iloc[0]) != int(complete.sum()):
        fail(f"{measure['name']}: {mine['trajectories'].iloc[0]} trajectories used, SALib's input has {complete.sum()}")


def main():
    sweep, expect_path = sys.argv[1], sys.argv[2]
    with open(expect_path) as f:
        expect = json.load(f)
    summary = pq.read_table(f"{sweep}/summary.parquet").to_pandas()
    table = pq.read_table(f"{sweep}/report/sensitivity.parquet").to_pandas()
    rows = expect["rows"]
    x = design_points(summary, expect, rows)
    if expect["kind"] == "sobol":
        check_sobol_layout(x, expect)
    for measure in expect["measures"]:
        if expect["kind"] == "sobol":
            check_sobol(summary, table, expect, measure, rows)
        else:
            check_morris(summary, table, expect, measure, rows, x)


if __name__ == "__main__":
    main()
