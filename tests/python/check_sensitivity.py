"""Independent reader of dhis results: loads runs.parquet of fig06 and fig11 with pyarrow and
polars, recomputes g(x) = |x_max - x_min| from the rows and compares it with
sensitivity.parquet, and checks the units and provenance metadata.

Usage: python3 tests/python/check_sensitivity.py RESULTS_DIR
"""

import json
import sys

import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq


def check_metadata(path, failures):
    table = pq.read_table(path)
    for field in table.schema:
        if pa.types.is_floating(field.type):
            meta = field.metadata or {}
            if b"unit" not in meta:
                failures.append(f"{path}: column {field.name} has no unit metadata")
    kv = pq.read_metadata(path).metadata or {}
    for key in (b"dhis.version", b"dhis.model", b"dhis.study", b"dhis.study_hash"):
        if key not in kv:
            failures.append(f"{path}: file metadata lacks {key.decode()}")
    if b"dhis.study" in kv:
        json.loads(kv[b"dhis.study"])
    return table


def check_figure(root, fig, failures):
    runs = pl.from_arrow(check_metadata(f"{root}/{fig}/runs.parquet", failures))
    sens = pl.read_parquet(f"{root}/{fig}/sensitivity.parquet").filter(pl.col("statistic") == "g")
    ok = runs.filter(pl.col("status") != "failed").with_columns(pl.col("mode").cast(pl.String).fill_null(""))
    keys = ["suspension", "analysis", "mode", "axis"]
    # Categorical columns of two files carry their own categories: compare them as strings.
    ok = ok.with_columns([pl.col(k).cast(pl.String) for k in keys])
    sens = sens.with_columns([pl.col(k).cast(pl.String) for k in ("suspension", "analysis", "parameter", "metric")])
    compared = 0
    for metric in sens["metric"].unique().to_list():
        mine = (
            ok.filter(pl.col(metric).is_not_null())
            .group_by(keys)
            .agg((pl.col(metric).max() - pl.col(metric).min()).abs().alias("g_python"))
        )
        theirs = (
            sens.filter(pl.col("metric") == metric)
            .with_columns(pl.col("mode").cast(pl.String).fill_null(""))
            .rename({"parameter": "axis", "value": "g"})
            .select(keys + ["g"])
        )
        joined = theirs.join(mine, on=keys, how="full", coalesce=True)
        for row in joined.iter_rows(named=True):
            compared += 1
            g, gp = row["g"], row["g_python"]
            if g is None or gp is None or abs(g - gp) > 1e-12 * max(1.0, abs(gp)):
                failures.append(f"{fig} {metric} {row}: dhis g = {g}, recomputed {gp}")
    return compared


def main():
    root = sys.argv[1]
    failures = []
    compared = sum(check_figure(root, fig, failures) for fig in ("fig06", "fig11"))
    for f in failures:
        print(f"FAIL {f}")
    print(f"g(x) recomputed for {compared} (figure, metric, suspension, mode, parameter) rows")
    print(f"{compared - len(failures)} passed, {len(failures)} failed")
    sys.exit(1 if failures or compared == 0 else 0)


if __name__ == "__main__":
    main()
