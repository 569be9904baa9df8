"""Reads a gaitsweep summary with Polars and with pandas (pyarrow) and checks
its dtypes, row count and values against what the Rust side wrote.

usage: check_summary.py SUMMARY.parquet EXPECTED.json
EXPECTED.json: {"rows": n, "columns": {name: "float"|"int"|"str"|"bool"},
                "values": [{"job_id": ..., column: value, ...}, ...],
                "metadata_keys": [...]}
"""
import json
import math
import sys

import pandas as pd
import polars as pl
import pyarrow.parquet as pq

path, expected_path = sys.argv[1], sys.argv[2]
expected = json.load(open(expected_path))
failures = []


def check(cond, msg):
    if not cond:
        failures.append(msg)


pl_df = pl.read_parquet(path)
pd_df = pd.read_parquet(path, engine="pyarrow")
check(pl_df.height == expected["rows"], f"polars rows {pl_df.height} != {expected['rows']}")
check(len(pd_df) == expected["rows"], f"pandas rows {len(pd_df)} != {expected['rows']}")

polars_kind = {"float": (pl.Float64,), "int": (pl.Int64,), "str": (pl.String,), "bool": (pl.Boolean,)}
for name, kind in expected["columns"].items():
    check(name in pl_df.columns, f"polars: missing column {name}")
    check(name in pd_df.columns, f"pandas: missing column {name}")
    if name not in pl_df.columns or name not in pd_df.columns:
        continue
    check(pl_df.schema[name] in polars_kind[kind], f"polars: {name} is {pl_df.schema[name]}, want {kind}")
    d = pd_df[name].dtype
    ok = {
        "float": pd.api.types.is_float_dtype(d),
        # Nullable integer columns come back as Int64 (or float when pandas
        # fills nulls); both are numbers, never strings.
        "int": pd.api.types.is_integer_dtype(d) or (pd.api.types.is_float_dtype(d) and pd_df[name].isna().any()),
        "str": pd.api.types.is_string_dtype(d) or d == object,
        "bool": pd.api.types.is_bool_dtype(d) or (d == object and pd_df[name].dropna().map(type).eq(bool).all()),
    }[kind]
    check(ok, f"pandas: {name} has dtype {d}, want {kind}")
    if kind in ("float", "int"):
        # No stringly-typed numbers anywhere.
        check(not pd.api.types.is_string_dtype(d), f"pandas: {name} is stored as text")

by_id_pl = {r["job_id"]: r for r in pl_df.iter_rows(named=True)}
by_id_pd = pd_df.set_index("job_id")
for want in expected["values"]:
    jid = want["job_id"]
    check(jid in by_id_pl, f"job {jid} missing")
    if jid not in by_id_pl:
        continue
    for col, v in want.items():
        got_pl = by_id_pl[jid][col]
        got_pd = by_id_pd.loc[jid, col] if col != "job_id" else jid
        for who, got in (("polars", got_pl), ("pandas", got_pd)):
            if v is None:
                check(got is None or (isinstance(got, float) and math.isnan(got)) or pd.isna(got), f"{who}: {jid}.{col} = {got!r}, want null")
            elif isinstance(v, float):
                check(float(got) == v, f"{who}: {jid}.{col} = {got!r}, want {v!r} exactly")
            else:
                check(got == v, f"{who}: {jid}.{col} = {got!r}, want {v!r}")

meta = pq.read_metadata(path).metadata or {}
for key in expected["metadata_keys"]:
    check(key.encode() in meta, f"metadata key {key} missing")

# The guide's first Python lines (docs/guide/src/getting-started.md): load, group, aggregate.
grouped = pl_df.filter(pl.col("status") == "ok").group_by("learner.learning_rate").agg(pl.col("split.sla_late").mean())
check(grouped.height >= 1, "group_by produced nothing")
pd_grouped = pd_df[pd_df.status == "ok"].groupby("learner.learning_rate")["split.sla_late"].mean()
check(len(pd_grouped) == grouped.height, "pandas and polars group differently")

if failures:
    print("\n".join(failures))
    sys.exit(1)
print(f"ok: {pl_df.height} rows, {len(expected['columns'])} column types and {len(expected['values'])} rows of values agree")
