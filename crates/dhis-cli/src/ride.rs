//! `dhis ride` and `dhis weighting`: frequency-domain ride comfort.

use anyhow::{Context, anyhow};
use dhis_model::Model;
use dhis_ride::{Ride, RideGrid};
use dhis_study::schema::{self, key};
use dhis_study::{io, psd_batch, write_parquet};

use crate::Failure;
use crate::args::{RideConfig, WeightingConfig};

pub fn run(c: &RideConfig) -> Result<(), Failure> {
    let grid = RideGrid::new(&c.settings, c.params.speed_m_s()).map_err(|e| Failure::Usage(e.into()))?;
    let mut failed = Vec::new();
    println!(
        "{:<6} {:<7} {:>10} {:>10} {:>10} {:>13} {:>14} {:>11}",
        "susp", "mode", "sx_m/s2", "sy_m/s2", "sz_m/s2", "sroll_rad/s2", "spitch_rad/s2", "saw_m/s2"
    );
    let mut curves = Vec::new();
    for &s in &c.suspensions {
        let model = Model::new(&c.params, s).map_err(|e| Failure::Usage(e.into()))?;
        let ride = match Ride::new(&model) {
            Ok(r) => r,
            Err(e) => {
                println!("{:<6} failed: {e}", s.label());
                failed.push(s.label());
                continue;
            }
        };
        for r in ride.sigma(&grid, &c.modes) {
            println!(
                "{:<6} {:<7} {:>10.5} {:>10.5} {:>10.5} {:>13.5} {:>14.5} {:>11.5}",
                s.label(),
                r.mode.name(),
                r.x_m_s2,
                r.y_m_s2,
                r.z_m_s2,
                r.roll_rad_s2,
                r.pitch_rad_s2,
                r.total_m_s2
            );
            if c.psd.is_some() {
                curves.extend(ride.weighted_psd(&grid, r.mode).into_iter().map(|p| (s, r.mode, p)));
            }
        }
    }
    let st = &c.settings;
    println!(
        "road G_d(n0) = {:e} m^3, w = {}, {} km/h; band {}-{} Hz, {} log-spaced frequencies; k = ({}, {}, {})",
        st.road.gd_n0_m3,
        st.road.waviness,
        c.params.speed_kmh,
        st.band.low_hz,
        st.band.high_hz,
        st.frequencies,
        st.factors.x,
        st.factors.y,
        st.factors.z
    );
    if let Some(path) = &c.psd
        && !curves.is_empty()
    {
        let inputs = serde_json::json!({
            "name": "ride",
            "suspensions": c.suspensions.iter().map(|s| s.label()).collect::<Vec<_>>(),
            "modes": c.modes,
            "params": c.params,
            "ride": c.settings,
        })
        .to_string();
        let meta = io::metadata(
            schema::psd(),
            &[
                (key::STUDY, inputs.clone()),
                (key::STUDY_HASH, dhis_study::content_hash(&inputs)),
                (key::ROWS, curves.len().to_string()),
            ],
        );
        let batch = psd_batch(&curves, &meta).map_err(|e| Failure::Run(e.into()))?;
        write_parquet(path, &batch).with_context(|| format!("writing {}", path.display())).map_err(Failure::Run)?;
        println!("wrote {} ({} rows)", path.display(), curves.len());
    }
    if !failed.is_empty() {
        return Err(Failure::RunsFailed(anyhow!("{} failed", failed.join(", "))));
    }
    Ok(())
}

pub fn print_weighting(c: &WeightingConfig) {
    for &f in &c.freq_hz {
        println!("{}", c.weighting.magnitude(f));
    }
}
