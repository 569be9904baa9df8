"""Writes the fixtures of tests/fixtures/salib/ from the pinned SALib 1.6.0
(and its scipy and numpy, tests/python/salib-requirements.txt): Sobol'
points, Saltelli layouts before and after scaling, the log scale, and
SALib's Sobol' and Morris indices on Ishigami and random outputs. The unit
tests of tests/designs/ read them.

    python tests/python/make_salib_fixtures.py [OUT_DIR]

writes into OUT_DIR (default: tests/fixtures/salib). The test `salib_live`
(tests/salib_live.rs) runs it into a scratch folder with the pinned SALib and checks that it writes the committed
fixtures byte for byte: they are what SALib 1.6.0 says, not numbers kept
from somewhere. Every draw is seeded, so a rerun writes the same bytes.
Floats are written as Python's repr (shortest round-trip), NaN as null.
"""
import json
from importlib import metadata
import os
import sys
import warnings

import numpy as np
import SALib
import scipy
from scipy.stats import qmc
from SALib.analyze import morris as morris_analyze
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import morris as morris_sample
from SALib.sample import sobol as sobol_sample
from SALib.test_functions import Ishigami

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", "fixtures", "salib")
M64 = (1 << 64) - 1
PI = 3.141592653589793


def versions():
    return {"SALib": metadata.version("SALib"), "scipy": scipy.__version__, "numpy": np.__version__}


def floats(a):
    return [None if np.isnan(x) else float(x) for x in np.asarray(a, dtype=float).ravel()]


def write(name, data):
    data = {"versions": versions(), **data}
    with open(os.path.join(OUT, name), "w") as f:
        json.dump(data, f, separators=(",", ":"))
        f.write("\n")


def problem(d, bounds=None, dists=None):
    p = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": bounds or [[0.0, 1.0]] * d}
    if dists:
        p["dists"] = dists
    return p


# --- Sobol' points --------------------------------------------------------

def splitmix_weights(start, n):
    """splitmix64(i) | 1 for i in start..start+n: odd weights of a digest."""
    z = np.arange(start, start + n, dtype=np.uint64) + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return z | np.uint64(1)


def digest(d, n, chunk=1 << 16):
    """Per dimension, the wrapping sum of q_i * w_i over the first n points
    (q_i: the point's coordinate times 2^30, an integer)."""
    eng = qmc.Sobol(d, scramble=False)
    acc = np.zeros(d, dtype=np.uint64)
    done = 0
    while done < n:
        m = min(chunk, n - done)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            x = eng.random(m)
        q = (x * 2.0**30).astype(np.uint64)
        assert np.all(q.astype(np.float64) * 2.0**-30 == x)
        w = splitmix_weights(done, m)
        acc += (q * w[:, None]).sum(axis=0, dtype=np.uint64)
        done += m
    return [str(int(v)) for v in acc]


def sparse_digests(d):
    """Points 2^k - 1 and 2^k (k = 0..29) of d dimensions, each as the
    wrapping sum over dimensions of q_j * w_j: every direction number of
    every dimension shows in one of them."""
    out = []
    w = splitmix_weights(0, d)
    indices = sorted({i for k in range(30) for i in ((1 << k) - 1, 1 << k) if i < 1 << 30})
    eng = qmc.Sobol(d, scramble=False)
    at = 0  # the index of the engine's next point
    for index in indices:
        if index > at:
            eng.fast_forward(index - at)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            q = (eng.random(1)[0] * 2.0**30).astype(np.uint64)
        at = index + 1
        out.append({"index": index, "digest": str(int((q * w).sum(dtype=np.uint64)))})
    return out


def sobol_points():
    eng = qmc.Sobol(7, scramble=False)
    first = (eng.random(64) * 2**30).astype(np.int64)
    write("sobol_points.json", {
        "plain": {"d": 7, "n": 64, "integers": [int(x) for x in first.ravel()]},
        "digests": [{"d": d, "n": n, "digest": digest(d, n)} for d, n in [(64, 1 << 20), (256, 1 << 13), (2, 1 << 20)]],
        "sparse": {"d": 256, "points": sparse_digests(256)},
    })


# --- Saltelli layouts -----------------------------------------------------

def saltelli_case(d, n, second_order, bounds):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        unit = sobol_sample.sample(problem(d), n, calc_second_order=second_order, scramble=False)
        scaled = sobol_sample.sample(problem(d, bounds), n, calc_second_order=second_order, scramble=False)
    assert np.all(unit * 2**30 == np.round(unit * 2**30))
    return {"d": d, "n": n, "second_order": second_order, "bounds": bounds,
            "unit": [int(x) for x in (unit * 2**30).astype(np.int64).ravel()], "scaled": floats(scaled)}


