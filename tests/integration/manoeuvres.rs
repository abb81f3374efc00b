//! The standard manoeuvres of docs/model.md §14 against what can be known independently: the
//! linear steady state, the mirror symmetry, the SIS angle the linear gain predicts, and the
//! amplitudes as multiples of A. Every tolerance is stated where it is used.

use dhis_model::{
    Fishhook, GRAVITY, Integrator, Manoeuvre, ManoeuvreRun, Model, Params, RampSteer, RunStatus, SineDwell,
    StandardMetrics, Steer, Suspension, run_handling, run_manoeuvre,
};

fn run(m: &Model, man: &Manoeuvre) -> (ManoeuvreRun, Vec<dhis_model::Sample>) {
    run_with(m, man, Integrator::DEFAULT)
}

fn run_with(m: &Model, man: &Manoeuvre, integrator: Integrator) -> (ManoeuvreRun, Vec<dhis_model::Sample>) {
    let mut samples = Vec::new();
    let r = run_manoeuvre(m, man, integrator, None, |s| samples.push(*s));
    assert!(!matches!(r.run.status, RunStatus::Failed(_)), "{}: {:?}", m.suspension(), r.run.status);
    (r, samples)
}

fn standard(m: &Model, man: &Manoeuvre) -> StandardMetrics {
    run(m, man).0.standard.unwrap()
}

/// The linear steady-state yaw-rate gain r/δ of the 10-DOF model. In the linear range Dugoff is
/// F_y = C_α α (λ ≥ 1), the model has no roll steer or camber, so its steady state is the
/// bicycle model's with axle stiffnesses 2 C_α, written about the sprung CG: Σ F_y = M u r and
/// l_f F_f − l_r F_r = e u r with e = 2 (m_uf l_f − m_ur l_r) (docs/model.md §7).
fn linear_yaw_rate_gain(p: &Params) -> f64 {
    let v = &p.vehicle;
    let (l_f, l_r) = (v.l_f_m, v.l_r_m);
    let l = l_f + l_r;
    let mass = v.m_s_kg + 2.0 * v.m_uf_kg + 2.0 * v.m_ur_kg;
    let e = 2.0 * (v.m_uf_kg * l_f - v.m_ur_kg * l_r);
    let (c_f, c_r) = (2.0 * p.tyre.c_alpha_f_n_per_rad, 2.0 * p.tyre.c_alpha_r_n_per_rad);
    let u = p.speed_m_s();
    let k = ((l_r * mass + e) / c_f - (l_f * mass - e) / c_r) / l;
    1.0 / (l / u + k * u)
}

fn step(handwheel_deg: f64) -> Manoeuvre {
    Manoeuvre {
        duration_s: 10.0,
        steer: Steer::Step(RampSteer { handwheel_deg, ..RampSteer::STEP }),
        ..Manoeuvre::default()
    }
}

/// A 0.5° road-wheel step: the yaw-rate and lateral-acceleration gains equal the linear
/// steady state r/δ and u r/δ within 2e-4 relative (the residue is second order in the
/// angles, ~δ², and the last 9 s of settling), for all three suspensions.
#[test]
fn small_step_gains_equal_the_linear_steady_state() {
    let p = Params::default();
    let g = linear_yaw_rate_gain(&p);
    for s in Suspension::ALL {
        let m = Model::new(&p, s).unwrap();
        let st = standard(&m, &step(0.5 * m.i_sw));
        let (r, a) = (st.yaw_rate.unwrap(), st.lateral_acc.unwrap());
        let (er, ea) = ((r.gain - g).abs() / g, (a.gain - m.u * g).abs() / (m.u * g));
        eprintln!(
            "{s}: r/δ {:.6} 1/s (linear {g:.6}, error {er:.2e}), a_y/δ {:.5} (error {ea:.2e}); T_r {:.4} s, T_a {:.4} s, overshoot r {:.4}",
            r.gain, a.gain, r.response_time_s, a.response_time_s, r.overshoot
        );
        assert!(er < 2e-4 && ea < 2e-4, "{s}: errors {er:e}, {ea:e}");
        assert!(r.response_time_s > 0.0 && r.response_time_s < 1.0);
    }
}

fn mirrored(man: &Manoeuvre) -> Manoeuvre {
    let mut m = man.clone();
    match &mut m.steer {
        Steer::Step(s) | Steer::JTurn(s) => s.handwheel_deg = -s.handwheel_deg,
        Steer::Fishhook(f) => f.scale = -f.scale,
        Steer::SineDwell(d) => d.scale = -d.scale,
        _ => unreachable!(),
    }
    m
}

