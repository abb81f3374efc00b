//! Wall time of one 8 s sine-steer handling run per suspension and integrator, and of one
//! right-hand-side evaluation.
//!
//! Before timing, prints for each configuration the right-hand-side evaluations and the
//! relative error of φ_a, F_tz1a and the worst of all handling metrics against the RK4 0.1 ms
//! reference (sampled every 0.1 ms), so the speed numbers come with the accuracy they buy. Run
//! with `cargo bench -p dhis-model --bench handling`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use dhis_model::{
    HandlingMetrics, Inputs, Integrator, Manoeuvre, Model, N_STATES, Params, Suspension, run_handling,
    run_handling_metrics,
};

const CONFIGS: [Integrator; 4] = [
    Integrator::Rk4 { step_s: 1e-3 },
    Integrator::Dopri5 { rtol: 1e-3 },
    Integrator::Dopri5 { rtol: 1e-5 },
    Integrator::Dopri5 { rtol: 1e-7 },
];

/// The metrics as numbers, in declaration order.
fn values(m: &HandlingMetrics) -> [f64; 8] {
    [
        m.roll_amplitude_deg,
        m.roll_peak_deg,
        m.ftz1_amplitude_n,
        m.ftz1_peak_deviation_n,
        m.lateral_acc_peak_m_s2,
        m.yaw_rate_peak_deg_s,
        m.ltr_peak,
        m.min_chamber_pressure_mpa.unwrap_or(1.0),
    ]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn accuracy_table() {
    let mut fine = Manoeuvre::default();
    fine.sample_interval_s = 1e-4;
    eprintln!(
        "suspension integrator             rhs_evals  steps  rejected  phi_a_rel_err  ftz1a_rel_err  worst_metric_rel_err"
    );
    for s in Suspension::ALL {
        let m = Model::new(&Params::default(), s).unwrap();
        let reference = run_handling_metrics(&m, &fine, Integrator::Rk4 { step_s: 1e-4 }, None).metrics.unwrap();
        for integ in CONFIGS {
            let run = run_handling_metrics(&m, &Manoeuvre::default(), integ, None);
            let got = run.metrics.unwrap();
            let worst = values(&got).iter().zip(values(&reference)).map(|(a, b)| rel(*a, b)).fold(0.0, f64::max);
            eprintln!(
                "{:<10} {:<22} {:>9} {:>6} {:>9} {:>14.2e} {:>14.2e} {:>21.2e}",
                s.label(),
                integ.to_string(),
                run.stats.rhs_evals,
                run.stats.steps,
                run.stats.rejected,
                rel(got.roll_amplitude_deg, reference.roll_amplitude_deg),
                rel(got.ftz1_amplitude_n, reference.ftz1_amplitude_n),
                worst,
            );
        }
    }
}

fn handling(c: &mut Criterion) {
    accuracy_table();
    let man = Manoeuvre::default();
    let mut group = c.benchmark_group("handling_8s");
    for s in Suspension::ALL {
        let m = Model::new(&Params::default(), s).unwrap();
        for integ in CONFIGS {
            group.bench_function(format!("{}/{}", s.label(), integ), |b| {
                b.iter(|| black_box(run_handling_metrics(&m, black_box(&man), integ, None)))
            });
        }
        // The same run with its time series sampled on the 5 ms grid (`dhis simulate`,
        // studies with `timeseries = true`).
        group.bench_function(format!("{}/{} with samples", s.label(), Integrator::DEFAULT), |b| {
            b.iter(|| black_box(run_handling(&m, black_box(&man), Integrator::DEFAULT, None, |x| _ = black_box(x))))
        });
    }
    group.finish();
}

/// One evaluation of the equations of motion at a state from the middle of the manoeuvre.
fn rhs(c: &mut Criterion) {
    let mut group = c.benchmark_group("rhs");
    for s in Suspension::ALL {
        let m = Model::new(&Params::default(), s).unwrap();
        let mut y = [0.0; N_STATES];
        run_handling(&m, &Manoeuvre::default(), Integrator::DEFAULT, None, |x| {
            if (x.t_s - 2.0).abs() < 1e-9 {
                y[dhis_model::idx::PHI] = x.roll_rad;
            }
        });
        // A representative mid-manoeuvre state: roll, heave, wheel deflections and some flow.
        let scales = m.state_scales();
        for (i, v) in y.iter_mut().enumerate() {
            if *v == 0.0 {
                *v = 0.3 * scales[i] * ((i * 7 + 3) % 5) as f64 / 5.0;
            }
        }
        let inputs = Inputs { steer_rad: 0.03, ..Inputs::default() };
        let mut dy = [0.0; N_STATES];
        group.bench_function(s.label(), |b| {
            b.iter(|| {
                black_box(m.evaluate(1.0, black_box(&y), &inputs, &mut dy)).ok();
                black_box(&dy);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, handling, rhs);
criterion_main!(benches);