def saltelli():
    cases = [
        saltelli_case(3, 16, True, [[-PI, PI], [-PI, PI], [-PI, PI]]),
        saltelli_case(5, 16, False, [[1e-5, 1e-3], [0.0, 2e-3], [-2.5, 7.25], [0.1, 0.3], [3.0, 1000.0]]),
        saltelli_case(1, 8, True, [[0.1, 0.7]]),
        saltelli_case(2, 32, True, [[-1.0, 1.0], [1e-3, 5e-3]]),
    ]
    # The log scale: SALib's logunif against lo*(hi/lo)^u.
    u = np.linspace(0.0, 1.0, 33)
    lo, hi = 1e-5, 1e-3
    from SALib.util import scale_samples
    logged = scale_samples(u.reshape(-1, 1).copy(), problem(1, [[lo, hi]], ["logunif"]))
    write("saltelli.json", {"cases": cases,
                            "log": {"lo": lo, "hi": hi, "u": floats(u), "salib": floats(logged),
                                    "power": floats(lo * (hi / lo) ** u)}})


# --- Sobol' analysis ------------------------------------------------------

def sobol_result(d, y, second_order):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = sobol_analyze.analyze(problem(d), y, calc_second_order=second_order, seed=12345)
    out = {k: floats(s[k]) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    if second_order:
        iu = np.triu_indices(d, 1)
        out["S2"] = floats(s["S2"][iu])
        out["S2_conf"] = floats(s["S2_conf"][iu])
    return out


def sobol_case(name, d, n, second_order, y, drop=()):
    """SALib's indices of y; with `drop`, rows of those samples become NaN
    in the outputs given to Rust and SALib sees y without those samples."""
    block = 2 * d + 2 if second_order else d + 2
    given = y.copy()
    for i in drop:
        given[i * block + (i % block)] = np.nan
    keep = np.ones(len(y), dtype=bool)
    for i in drop:
        keep[i * block:(i + 1) * block] = False
    return {"name": name, "d": d, "n": n, "second_order": second_order, "y": floats(given),
            "dropped": len(drop), "salib": sobol_result(d, y[keep], second_order)}


def sobol_analysis():
    rng = np.random.default_rng(2024)
    cases = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        x = sobol_sample.sample(problem(3, [[-PI, PI]] * 3), 128, calc_second_order=True, scramble=False)
    cases.append(sobol_case("ishigami", 3, 128, True, Ishigami.evaluate(x)))
    y = rng.normal(size=64 * 6) * 3.0 + 10.0
    cases.append(sobol_case("random_d4", 4, 64, False, y))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        x = sobol_sample.sample(problem(3), 32, calc_second_order=True, scramble=False)
    y = x[:, 0] * 2.0 + np.exp(x[:, 1]) * x[:, 2] + rng.normal(size=len(x)) * 0.1
    cases.append(sobol_case("dropped", 3, 32, True, y, drop=(0, 5, 17)))
    cases.append(sobol_case("constant", 2, 8, True, np.full(8 * 6, 4.5)))
    y = rng.normal(size=16 * 3)
    cases.append(sobol_case("one_parameter", 1, 16, True, np.concatenate([y, y[:16]])))
    # SALib's z = norm.ppf(0.5 + conf_level / 2).
    from scipy.stats import norm
    levels = [0.5, 0.8, 0.9, 0.95, 0.99, 0.999, 1 - 1e-9]
    z = [[c, float(norm.ppf(0.5 + c / 2))] for c in levels]
    write("sobol_analyze.json", {"cases": cases, "z": z})


# --- Morris ---------------------------------------------------------------

def morris_case(name, d, r, levels, f, drop=(), seed=7):
    x = morris_sample.sample(problem(d), r, num_levels=levels, seed=seed)
    y = f(x)
    given = y.copy()
    keep = np.ones(len(y), dtype=bool)
    for t in drop:
        given[t * (d + 1) + 1] = np.nan
        keep[t * (d + 1):(t + 1) * (d + 1)] = False
    s = morris_analyze.analyze(problem(d), x[keep], y[keep], num_levels=levels, seed=99)
    return {"name": name, "d": d, "r": r, "levels": levels, "x": floats(x), "y": floats(given),
            "dropped": len(drop), "salib": {k: floats(s[k]) for k in ("mu", "mu_star", "sigma", "mu_star_conf")}}


def morris():
    rng = np.random.default_rng(77)
    ish = lambda x: Ishigami.evaluate(x * 2 * PI - PI)
    noise = lambda x: np.sin(3 * x[:, 0]) * x[:, -1] + rng.normal(size=len(x))
    cases = [
        morris_case("ishigami", 3, 20, 4, ish),
        morris_case("random_d5", 5, 30, 6, noise),
        morris_case("dropped", 4, 25, 8, noise, drop=(2, 11)),
        morris_case("one_parameter", 1, 12, 4, lambda x: x[:, 0] ** 2 + rng.normal(size=len(x))),
    ]
    grids = []
    for p in (2, 4, 6, 8, 10, 12, 20):
        delta = p / (2.0 * (p - 1))
        lower = np.linspace(0, 1 - delta, int(p / 2))
        grids.append({"levels": p, "lower": floats(lower), "upper": floats(lower + delta)})
    write("morris.json", {"cases": cases, "grids": grids})


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    sobol_points()
    saltelli()
    sobol_analysis()
    morris()
    for f in sorted(os.listdir(OUT)):
        print(f, os.path.getsize(os.path.join(OUT, f)))
