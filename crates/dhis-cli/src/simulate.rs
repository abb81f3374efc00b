//! `dhis simulate`: handling runs of the paper's Figure 5.

use anyhow::{Context, anyhow};
use dhis_model::{Model, RunStatus, Sample, StandardMetrics, run_manoeuvre};
use dhis_study::schema::{self, key};
use dhis_study::{io, timeseries_batch, write_parquet};

use crate::Failure;
use crate::args::SimulateConfig;

pub fn run(c: &SimulateConfig) -> Result<(), Failure> {
    let mut failed = Vec::new();
    let mut series = Vec::new();
    let mut standard = Vec::new();
    println!(
        "{:<6} {:>10} {:>10} {:>10} {:>10} {:>10} {:>8} {:>11} {:>5}  status",
        "susp", "phi_a_deg", "phi_pk_deg", "Ftz1a_N", "Ftz1pk_N", "ay_pk_m/s2", "LTR_pk", "p_min_MPa", "lift"
    );
    for &s in &c.suspensions {
        let model = Model::new(&c.params, s).map_err(|e| Failure::Usage(e.into()))?;
        let mut samples: Vec<Sample> = Vec::new();
        let ran = run_manoeuvre(&model, &c.manoeuvre, c.integrator, None, |x| samples.push(*x));
        if let Some(m) = ran.standard {
            standard.push((s.label(), m));
        }
        let run = ran.run;
        match &run.metrics {
            Some(m) => println!(
                "{:<6} {:>10.4} {:>10.4} {:>10.2} {:>10.2} {:>10.4} {:>8.4} {:>11} {:>5}  {}{}",
                s.label(),
                m.roll_amplitude_deg,
                m.roll_peak_deg,
                m.ftz1_amplitude_n,
                m.ftz1_peak_deviation_n,
                m.lateral_acc_peak_m_s2,
                m.ltr_peak,
                m.min_chamber_pressure_mpa.map_or("-".to_string(), |p| format!("{p:.4}")),
                if m.wheel_lift { "yes" } else { "no" },
                run.status.label(),
                if run.status == RunStatus::Ok { String::new() } else { format!(": {}", run.status.message()) },
            ),
            None => println!("{:<6} {:>10}  failed: {}", s.label(), "-", run.status.message()),
        }
        if run.metrics.is_none() {
            failed.push(s.label());
        } else {
            series.push((0, s, samples));
        }
    }
    print_standard(c.manoeuvre.kind(), &standard);
    println!(
        "integrator: {}; samples every {} s over {} s",
        c.integrator, c.manoeuvre.sample_interval_s, c.manoeuvre.duration_s
    );
    // A previous output is never replaced by one with no run in it.
    if series.is_empty() {
        return Err(Failure::RunsFailed(anyhow!("every run failed; {} is left as it was", c.out.display())));
    }
    let rows: usize = series.iter().map(|(_, _, v)| v.len()).sum();
    // The inputs play the part of a study: recorded as canonical JSON with their hash.
    let inputs = serde_json::json!({
        "name": "simulate",
        "suspensions": c.suspensions.iter().map(|s| s.label()).collect::<Vec<_>>(),
        "params": c.params,
        "manoeuvre": c.manoeuvre,
        "integrator": c.integrator,
    })
    .to_string();
    let meta = io::metadata(
        schema::timeseries(),
        &[
            (key::STUDY, inputs.clone()),
            (key::STUDY_HASH, dhis_study::content_hash(&inputs)),
            (key::ROWS, rows.to_string()),
        ],
    );
    let batch = timeseries_batch("simulate", &series, &meta).map_err(|e| Failure::Run(e.into()))?;
    write_parquet(&c.out, &batch).with_context(|| format!("writing {}", c.out.display())).map_err(Failure::Run)?;
    println!("wrote {} ({rows} rows)", c.out.display());
    if !failed.is_empty() {
        return Err(Failure::RunsFailed(anyhow!("{} failed (not in the time series)", failed.join(", "))));
    }
    Ok(())
}

/// The metrics of a standard manoeuvre (docs/model.md §14) that apply to it, one line per
/// suspension, after the paper's metrics.
fn print_standard(kind: &str, rows: &[(&str, StandardMetrics)]) {
    if rows.is_empty() {
        return;
    }
    let cell = |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |v| format!("{v:.digits$}"));
    println!("{kind}:");
    match kind {
        "step" | "j_turn" => {
            println!(
                "{:<6} {:>10} {:>8} {:>9} {:>8} {:>12} {:>8} {:>9} {:>8} {:>9} {:>9}",
                "susp",
                "r/d_1/s",
                "T_r_s",
                "T_rpk_s",
                "U_r",
                "ay/d_m/s2rad",
                "T_a_s",
                "T_apk_s",
                "U_a",
                "lift2_s",
                "lift2_dur"
            );
            for (s, m) in rows {
                let (r, a) = (m.yaw_rate, m.lateral_acc);
                println!(
                    "{:<6} {:>10} {:>8} {:>9} {:>8} {:>12} {:>8} {:>9} {:>8} {:>9} {:>9}",
                    s,
                    cell(r.map(|r| r.gain), 4),
                    cell(r.map(|r| r.response_time_s), 4),
                    cell(r.and_then(|r| r.peak_time_s), 4),
                    cell(r.map(|r| r.overshoot), 4),
                    cell(a.map(|a| a.gain), 3),
                    cell(a.map(|a| a.response_time_s), 4),
                    cell(a.and_then(|a| a.peak_time_s), 4),
                    cell(a.map(|a| a.overshoot), 4),
                    cell(m.two_wheel_lift_onset_s, 3),
                    cell(m.two_wheel_lift_duration_s, 3),
                );
            }
        }
        _ => {
            println!(
                "{:<6} {:>8} {:>10} {:>9} {:>10} {:>10} {:>10} {:>10}",
                "susp", "A_deg", "amp_deg", "lift2_s", "lift2_dur", "r_ratio1", "r_ratio175", "Y107_m"
            );
            for (s, m) in rows {
                println!(
                    "{:<6} {:>8} {:>10} {:>9} {:>10} {:>10} {:>10} {:>10}",
                    s,
                    cell(m.sis_handwheel_a_deg, 3),
                    cell(m.handwheel_amplitude_deg, 2),
                    cell(m.two_wheel_lift_onset_s, 3),
                    cell(m.two_wheel_lift_duration_s, 3),
                    cell(m.yaw_rate_ratio_1s, 4),
                    cell(m.yaw_rate_ratio_1_75s, 4),
                    cell(m.lateral_displacement_m, 3),
                );
            }
        }
    }
}