fn assert_mirror(a: &StandardMetrics, b: &StandardMetrics, what: &str) {
    let close = |x: Option<f64>, y: Option<f64>, name: &str| match (x, y) {
        (None, None) => {}
        (Some(x), Some(y)) => {
            assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{what} {name}: {x} vs {y}")
        }
        _ => panic!("{what} {name}: {x:?} vs {y:?}"),
    };
    for (ra, rb, n) in [(a.yaw_rate, b.yaw_rate, "yaw"), (a.lateral_acc, b.lateral_acc, "a_y")] {
        close(ra.map(|r| r.gain), rb.map(|r| r.gain), n);
        close(ra.map(|r| r.response_time_s), rb.map(|r| r.response_time_s), n);
        close(ra.and_then(|r| r.peak_time_s), rb.and_then(|r| r.peak_time_s), n);
        close(ra.map(|r| r.overshoot), rb.map(|r| r.overshoot), n);
    }
    close(a.two_wheel_lift_onset_s, b.two_wheel_lift_onset_s, "lift onset");
    close(a.two_wheel_lift_duration_s, b.two_wheel_lift_duration_s, "lift duration");
    close(a.sis_handwheel_a_deg, b.sis_handwheel_a_deg, "A");
    close(a.handwheel_amplitude_deg.map(f64::abs), b.handwheel_amplitude_deg.map(f64::abs), "amplitude");
    close(a.yaw_rate_ratio_1s, b.yaw_rate_ratio_1s, "ratio 1 s");
    close(a.yaw_rate_ratio_1_75s, b.yaw_rate_ratio_1_75s, "ratio 1.75 s");
    close(a.lateral_displacement_m, b.lateral_displacement_m, "displacement");
}

/// Steering right instead of left mirrors the run (docs/model.md §7), so every metric is the
/// same to 1e-9 relative, for every standard manoeuvre and suspension. RK4 at 1 ms, as in the
/// mirror test of the model: an adaptive integrator's step choice may differ at rounding
/// level between the two runs and amplify it.
#[test]
fn mirrored_manoeuvres_give_the_same_metrics() {
    let p = Params::default();
    let kinds = [
        step(25.0),
        Manoeuvre { duration_s: 6.0, steer: Steer::JTurn(RampSteer::J_TURN), ..Manoeuvre::default() },
        Manoeuvre { duration_s: 8.0, steer: Steer::Fishhook(Fishhook::default()), ..Manoeuvre::default() },
        Manoeuvre { duration_s: 6.0, steer: Steer::SineDwell(SineDwell::default()), ..Manoeuvre::default() },
    ];
    for s in Suspension::ALL {
        let m = Model::new(&p, s).unwrap();
        for man in &kinds {
            let rk4 = Integrator::Rk4 { step_s: 1e-3 };
            let (a, b) =
                (run_with(&m, man, rk4).0.standard.unwrap(), run_with(&m, &mirrored(man), rk4).0.standard.unwrap());
            assert_mirror(&a, &b, &format!("{s} {}", man.kind()));
        }
    }
}

/// The SIS angle A at 0.3 g against the linear prediction A_lin = 0.3 g i_sw / (u r/δ), at the
/// paper's 50 km/h and at the procedures' 80 km/h. On a ramp slow enough for the lag to vanish
/// (1 deg/s, a road-wheel ramp that ends at 1.6 A_lin) the regression finds A_lin within 1 % (0.54 % measured),
/// the remainder being the tyres' softening up to 0.375 g. At the procedure's 13.5 deg/s the
/// line is fitted to a response that lags the ramp, so A exceeds the slow ramp's by the
/// handwheel travel during a lag between 0 and the yaw-rate response time of a step (0.3 s).
#[test]
fn sis_angle_follows_the_linear_gain() {
    use dhis_model::standard_metrics::{handwheel_at_target, run_sis};
    for speed in [50.0, 80.0] {
        let mut p = Params::default();
        p.speed_kmh = speed;
        let g = linear_yaw_rate_gain(&p);
        for s in Suspension::ALL {
            let m = Model::new(&p, s).unwrap();
            let linear = (0.3 * GRAVITY * m.i_sw / (m.u * g)).to_degrees();
            let end = 1.6 * linear;
            let slow = Manoeuvre {
                duration_s: 1.0 + end,
                steer: Steer::Table(dhis_model::SteerTable {
                    time_s: vec![1.0, 1.0 + end],
                    road_wheel_deg: vec![0.0, end / m.i_sw],
                }),
                ..Manoeuvre::default()
            };
            let (x, a): (Vec<f64>, Vec<f64>) =
                run(&m, &slow).1.iter().map(|s| (s.steer_rad.to_degrees() * m.i_sw, s.lateral_acc_m_s2)).unzip();
            let a_slow = handwheel_at_target(&x, &a, 0.3).unwrap();
            let a_sis = run_sis(&m, &Default::default(), Integrator::DEFAULT, 5e-3).unwrap().handwheel_a_deg;
            let err = (a_slow - linear) / linear;
            let lag = (a_sis - a_slow) / 13.5;
            eprintln!(
                "{s} at {speed} km/h: A = {a_sis:.3} deg (SIS), {a_slow:.3} deg (1 deg/s), linear {linear:.3} deg ({:+.2} %), lag {lag:.3} s",
                100.0 * err
            );
            assert!(err.abs() < 0.01, "{s} {speed}: {err}");
            assert!(lag > 0.0 && lag < 0.3, "{s} {speed}: lag {lag}");
        }
    }
}

