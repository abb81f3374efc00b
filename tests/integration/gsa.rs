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

#[test]
fn distributions_groups_and_given_methods_are_validated_with_file_line_and_range() {
    let dir = scratch("gsa_validate_dists");
    let factor = |body: &str| {
        format!("[design]\nkind = \"sobol\"\nn = 8\n[[design.factor]]\nname = \"hydraulics.p0_mpa\"\n{body}")
    };
    let two = "[[design.factor]]\nname = \"hydraulics.lambda_a_f\"\nfrom = 0.2\nto = 0.5\n";
    for (body, expected) in [
        (
            factor("dist = \"gamma\"\nbounds = [1.0, 2.0]\n"),
            "unknown distribution `gamma`: expected one of unif, triang, norm, truncnorm, lognorm, logunif, weibull",
        ),
        (
            factor("dist = \"norm\"\nbounds = [2.0, -0.1]\n"),
            "norm parameter `std` = -0.1 is invalid: expected greater than 0",
        ),
        (
            factor("dist = \"truncnorm\"\nbounds = [2.2, 1.8, 2.0, 0.1]\n"),
            "truncnorm parameter `upper` = 1.8 is invalid: expected greater than lower",
        ),
        (
            factor("dist = \"norm\"\nfrom = 1.0\nto = 2.0\n"),
            "a `norm` distribution takes SALib's `bounds = [...]`, not `from`/`to`",
        ),
        // The tails of an unbounded distribution must stay inside the parameter's valid range.
        (
            factor("dist = \"norm\"\nbounds = [2.0, 2.0]\n"),
            "(norm) reaches its 1e-9 quantile -9.995614030015373: hydraulics.p0_mpa = -9.995614030015373 is outside its valid range [0, 10] (MPa); narrow it or cut its tails with truncnorm",
        ),
        (
            factor("dist = \"triang\"\nbounds = [1.0, 12.0, 0.5]\n"),
            "(triang) reaches 12: hydraulics.p0_mpa = 12 is outside its valid range [0, 10] (MPa)",
        ),
        (
            factor("dist = \"norm\"\nbounds = [2.0, 0.1]\n")
                .replace("kind = \"sobol\"\nn = 8", "kind = \"morris\"\ntrajectories = 4")
                + two,
            "a morris design needs a bounded distribution (its grid reaches the ends); `norm` is not",
        ),
        (
            factor("from = 1.0\nto = 2.0\ngroup = \"gas\"\n").replace("kind = \"sobol\"", "kind = \"lhs\""),
            "groups apply to sobol designs (SALib's groups); this is a lhs design",
        ),
        (
            factor("from = 1.0\nto = 2.0\ngroup = \"gas\"\n")
                + &two.replace("to = 0.5\n", "to = 0.5\ngroup = \"gas\"\n"),
            "every factor is in group `gas`; grouped Sobol indices need at least 2 groups",
        ),
        (
            "[design]\nkind = \"sobol\"\nn = 8\nranges = \"table3\"\n[sensitivity]\nmethods = [\"delta\"]\n".into(),
            "methods = [...] (rbd_fast, delta) estimate from given data: lhs, points or grid designs; a sobol design gives S1/ST",
        ),
        (
            "[design]\nkind = \"lhs\"\nn = 8\nranges = \"table3\"\n[sensitivity]\nmethods = [\"fast\"]\n".into(),
            "unknown method `fast`; valid: rbd_fast, delta",
        ),
        (
            "[design]\nkind = \"lhs\"\nn = 8\nranges = \"table3\"\n[sensitivity]\nmethods = [\"delta\", \"delta\"]\n"
                .into(),
            "method `delta` listed twice",
        ),
    ] {
        let path = write_study(&dir, "bad", &body);
        let out = dir.join("out");
        let o = dhis(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap()], &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{body}: {err}");
        assert!(err.contains("bad.toml:") && err.contains(expected), "{body}: {err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(!out.exists(), "nothing written for bad input");
    }
}

#[test]
fn sobol_factors_follow_their_distributions() {
    // Closed forms: the design's sample moments and support for a normal, a truncated normal
    // and a lognormal factor (SALib's bounds conventions) over N = 1024 base samples.
    let dir = scratch("gsa_dists");
    let body = "[design]\nkind = \"sobol\"\nn = 1024\n\
        [[design.factor]]\nname = \"hydraulics.delta_a_f_cm2\"\ndist = \"norm\"\nbounds = [4.0, 0.2]\n\
        [[design.factor]]\nname = \"hydraulics.p0_mpa\"\ndist = \"truncnorm\"\nbounds = [1.8, 2.2, 2.0, 0.1]\n\
        [[design.factor]]\nname = \"hydraulics.r_g12_pa_s_per_m3\"\ndist = \"lognorm\"\nbounds = [18.420680743952367, 0.1]\n";
    let study = Study::load(&write_study(&dir, "dists", body)).unwrap();
    let column = |j: usize| -> Vec<f64> {
        // Base sample rows A only (every 5th row), so the values are the Sobol points' images.
        (0..1024).map(|i| study.design.point(i * 5).1[j].1).collect()
    };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let sd = |v: &[f64]| {
        let m = mean(v);
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    let daf = column(0);
    assert!((mean(&daf) - 4.0).abs() < 2e-3, "norm mean {}", mean(&daf));
    assert!((sd(&daf) / 0.2 - 1.0).abs() < 0.01, "norm sd {}", sd(&daf));
    let p0 = column(1);
    assert!(p0.iter().all(|v| (1.8..=2.2).contains(v)), "truncnorm support");
    // A normal truncated at ±2σ: sd = σ·sqrt(1 − 2·2φ(2)/(2Φ(2) − 1)) = 0.08796 MPa.
    let phi2 = (-2.0f64).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let z = 0.954_499_736_103_641_6; // 2Φ(2) − 1
    let want = 0.1 * (1.0 - 4.0 * phi2 / z).sqrt();
    assert!((sd(&p0) / want - 1.0).abs() < 0.01, "truncnorm sd {} vs {want}", sd(&p0));
    assert!((mean(&p0) - 2.0).abs() < 1e-3, "truncnorm mean {}", mean(&p0));
    // lognorm: ln x is normal with mean ln(1e8) and sd 0.1.
    let ln: Vec<f64> = column(2).iter().map(|v| v.ln()).collect();
    assert!((mean(&ln) - 1e8f64.ln()).abs() < 1e-3 && (sd(&ln) / 0.1 - 1.0).abs() < 0.01, "lognorm");
}

#[test]
fn rbd_fast_and_delta_agree_with_sobol_on_the_same_model() {
    // A second method: first-order indices of the S-III roll amplitude over p0 and λ_Af from
    // Saltelli's estimator (N = 512) and from RBD-FAST and delta on a 600-point Latin hypercube.
    let dir = scratch("gsa_given");
    let factors = "[[design.factor]]\nname = \"hydraulics.p0_mpa\"\nfrom = 0.5\nto = 4.0\n\
                   [[design.factor]]\nname = \"hydraulics.lambda_a_f\"\nfrom = 0.1\nto = 0.8\n";
    let sobol =
        write_study(&dir, "sob", &format!("[design]\nkind = \"sobol\"\nn = 512\n{factors}[sensitivity]\nseed = 2\n"));
    let lhs = write_study(
        &dir,
        "lhs",
        &format!(
            "[design]\nkind = \"lhs\"\nn = 600\nseed = 4\n{factors}[sensitivity]\nmethods = [\"rbd_fast\", \"delta\"]\nbootstrap = 50\n"
        ),
    );
    run_ok(&sobol, &dir.join("sob"), &[]);
    run_ok(&lhs, &dir.join("lhs"), &[]);
    let s1 = |out: &str, method: &str| -> Vec<(String, f64, u64)> {
        let f = read(&dir.join(out).join("sensitivity.parquet"));
        let (m, st, me, p) =
            (strings(&f, "method"), strings(&f, "statistic"), strings(&f, "metric"), strings(&f, "parameter"));
        let (v, rank) = (f.float("value").unwrap(), f.int("rank").unwrap());
        (0..f.len())
            .filter(|&i| {
                m[i].as_deref() == Some(method)
                    && st[i].as_deref() == Some("S1")
                    && me[i].as_deref() == Some("roll_amplitude_deg")
            })
            .map(|i| (p[i].clone().unwrap(), v[i].unwrap(), rank[i].unwrap() as u64))
            .collect()
    };
    let reference = s1("sob", "sobol");
    assert_eq!(reference.len(), 2);
    for method in ["rbd_fast", "delta"] {
        let got = s1("lhs", method);
        assert_eq!(got.len(), 2, "{method}");
        for ((name, want, want_rank), (gname, value, rank)) in reference.iter().zip(&got) {
            assert_eq!(name, gname);
            assert!((value - want).abs() < 0.06, "{method} S1 {name}: {value} vs Sobol {want}");
            assert_eq!(rank, want_rank, "{method} ranks {name} as Sobol does (ranked within its method)");
        }
        // value_unit: indices are dimensionless.
        let f = read(&dir.join("lhs").join("sensitivity.parquet"));
        assert!(strings(&f, "value_unit").iter().all(|u| u.as_deref() == Some("1")));
    }

    // `dhis analyze --method` estimates the same from a study that did not ask for it.
    let plain = write_study(
        &dir,
        "plain",
        &format!("[design]\nkind = \"lhs\"\nn = 600\nseed = 4\n{factors}[sensitivity]\nbootstrap = 50\n"),
    );
    let out = dir.join("plain");
    run_ok(&plain, &out, &[]);
    assert!(!out.join("sensitivity.parquet").exists(), "an lhs study without methods has no indices");
    let o = dhis(&["analyze", out.to_str().unwrap(), "--method", "rbd-fast,delta"], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let values = |d: &Path| read(&d.join("sensitivity.parquet")).float("value").unwrap().to_vec();
    assert_eq!(values(&out), values(&dir.join("lhs")), "same rows, same indices");
    // A design without a sample of varied factors is refused, with the designs that have one.
    let o = dhis(&["analyze", dir.join("sob").to_str().unwrap(), "--method", "delta"], &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("lhs, points or grid designs"), "{err}");
}

#[test]
fn grouped_sobol_indices_are_per_group_and_bound_their_members() {
    // Two groups: {p0, R_g} and {ΔA_f, λ_Af}. The group's S1 is at least the sum of its members'
    // S1 (closed form for the Sobol decomposition: S1(u) = Σ S1(i) + interactions within u), up
    // to estimation error, and the groups' S1 stay within [−0.05, ST + 0.05].
    let dir = scratch("gsa_groups");
    let factors = [
        ("hydraulics.p0_mpa", 0.5, 4.0, "gas"),
        ("hydraulics.r_g12_pa_s_per_m3", 0.0, 4.6e8, "gas"),
        ("hydraulics.delta_a_f_cm2", 1.0, 13.0, "areas"),
        ("hydraulics.lambda_a_f", 0.1, 0.8, "areas"),
    ];
    let block = |group: bool| {
        factors
            .iter()
            .map(|(n, a, b, g)| {
                let g = if group { format!("group = \"{g}\"\n") } else { String::new() };
                format!("[[design.factor]]\nname = \"{n}\"\nfrom = {a:?}\nto = {b:?}\n{g}")
            })
            .collect::<String>()
    };
    let grouped = write_study(&dir, "grouped", &format!("[design]\nkind = \"sobol\"\nn = 1024\n{}", block(true)));
    let single = write_study(&dir, "single", &format!("[design]\nkind = \"sobol\"\nn = 1024\n{}", block(false)));
    run_ok(&grouped, &dir.join("grouped"), &[]);
    run_ok(&single, &dir.join("single"), &[]);
    let runs = read(&dir.join("grouped").join("runs.parquet"));
    assert_eq!(runs.len(), 1024 * 4, "N (groups + 2) runs");
    let index = |out: &str, stat: &str, p: &str| -> f64 {
        let f = read(&dir.join(out).join("sensitivity.parquet"));
        let (st, me, pa) = (strings(&f, "statistic"), strings(&f, "metric"), strings(&f, "parameter"));
        let v = f.float("value").unwrap();
        (0..f.len())
            .find(|&i| {
                st[i].as_deref() == Some(stat)
                    && me[i].as_deref() == Some("roll_amplitude_deg")
                    && pa[i].as_deref() == Some(p)
            })
            .and_then(|i| v[i])
            .unwrap_or_else(|| panic!("{out} {stat} {p}"))
    };
    for (group, members) in [("gas", [0, 1]), ("areas", [2, 3])] {
        let s1 = index("grouped", "S1", group);
        let st = index("grouped", "ST", group);
        let sum: f64 = members.iter().map(|&j| index("single", "S1", factors[j].0)).sum();
        assert!(s1 > sum - 0.04, "{group}: S1 {s1} vs members' S1 sum {sum}");
        assert!(s1 > -0.05 && s1 < st + 0.05, "{group}: S1 {s1}, ST {st}");
    }
}
