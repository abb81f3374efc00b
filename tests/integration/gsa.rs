//! Sampled designs (lhs, sobol, morris) end to end: study-file validation, the design roles in
//! runs.parquet, the indices in sensitivity.parquet, `dhis analyze`, shards, and the failed-run
//! policy.

use std::fs;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{Array, DictionaryArray};
use arrow::datatypes::Int32Type;
use arrow::record_batch::RecordBatch;
use dhis_study::io::Frame;
use dhis_study::schema::{col, key};
use dhis_study::{Design, Study};

use crate::common::{dhis_env as dhis, scratch};

fn write_study(dir: &Path, name: &str, body: &str) -> std::path::PathBuf {
    let path = dir.join(format!("{name}.toml"));
    fs::write(&path, format!("name = \"{name}\"\nanalyses = [\"handling\"]\nsuspensions = [\"S-III\"]\n{body}"))
        .unwrap();
    path
}

const SOBOL: &str = r#"
[design]
kind = "sobol"
n = 64
[[design.factor]]
name = "hydraulics.p0_mpa"
from = 1.0
to = 3.0
[[design.factor]]
name = "hydraulics.delta_a_f_cm2"
from = 2.0
to = 8.0
[[design.factor]]
name = "hydraulics.r_g12_pa_s_per_m3"
from = 0.0
to = 4.6e8
[sensitivity]
bootstrap = 200
seed = 3
"#;

fn read(p: &Path) -> Frame {
    Frame::read(p, None).unwrap()
}

fn strings(f: &Frame, name: &str) -> Vec<Option<String>> {
    f.text(name).unwrap().iter().map(|s| s.as_deref().map(str::to_string)).collect()
}

