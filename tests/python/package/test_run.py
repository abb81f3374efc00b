"""dhis.run, dhis.simulate and dhis.ride: tables equal to the files the CLI writes."""

from __future__ import annotations

import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import dhis

OAT = {
    "name": "oat_p0",
    "description": "p0 sweep",
    "analyses": ["handling", "ride"],
    "suspensions": ["S-II", "S-III"],
    "modes": ["bounce", "roll"],
    "timeseries": True,
    "baseline": {"speed_kmh": 60.0, "manoeuvre.duration_s": 4.0},
    "design": {"kind": "oat", "axis": [{"name": "hydraulics.p0_mpa", "from": 0.5, "to": 4.0, "points": 5}]},
}


@pytest.fixture(scope="module")
def study_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("study")
    path = d / "oat_p0.toml"
    path.write_text(dhis.study_toml(OAT))
    return path


def assert_tables_equal(got: pa.Table, want: pa.Table) -> None:
    assert got.schema.equals(want.schema, check_metadata=True), (got.schema, want.schema)
    assert got.equals(want, check_metadata=True)


def test_run_into_a_folder_returns_the_files(tmp_path, study_file):
    r = dhis.run(study_file, out=tmp_path / "out")
    for name, table in [("runs", r.runs), ("sensitivity", r.sensitivity), ("timeseries", r.timeseries)]:
        assert_tables_equal(table, pq.read_table(tmp_path / "out" / f"{name}.parquet"))
    assert r.markdown == (tmp_path / "out" / "sensitivity.md").read_text()
    assert r.summary == dhis.Summary(ok=r.runs.num_rows, warned=0, failed=0)
    assert r.out == tmp_path / "out"


def test_in_memory_equals_the_cli_files(tmp_path, study_file, cli):
    cli("run", study_file, "--out", tmp_path / "cli", "--quiet")
    r = dhis.run(study_file, threads=1)
    for name, table in [("runs", r.runs), ("sensitivity", r.sensitivity), ("timeseries", r.timeseries)]:
        assert_tables_equal(table, pq.read_table(tmp_path / "cli" / f"{name}.parquet"))
    assert r.markdown == (tmp_path / "cli" / "sensitivity.md").read_text()


def test_a_dict_study_is_the_same_study(study_file):
    a = dhis.run(OAT)
    b = dhis.run(study_file)
    assert a.runs.schema.metadata[b"dhis.study_hash"] == b.runs.schema.metadata[b"dhis.study_hash"]
    assert a.runs.equals(b.runs)


def test_polars_keeps_types_and_units_stay_in_the_arrow_fields():
    r = dhis.run(OAT)
    df = pl.from_arrow(r.runs)
    assert df.schema["suspension"] == pl.Categorical
    assert df.schema["status"] == pl.Categorical
    assert df.schema["run"] == pl.Int64
    assert df.schema["roll_amplitude_deg"] == pl.Float64
    assert df.schema["wheel_lift"] == pl.Boolean
    assert df.height == r.runs.num_rows
    # polars has no field metadata; the units are in the Arrow table it came from.
    field = r.runs.schema.field("roll_amplitude_deg")
    assert field.metadata[b"unit"] == b"deg"
    assert dhis.units(r.runs)["roll_amplitude_deg"] == "deg"
    means = df.filter(pl.col("analysis") == "handling").group_by("suspension").agg(pl.col("roll_amplitude_deg").mean())
    assert means.height == 2


def test_progress_of_a_run():
    seen = []
    dhis.run(OAT, progress=lambda d, t: seen.append((d, t)))
    assert seen[-1] == (5, 5)


def test_simulate_equals_dhis_simulate(tmp_path, cli):
    out = tmp_path / "ts.parquet"
    p = cli("simulate", "--suspension", "S-I,S-III", "--set", "hydraulics.p0_mpa=3", "--integrator", "rk4:0.001", "--out", out)
    r = dhis.simulate(["S-I", "S-III"], set={"hydraulics.p0_mpa": 3}, integrator="rk4:0.001")
    assert_tables_equal(r.timeseries, pq.read_table(out))
    metrics = r.metrics.to_pylist()
    assert [m["suspension"] for m in metrics] == ["S-I", "S-III"]
    # The CLI prints phi_a with 4 decimals.
    printed = [line.split() for line in p.stdout.splitlines()[1:3]]
    for m, line in zip(metrics, printed):
        assert line[0] == m["suspension"]
        assert f"{m['roll_amplitude_deg']:.4f}" == line[1]
    assert metrics[0]["min_chamber_pressure_mpa"] is None and metrics[1]["min_chamber_pressure_mpa"] is not None
    assert r.metrics.schema.field("roll_amplitude_deg").metadata[b"unit"] == b"deg"


def test_steer_table_from_csv_or_mapping(tmp_path):
    path = tmp_path / "steer.csv"
    path.write_text("time_s,road_wheel_deg\n0,0\n1,0\n1.5,3\n2.5,-3\n3,0\n")
    a = dhis.simulate("S-II", steer_table=path)
    b = dhis.simulate("S-II", steer_table={"time_s": [0, 1, 1.5, 2.5, 3], "road_wheel_deg": [0, 0, 3, -3, 0]})
    assert a.timeseries.equals(b.timeseries)
    assert a.metrics.column("roll_amplitude_deg")[0].as_py() > 0


def test_ride_equals_dhis_ride(tmp_path, cli):
    out = tmp_path / "psd.parquet"
    p = cli("ride", "--suspension", "S-II", "--mode", "bounce,road", "--class", "B", "--frequencies", "64", "--psd", out)
    r = dhis.ride("S-II", modes=["bounce", "road"], road_class="B", frequencies=64, psd=True)
    assert_tables_equal(r.psd, pq.read_table(out))
    printed = [line.split() for line in p.stdout.splitlines()[1:3]]
    for row, line in zip(r.sigma.to_pylist(), printed):
        assert [row["suspension"], row["mode"]] == line[:2]
        assert f"{row['sigma_aw_m_s2']:.5f}" == line[7]
    assert dhis.ride("S-II").psd is None


def test_a_modes_study_returns_the_modes_table_the_cli_writes(tmp_path, cli, repo):
    """analyses = ["modes"]: `.modes` is modes.parquet of `dhis run`, value for value."""
    import pyarrow.parquet as pq

    study = repo / "studies" / "modes_p0.toml"
    cli("run", study, "--out", tmp_path / "cli", "--quiet")
    want = pq.read_table(tmp_path / "cli" / "modes.parquet")
    got = dhis.run(study).modes
    assert got is not None and got.num_rows == want.num_rows > 0
    assert got.schema.equals(want.schema, check_metadata=False)
    for name in ("run", "suspension", "mode_index", "dominant", "frequency_hz", "damping_ratio"):
        assert got[name].to_pylist() == want[name].to_pylist(), name


def test_a_modes_study_counts_its_linearisations():
    """`.modes_summary` counts one linearisation per design point and suspension, and the rows."""
    study = {
        "name": "m",
        "analyses": ["handling", "modes"],
        "suspensions": ["S-II", "S-III"],
        "design": {"kind": "oat", "axis": [{"name": "hydraulics.p0_mpa", "values": [0.5, 2.5, 3.5]}]},
    }
    r = dhis.run(study)
    assert r.summary == dhis.Summary(6, 0, 0)
    status = r.modes["status"].to_pylist()
    assert r.modes_summary == dhis.ModesSummary(6, 0, len(status))
    assert r.modes["mode_index"].to_pylist().count(1) == 6 and set(status) == {"ok"}
    assert dhis.run({**study, "analyses": ["handling"]}).modes_summary is None
