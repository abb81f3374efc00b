//! One ride evaluation: linearise, decompose, and integrate the weighted responses in the three
//! paper modes over 400 frequencies, per suspension; and its parts. The frequency grid (road
//! PSD and weightings) is built once, as a study does. Run with
//! `cargo bench -p dhis-ride --bench ride`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use dhis_model::{Model, Params, Suspension};
use dhis_ride::{FrequencyResponse, LinearModel, Mode, Ride, RideGrid, RideSettings};

fn ride(c: &mut Criterion) {
    let p = Params::default();
    let grid = RideGrid::new(&RideSettings::default(), p.speed_m_s()).unwrap();
    let mut group = c.benchmark_group("ride");
    for s in Suspension::ALL {
        let m = Model::new(&p, s).unwrap();
        group.bench_function(format!("{}/evaluation_3_modes_400_freq", s.label()), |b| {
            b.iter(|| Ride::new(black_box(&m)).unwrap().sigma(&grid, &Mode::PAPER))
        });
        group.bench_function(format!("{}/linearise", s.label()), |b| {
            b.iter(|| LinearModel::new(black_box(&m)).unwrap())
        });
        let lin = LinearModel::new(&m).unwrap();
        group.bench_function(format!("{}/decompose", s.label()), |b| {
            b.iter(|| FrequencyResponse::new(black_box(lin.clone())).unwrap())
        });
        let r = Ride::new(&m).unwrap();
        group.bench_function(format!("{}/sigma_3_modes", s.label()), |b| {
            b.iter(|| r.sigma(black_box(&grid), &Mode::PAPER))
        });
    }
    group.finish();
}

criterion_group!(benches, ride);
criterion_main!(benches);
