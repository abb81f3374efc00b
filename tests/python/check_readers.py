"""Independent readers of a `dhis reproduce` folder: polars, DuckDB, pyarrow.dataset and pandas
each open every study's runs.parquet as one table, with no options, and lose no value; every
final file carries the documented metadata in its Arrow schema and a unit on every quantity.

The expected columns, types and units come from `dhis schema --format json` (the schema module),
so this script never guesses a column name.

Usage: python3 tests/python/check_readers.py RESULTS_DIR SCHEMA_JSON
"""

import glob
import hashlib
import json
import sys

import duckdb
import pandas as pd
import polars as pl
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

KEYS = [b"dhis.layout", b"dhis.schema_version", b"dhis.version", b"dhis.model", b"dhis.study", b"dhis.study_hash"]


def main():
    root, schema_path = sys.argv[1], sys.argv[2]
    with open(schema_path) as f:
        layouts = {l["layout"]: l for l in json.load(f)["layouts"]}
    runs_cols = layouts["runs"]["columns"]
    names = [c["name"] for c in runs_cols]
    failures = []
    files = sorted(glob.glob(f"{root}/*/runs.parquet"))
    expected_rows = {}
    # Metadata a normal reader sees, in every final file.
    for path in sorted(glob.glob(f"{root}/*/*.parquet")):
        meta = pq.read_schema(path).metadata or {}
        for k in KEYS:
            if k not in meta:
                failures.append(f"{path}: Arrow schema metadata lacks {k.decode()}")
        if b"dhis.chunk" in meta:
            failures.append(f"{path}: part-file key dhis.chunk in a final file")
        if b"dhis.study" in meta and b"dhis.study_hash" in meta:
            digest = "sha256:" + hashlib.sha256(meta[b"dhis.study"]).hexdigest()
            if meta[b"dhis.study_hash"].decode() != digest:
                failures.append(f"{path}: dhis.study_hash is not the sha256 of dhis.study")
        layout = layouts[meta[b"dhis.layout"].decode()]
        schema = pq.read_schema(path)
        if schema.names != [c["name"] for c in layout["columns"]]:
            failures.append(f"{path}: columns differ from the {layout['layout']} layout")
        for field, spec in zip(schema, layout["columns"]):
            fm = field.metadata or {}
            if pa.types.is_floating(field.type) or pa.types.is_integer(field.type):
                if b"unit" not in fm and b"unit_column" not in fm:
                    failures.append(f"{path}: {field.name} has no unit")
            if spec["type"] == "category" and not pa.types.is_dictionary(field.type):
                failures.append(f"{path}: {field.name} is {field.type}, not a dictionary")
            if spec["type"] == "int64" and field.type != pa.int64():
                failures.append(f"{path}: {field.name} is {field.type}, not int64")
        if layout["layout"] == "runs":
            expected_rows[meta[b"dhis.study"] and json.loads(meta[b"dhis.study"])["name"]] = int(meta[b"dhis.rows"])
    total = sum(expected_rows.values())
    model_params = [c["name"] for c in runs_cols if "." in c["name"] and not c["nullable"]]

    # polars: one lazy scan over the glob.
    df = pl.scan_parquet(f"{root}/*/runs.parquet").collect()
    if df.columns != names or df.height != total:
        failures.append(f"polars: {df.height} rows x {len(df.columns)} columns, expected {total} x {len(names)}")
    counts = dict(df.group_by("study").len().iter_rows())
    if {str(k): v for k, v in counts.items()} != expected_rows:
        failures.append(f"polars: rows per study {counts} != {expected_rows}")
    nulls = {c: df[c].null_count() for c in model_params if df[c].null_count()}
    if nulls:
        failures.append(f"polars: model parameters with nulls: {nulls}")
    if df["study"].dtype != pl.Categorical or df["run"].dtype != pl.Int64:
        failures.append(f"polars: study is {df['study'].dtype}, run is {df['run'].dtype}")
    # fig07 sweeps ΔA_f with p0 at its 2.0 MPa baseline.
    p0 = df.filter(pl.col("study") == "fig07")["hydraulics.p0_mpa"].unique().to_list()
    if p0 != [2.0]:
        failures.append(f"polars: p0 of fig07 is {p0}, expected the 2.0 MPa baseline")

    # DuckDB: read_parquet over the glob, no options.
    rel = duckdb.sql(f"SELECT * FROM read_parquet('{root}/*/runs.parquet')")
    if rel.columns != names:
        failures.append("duckdb: columns differ from the runs layout")
    n, p0_count, studies = duckdb.sql(
        f"SELECT count(*), count(\"hydraulics.p0_mpa\"), count(DISTINCT study) FROM read_parquet('{root}/*/runs.parquet')"
    ).fetchall()[0]
    if (n, p0_count, studies) != (total, total, len(files)):
        failures.append(f"duckdb: {n} rows, {p0_count} p0 values, {studies} studies; expected {total}, {total}, {len(files)}")

    # pyarrow.dataset over the study files.
    t = ds.dataset(files, format="parquet").to_table()
    if t.num_rows != total or t.schema.names != names:
        failures.append(f"pyarrow.dataset: {t.num_rows} rows, expected {total}")
    if t.column("hydraulics.p0_mpa").null_count:
        failures.append("pyarrow.dataset: p0 has nulls")

    # pandas, default backend: categories for dictionaries, no lost values.
    frames = [pd.read_parquet(f) for f in files]
    p = pd.concat(frames, ignore_index=True)
    if len(p) != total or list(p.columns) != names:
        failures.append(f"pandas: {len(p)} rows, expected {total}")
    for f in frames:
        if not isinstance(f["suspension"].dtype, pd.CategoricalDtype):
            failures.append(f"pandas: suspension is {f['suspension'].dtype}, not category")
            break
    if p["hydraulics.p0_mpa"].isna().any():
        failures.append("pandas: p0 has missing values")

    for f in failures:
        print(f"FAIL {f}")
    print(
        f"{len(files)} studies, {total} rows, {len(names)} columns read as one table by polars, DuckDB, "
        f"pyarrow.dataset and pandas; {len(failures)} failures"
    )
    sys.exit(1 if failures or not files else 0)


if __name__ == "__main__":
    main()
