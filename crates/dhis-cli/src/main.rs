//! `dhis`: parameter sweeps and sensitivity studies of cars with hydraulically interconnected
//! suspensions. `main` only parses, validates into a typed config and dispatches.

mod args;
mod report;
mod ride;
mod simulate;
mod study;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = args::Cli::parse();
    let result = match cli.command {
        args::Command::Simulate(a) => {
            args::simulate_config(a).map_err(Failure::Usage).and_then(|c| simulate::run(&c).map_err(Failure::Run))
        }
        args::Command::Ride(a) => {
            args::ride_config(a).map_err(Failure::Usage).and_then(|c| ride::run(&c).map_err(Failure::Run))
        }
        args::Command::Weighting(a) => {
            args::weighting_config(a).map_err(Failure::Usage).map(|c| ride::print_weighting(&c))
        }
        args::Command::Run(a) => args::run_config(a).map_err(Failure::Usage).and_then(|c| study::run(&c)),
        args::Command::Reproduce(a) => {
            args::reproduce_config(a).map_err(Failure::Usage).and_then(|c| study::reproduce(&c).map_err(Failure::Run))
        }
        args::Command::Merge(a) => study::merge(&a.dirs, a.out.as_deref()).map_err(Failure::Run),
        args::Command::Analyze(a) => study::analyze(&a.dir).map_err(Failure::Run),
        args::Command::Report(a) => {
            args::report_config(a).map_err(Failure::Usage).and_then(|c| report::report(&c).map_err(Failure::Run))
        }
        args::Command::CheckClaims(a) => match args::check_claims_config(a).and_then(|c| report::check_claims(&c)) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::from(1),
            Err(e) => Err(Failure::Usage(e)),
        },
        args::Command::Params => {
            args::print_params();
            Ok(())
        }
        args::Command::Schema(a) => {
            match a.format {
                args::SchemaFormat::Md => print!("{}", dhis_study::schema::markdown()),
                args::SchemaFormat::Json => println!("{:#}", dhis_study::schema::json()),
            }
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Usage(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
        Err(Failure::Run(e)) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
        Err(Failure::Interrupted(e)) => {
            eprintln!("{e:#}");
            ExitCode::from(130)
        }
    }
}

/// Bad input (exit 2), a failure while working (exit 1) or a stop on request (exit 130).
pub(crate) enum Failure {
    Usage(anyhow::Error),
    Run(anyhow::Error),
    Interrupted(anyhow::Error),
}