/// The fishhook and the sine with dwell steer at scale·A, A being the SIS angle of the same
/// vehicle and speed; the steer signal reaches that amplitude at the road wheels (1e-12
/// relative, at the dwell where it is held).
#[test]
fn scaled_amplitudes_are_multiples_of_the_sis_angle() {
    let p = Params::default();
    let m = Model::new(&p, Suspension::Dhis).unwrap();
    let a = dhis_model::standard_metrics::run_sis(&m, &Default::default(), Integrator::DEFAULT, 5e-3).unwrap();
    for scale in [6.5, 3.0, -4.0] {
        let fh = Manoeuvre {
            duration_s: 7.0,
            steer: Steer::Fishhook(Fishhook { scale, ..Fishhook::default() }),
            ..Manoeuvre::default()
        };
        let sd = Manoeuvre {
            duration_s: 6.0,
            steer: Steer::SineDwell(SineDwell { scale, ..SineDwell::default() }),
            ..Manoeuvre::default()
        };
        for man in [fh, sd] {
            let (r, samples) = run(&m, &man);
            let st = r.standard.unwrap();
            assert_eq!(st.sis_handwheel_a_deg, Some(a.handwheel_a_deg));
            assert_eq!(st.handwheel_amplitude_deg, Some(scale * a.handwheel_a_deg));
            let peak = samples.iter().map(|s| s.steer_rad).fold(0.0f64, |x, y| if y.abs() > x.abs() { y } else { x });
            let expect = (scale * a.handwheel_a_deg / m.i_sw).to_radians();
            assert!((peak.abs() - expect.abs()).abs() < 1e-12 * expect.abs(), "{}: {peak} vs {expect}", man.kind());
        }
    }
}

/// The paper's sine steer through `run_manoeuvre` is `run_handling`, bit for bit, with no
/// standard metrics.
#[test]
fn the_sine_steer_is_unchanged() {
    for s in Suspension::ALL {
        let m = Model::new(&Params::default(), s).unwrap();
        let r = run_manoeuvre(&m, &Manoeuvre::default(), Integrator::DEFAULT, None, |_| {});
        assert_eq!(r.run, run_handling(&m, &Manoeuvre::default(), Integrator::DEFAULT, None, |_| {}));
        assert_eq!(r.standard, None);
    }
}

/// What the manoeuvres show at the paper's defaults (docs/results.md), printed for the docs.
#[test]
fn standard_manoeuvres_at_the_paper_defaults() {
    let p = Params::default();
    for man in [
        Manoeuvre { duration_s: 8.0, steer: Steer::Step(RampSteer::STEP), ..Manoeuvre::default() },
        Manoeuvre { duration_s: 8.0, steer: Steer::JTurn(RampSteer::J_TURN), ..Manoeuvre::default() },
        Manoeuvre { duration_s: 8.0, steer: Steer::Fishhook(Fishhook::default()), ..Manoeuvre::default() },
        Manoeuvre { duration_s: 8.0, steer: Steer::SineDwell(SineDwell::default()), ..Manoeuvre::default() },
    ] {
        for s in Suspension::ALL {
            let m = Model::new(&p, s).unwrap();
            let (r, _) = run(&m, &man);
            let h = r.run.metrics.unwrap();
            eprintln!(
                "{} {s}: roll_pk {:.3} ltr {:.3} {:?} {}",
                man.kind(),
                h.roll_peak_deg,
                h.ltr_peak,
                r.standard.unwrap(),
                r.run.status.message()
            );
        }
    }
}
