//! What a CI pipeline gates on: `dhis compare` (metrics, failures, rankings, indices, designs),
//! `check-claims --expect` in Markdown, JSON and JUnit, and the JSON of `analyze` and `params`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::Arc;

use arrow::array::{Array, DictionaryArray, Float64Array};
use arrow::datatypes::{DataType, Int32Type};
use arrow::record_batch::RecordBatch;
use dhis_study::schema::col;

use crate::common::{dhis_env as dhis, paper_results, scratch};

fn out(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn run_study(dir: &Path, name: &str, text: &str) -> PathBuf {
    let study = dir.join(format!("{name}.toml"));
    fs::write(&study, text).unwrap();
    let target = dir.join(name);
    let o = dhis(&["run", study.to_str().unwrap(), "--out", target.to_str().unwrap(), "--quiet"], &[]);
    assert!(o.status.success(), "{}", err(&o));
    target
}

const SWEEP: &str = "name = \"sweep\"\nanalyses = [\"handling\"]\nsuspensions = [\"S-II\", \"S-III\"]\n[baseline]\n\
    \"manoeuvre.duration_s\" = 4.0\nBASELINE\n[design]\nkind = \"oat\"\nranges = \"table3\"\npoints = POINTS\n";

fn sweep(baseline: &str, points: usize) -> String {
    SWEEP.replace("BASELINE", baseline).replace("POINTS", &points.to_string())
}

/// Rewrites a column of a Parquet file in place, keeping its schema and metadata.
fn rewrite(path: &Path, column: &str, f: impl Fn(usize, &dyn Array) -> Arc<dyn Array>) {
    let (schema, batches) = dhis_study::io::batches(path).unwrap();
    let batches: Vec<RecordBatch> = batches.map(Result::unwrap).collect();
    let mut sink = dhis_study::io::ParquetSink::create(path, schema.clone()).unwrap();
    let mut offset = 0;
    for b in batches {
        let i = schema.index_of(column).unwrap();
        let mut cols = b.columns().to_vec();
        cols[i] = f(offset, cols[i].as_ref());
        offset += b.num_rows();
        sink.write(&RecordBatch::try_new(schema.clone(), cols).unwrap()).unwrap();
    }
    sink.finish().unwrap();
}

#[test]
fn compare_reports_what_moved_and_exits_by_it() {
    let dir = scratch("ci_compare");
    let base = run_study(&dir, "base", &sweep("", 9));
    // The same study again: nothing moved.
    let same = run_study(&dir, "same", &sweep("", 9));
    let o = dhis(&["compare", base.to_str().unwrap(), same.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert!(out(&o).contains("**no change** beyond tolerance"), "{}", out(&o));
    // Another baseline: metrics and g move, the input difference is named.
    let moved = run_study(&dir, "moved", &sweep("\"hydraulics.v20_l\" = 0.31", 9));
    let o = dhis(&["compare", base.to_str().unwrap(), moved.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    let md = out(&o);
    assert!(md.contains("input differs: `params.hydraulics.v20_l: 0.3 vs 0.31`"), "{md}");
    assert!(md.contains("roll_amplitude_deg of run") && md.contains("%)"), "{md}");
    let json: serde_json::Value = serde_json::from_slice(
        &dhis(&["compare", base.to_str().unwrap(), moved.to_str().unwrap(), "--format", "json"], &[]).stdout,
    )
    .unwrap();
    let s = &json["studies"][0];
    assert!(s["metrics_moved"].as_array().unwrap().len() > 10);
    assert!(s["indices_moved"].as_array().unwrap().iter().any(|i| i["case"].as_str().unwrap().contains(": g(")));
    // A loose tolerance absorbs the change (a small g of a near-flat curve moves by 16 % here).
    let o = dhis(&["compare", base.to_str().unwrap(), moved.to_str().unwrap(), "--metric-rtol", "0.5"], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    // Runs that newly fail and a changed ranking are reported as such.
    let broken = dir.join("broken");
    fs::create_dir_all(&broken).unwrap();
    for f in ["runs.parquet", "sensitivity.parquet"] {
        fs::copy(same.join(f), broken.join(f)).unwrap();
    }
    rewrite(&broken.join("runs.parquet"), col::STATUS, |offset, a| {
        let a = arrow::compute::cast(a, &DataType::Utf8).unwrap();
        let a = a.as_any().downcast_ref::<arrow::array::StringArray>().unwrap();
        let v: DictionaryArray<Int32Type> =
            (0..a.len()).map(|i| if offset + i < 2 { Some("failed") } else { Some(a.value(i)) }).collect();
        Arc::new(v)
    });
    rewrite(&broken.join("sensitivity.parquet"), col::RANK, |_, a| {
        // Reverse every rank: the most influential becomes the least.
        let a = a.as_any().downcast_ref::<arrow::array::Int64Array>().unwrap();
        Arc::new(arrow::array::Int64Array::from_iter(a.iter().map(|r| r.map(|r| 5 - r))))
    });
    let o = dhis(&["compare", same.to_str().unwrap(), broken.to_str().unwrap(), "--format", "junit"], &[]);
    assert_eq!(o.status.code(), Some(1));
    let xml = out(&o);
    assert!(xml.starts_with("<?xml") && xml.contains("<testsuites name=\"dhis compare\""), "{xml}");
    assert!(xml.contains("name=\"no run newly fails or changes status\"><failure"), "{xml}");
    assert!(xml.contains("name=\"rankings unchanged\"><failure"), "{xml}");
    let json: serde_json::Value = serde_json::from_slice(
        &dhis(&["compare", same.to_str().unwrap(), broken.to_str().unwrap(), "--format", "json"], &[]).stdout,
    )
    .unwrap();
    assert_eq!(json["studies"][0]["status_changes"].as_array().unwrap().len(), 2);
    // A different design cannot be compared: exit 2, and it says how.
    let coarse = run_study(&dir, "coarse", &sweep("", 5));
    let o = dhis(&["compare", base.to_str().unwrap(), coarse.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(out(&o).contains("axis hydraulics.p0_mpa has 9 values in the base, 5 in the candidate"), "{}", out(&o));
    let _ = Float64Array::from(vec![0.0]);
}

#[test]
fn compare_pairs_the_studies_of_two_reproduce_folders() {
    let dir = scratch("ci_compare_reproduce");
    let results = paper_results();
    let o = dhis(
        &["compare", results.to_str().unwrap(), results.to_str().unwrap(), "--out", dir.join("c.md").to_str().unwrap()],
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    let md = fs::read_to_string(dir.join("c.md")).unwrap();
    for fig in ["fig05", "fig07", "fig13"] {
        assert!(md.contains(&format!("| {fig} |")), "{md}");
    }
    // The stored baseline the example pipelines compare with is the current code's output.
    let baseline = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/baseline");
    let o = dhis(&["compare", baseline, results.to_str().unwrap(), "--metric-rtol", "1e-5"], &[]);
    assert_eq!(o.status.code(), Some(0), "data/baseline is stale (regenerate with `just baseline`):\n{}", out(&o));
}

#[test]
fn check_claims_gates_on_a_change_of_verdict() {
    let dir = scratch("ci_claims");
    let results = paper_results();
    let expect = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/expected-claims.toml");
    let o = dhis(&["check-claims", results.to_str().unwrap(), "--expect", expect], &[]);
    assert_eq!(o.status.code(), Some(0), "{}", out(&o));
    assert!(out(&o).contains("every verdict is the expected one"), "{}", out(&o));
    // Without the expectations, the paper's failing claims fail.
    let o = dhis(&["check-claims", results.to_str().unwrap(), "--format", "json"], &[]);
    assert_eq!(o.status.code(), Some(1));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(json["total"], 21);
    assert_eq!(json["unexpected"], serde_json::json!(["C11", "C15", "C19", "C20", "C21"]));
    // A changed verdict fails, in JUnit with the claim named.
    let wrong = dir.join("wrong.toml");
    fs::write(&wrong, "[[claim]]\nid = \"C1\"\nholds = false\nreason = \"pretend\"\n").unwrap();
    let o = dhis(
        &["check-claims", results.to_str().unwrap(), "--expect", wrong.to_str().unwrap(), "--format", "junit"],
        &[],
    );
    assert_eq!(o.status.code(), Some(1));
    let xml = out(&o);
    assert!(xml.contains("failures=\"6\"") && xml.contains("C1 At the defaults"), "{xml}");
    // A bad expectations file is bad input.
    for (text, expected) in [
        ("[[claim]]\nid = \"C99\"\nholds = false\nreason = \"x\"\n", "claim `C99` is not one of C1–C21"),
        ("[[claim]]\nid = \"C11\"\nholds = false\n", "claim `C11` is expected not to hold but gives no `reason`"),
        ("[[claims]]\n", "unknown field `claims`"),
    ] {
        fs::write(&wrong, text).unwrap();
        let o = dhis(&["check-claims", results.to_str().unwrap(), "--expect", wrong.to_str().unwrap()], &[]);
        assert_eq!(o.status.code(), Some(2), "{text}");
        assert!(err(&o).contains(expected), "{text}: {}", err(&o));
    }
}

#[test]
fn analyze_and_params_speak_json() {
    let o = dhis(&["params", "--format", "json"], &[]);
    let list: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p0 = list.as_array().unwrap().iter().find(|p| p["name"] == "hydraulics.p0_mpa").unwrap();
    assert_eq!((p0["unit"].as_str(), p0["default"].as_f64(), p0["max"].as_f64()), (Some("MPa"), Some(2.0), Some(10.0)));
    let dir = scratch("ci_analyze");
    let target = run_study(&dir, "a", &sweep("", 5));
    let o = dhis(&["analyze", target.to_str().unwrap(), "--format", "json"], &[]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["method"], "oat");
}
