//! `dhis modes`: the modes of the linearised vehicle (docs/model.md §13), per suspension.

use dhis_model::Model;
use dhis_ride::natural_modes;

use crate::Failure;
use crate::args::{ModesConfig, ModesFormat};

pub fn run(c: &ModesConfig) -> Result<(), Failure> {
    let mut all = Vec::new();
    for &s in &c.suspensions {
        let model = Model::new(&c.params, s).map_err(|e| Failure::Usage(e.into()))?;
        let modes = natural_modes(&model).map_err(|e| Failure::Run(anyhow::anyhow!("{}: {e}", s.label())))?;
        all.push((s, modes));
    }
    match c.format {
        ModesFormat::Json => {
            let list: Vec<serde_json::Value> =
                all.iter().map(|(s, modes)| serde_json::json!({ "suspension": s.label(), "modes": modes })).collect();
            println!("{:#}", serde_json::Value::Array(list));
        }
        ModesFormat::Md => {
            for (s, modes) in &all {
                println!("### {}\n", s.label());
                println!("| # | f_n (Hz) | ζ | kind | dominant | share | symmetry |");
                println!("|---:|---:|---:|---|---|---:|---|");
                for (k, m) in modes.iter().enumerate() {
                    println!(
                        "| {} | {:.3} | {:.3} | {} | {} | {:.2} | {} |",
                        k + 1,
                        m.frequency_hz,
                        m.damping_ratio,
                        if m.oscillatory { "oscillatory" } else { "first-order" },
                        m.dominant.name(),
                        m.share(m.dominant),
                        m.symmetry.name()
                    );
                }
                println!();
            }
        }
    }
    Ok(())
}