fn run_ok(study: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec!["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
    args.extend_from_slice(extra);
    let o = dhis(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn sampled_designs_are_validated_with_file_line_and_range() {
    let dir = scratch("gsa_validate");
    for (body, expected) in [
        ("[design]\nkind = \"sobol\"\nranges = \"table3\"\n", "a sobol design needs `n`"),
        ("[design]\nkind = \"sobol\"\nranges = \"table3\"\nn = 1\n", "n = 1 is outside its valid range [2, 10000000]"),
        (
            "[design]\nkind = \"morris\"\nranges = \"table3\"\ntrajectories = 10\nlevels = 5\n",
            "levels = 5 must be even",
        ),
        (
            "[design]\nkind = \"lhs\"\nn = 10\nsecond_order = true\nranges = \"table3\"\n",
            "`second_order` does not apply to a lhs design",
        ),
        (
            "[design]\nkind = \"lhs\"\nn = 10\n[[design.factor]]\nname = \"hydraulics.p0_mpa\"\nfrom = 3.0\nto = 1.0\n",
            "from = 3 must be below to = 1",
        ),
        (
            "[design]\nkind = \"sobol\"\nranges = \"table3\"\nn = 8\n[sensitivity]\nfailed = \"ignore\"\n",
            "unknown failed = `ignore`; valid: fail, drop",
        ),
        (
            "[design]\nkind = \"sobol\"\nranges = \"table3\"\nn = 8\n[sensitivity]\nconfidence = 1.5\n",
            "confidence = 1.5 is outside its valid range (0, 1)",
        ),
    ] {
        let path = write_study(&dir, "bad", body);
        let o = dhis(&["run", path.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()], &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{body}: {err}");
        assert!(err.contains("bad.toml:") && err.contains(expected), "{body}: {err}");
    }
}

#[test]
fn lhs_and_morris_designs_map_the_unit_cube_onto_the_factor_ranges() {
    let dir = scratch("gsa_designs");
    let lhs = write_study(&dir, "lhs", "[design]\nkind = \"lhs\"\nn = 40\nseed = 5\nranges = \"table3\"\n");
    let study = Study::load(&lhs).unwrap();
    assert_eq!(study.design.len(), 40);
    // One point per stratum of each Table 3 range.
    for (j, t) in dhis_model::TABLE3.iter().enumerate() {
        let mut strata: Vec<usize> = (0..40)
            .map(|i| ((study.design.point(i).1[j].1 - t.from) / (t.to - t.from) * 40.0).floor() as usize)
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..40).collect::<Vec<_>>(), "{}", t.name);
    }
    let morris =
        write_study(&dir, "morris", "[design]\nkind = \"morris\"\ntrajectories = 6\nseed = 2\nranges = \"table3\"\n");
    let study = Study::load(&morris).unwrap();
    let Design::Morris { levels, .. } = &study.design else { panic!("a morris design") };
    assert_eq!((*levels, study.design.len()), (4, 6 * 5));
    // Each step moves exactly one factor, by Δ = 2/3 of its range (p = 4).
    for t in 0..6 {
        for step in 1..5 {
            let (a, b) = (study.design.point(t * 5 + step - 1).1, study.design.point(t * 5 + step).1);
            let moved: Vec<f64> = a
                .iter()
                .zip(&b)
                .zip(dhis_model::TABLE3)
                .filter(|((x, y), _)| x.1 != y.1)
                .map(|((x, y), t)| (y.1 - x.1).abs() / (t.to - t.from))
                .collect();
            assert_eq!(moved.len(), 1, "trajectory {t} step {step}");
            assert!((moved[0] - 2.0 / 3.0).abs() < 1e-12, "trajectory {t} step {step}: {moved:?}");
        }
    }
}

#[test]
fn sobol_study_records_roles_writes_indices_and_analyze_recomputes_them() {
    let dir = scratch("gsa_sobol");
    let study = write_study(&dir, "sobol", SOBOL);
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    let b = read(&out.join("runs.parquet"));
    assert!(b.metadata.contains_key(key::GSA));
    let roles = strings(&b, col::ROLE);
    // SALib's row order: A, AB_1, AB_2, AB_3, B per base sample.
    assert_eq!(roles[..5].iter().map(|r| r.clone().unwrap()).collect::<Vec<_>>(), ["A", "AB_1", "AB_2", "AB_3", "B"]);
    let base = b.int(col::BASE).unwrap();
    assert_eq!((base[0], base[4], base[5]), (Some(0), Some(0), Some(1)));
    assert!(b.int(col::TRAJECTORY).unwrap()[0].is_none());
    // AB_2 is A with the second factor from B.
    let (p0, daf) = (b.float("hydraulics.p0_mpa").unwrap(), b.float("hydraulics.delta_a_f_cm2").unwrap());
    assert_eq!(p0[2], p0[0]);
    assert_eq!(daf[2], daf[4]);

    let sens = read(&out.join("sensitivity.parquet"));
    assert_eq!(sens.metadata[key::LAYOUT], "sensitivity");
    assert_eq!(sens.metadata[key::STUDY_HASH], b.metadata[key::STUDY_HASH]);
    let sens = [sens];
    let stats = strings(&sens[0], "statistic");
    assert!(stats.iter().any(|s| s.as_deref() == Some("S1")) && stats.iter().any(|s| s.as_deref() == Some("ST")));
    // R_g1/R_g2 barely matters for the roll amplitude; p0 and ΔA_f carry it.
    let md = fs::read_to_string(out.join("sensitivity.md")).unwrap();
    let roll = md.split("(`roll_amplitude_deg`): S-III handling").nth(1).unwrap();
    let first_row = roll.lines().find(|l| l.starts_with("| ") && !l.starts_with("| factor")).unwrap();
    assert!(!first_row.contains("R<sub>g1</sub>"), "{roll}");
    assert!(md.contains("p<sub>0</sub> ∈ [1, 3] MPa"), "factor ranges with units: {md}");

    // analyze rewrites the same bytes from runs.parquet alone, also after a sharded run + merge.
    let before = fs::read(out.join("sensitivity.parquet")).unwrap();
    fs::remove_file(out.join("sensitivity.parquet")).unwrap();
    let o = dhis(&["analyze", out.to_str().unwrap()], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(fs::read(out.join("sensitivity.parquet")).unwrap(), before);
}

#[test]
fn sobol_indices_do_not_depend_on_threads_or_shards() {
    let dir = scratch("gsa_shards");
    let body = SOBOL.replace("n = 64", "n = 128");
    let study = write_study(&dir, "sobol", &body);
    let (one, merged) = (dir.join("one"), dir.join("merged"));
    run_ok(&study, &one, &["--threads", "1"]);
    for k in ["1/2", "2/2"] {
        run_ok(&study, &merged, &["--shard", k]);
    }
    let o = dhis(&["merge", merged.to_str().unwrap()], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["runs.parquet", "sensitivity.parquet", "sensitivity.md"] {
        assert!(fs::read(one.join(f)).unwrap() == fs::read(merged.join(f)).unwrap(), "{f} differs after shards");
    }
}

/// Marks the `failed` runs failed in runs.parquet, keeping its schema and metadata.
fn fail_runs(runs: &Path, failed: &[i64]) {
    let (schema, batches) = dhis_study::io::batches(runs).unwrap();
    let mut sink = dhis_study::io::ParquetSink::create(runs, schema.clone()).unwrap();
    for b in batches {
        let b = b.unwrap();
        let run = b.column_by_name(col::RUN).unwrap().as_any().downcast_ref::<arrow::array::Int64Array>().unwrap();
        let old =
            arrow::compute::cast(b.column_by_name(col::STATUS).unwrap(), &arrow::datatypes::DataType::Utf8).unwrap();
        let old = old.as_any().downcast_ref::<arrow::array::StringArray>().unwrap();
        let status: DictionaryArray<Int32Type> = (0..b.num_rows())
            .map(|i| if failed.contains(&run.value(i)) { Some("failed") } else { Some(old.value(i)) })
            .collect();
        let idx = schema.index_of(col::STATUS).unwrap();
        let mut cols = b.columns().to_vec();
        cols[idx] = Arc::new(status);
        sink.write(&RecordBatch::try_new(schema.clone(), cols).unwrap()).unwrap();
    }
    sink.finish().unwrap();
}

#[test]
fn failed_runs_either_stop_the_analysis_or_drop_their_base_samples() {
    let dir = scratch("gsa_failed");
    for policy in ["fail", "drop"] {
        let body = SOBOL.replace("seed = 3", &format!("seed = 3\nfailed = \"{policy}\""));
        let study = write_study(&dir, policy, &body);
        let out = dir.join(policy);
        run_ok(&study, &out, &[]);
        fail_runs(&out.join("runs.parquet"), &[5, 6]);
        let o = dhis(&["analyze", out.to_str().unwrap()], &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        if policy == "fail" {
            // Failed runs the study does not allow: exit 3, and no summaries from partial data.
            assert_eq!(o.status.code(), Some(3), "{err}");
            assert!(err.contains("2 run(s) failed, the first at row 5") && err.contains("failed = \"drop\""), "{err}");
        } else {
            assert!(o.status.success(), "{err}");
            let sens = read(&out.join("sensitivity.parquet"));
            let dropped = sens.int(col::DROPPED).unwrap();
            let samples = sens.int(col::SAMPLES).unwrap();
            assert!(dropped.iter().all(|d| *d == Some(1)), "one base sample (runs 5 and 6) dropped");
            assert!(samples.iter().all(|s| *s == Some(63)));
            let md = fs::read_to_string(out.join("sensitivity.md")).unwrap();
            assert!(md.contains("1 base samples dropped for failed runs"), "{md}");
        }
    }
}
