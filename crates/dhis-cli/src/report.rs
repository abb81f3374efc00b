//! `dhis report` and `dhis check-claims`: thin wrappers over dhis-report.

use std::fs;

use anyhow::Context;
use dhis_report::{Results, check_claims as evaluate, claims_markdown, write_report};

use crate::Failure;
use crate::args::{CheckClaimsArgs, ReportConfig};

fn read_failure(e: dhis_report::ReportError) -> Failure {
    match e {
        dhis_report::ReportError::Draw { .. } | dhis_report::ReportError::Io { .. } => Failure::Run(e.into()),
        _ => Failure::Usage(e.into()),
    }
}

pub fn report(c: &ReportConfig) -> Result<(), Failure> {
    let results = Results::load(&c.results).map_err(read_failure)?;
    let files = write_report(&results, &c.out, &c.formats).map_err(read_failure)?;
    let held = files.claims.iter().filter(|c| c.holds).count();
    println!(
        "{} figures, {} and {} -> {} ({held} of {} paper claims hold)",
        files.figures.len(),
        files.markdown.file_name().unwrap_or_default().to_string_lossy(),
        files.html.file_name().unwrap_or_default().to_string_lossy(),
        c.out.display(),
        files.claims.len()
    );
    Ok(())
}

/// Prints the claims table; [`Failure::Verdict`] when any claim does not hold.
pub fn check_claims(c: &CheckClaimsArgs) -> Result<(), Failure> {
    let claims = evaluate(&Results::load(&c.results).map_err(read_failure)?).map_err(read_failure)?;
    let table = claims_markdown(&claims);
    print!("{table}");
    if let Some(out) = &c.out {
        fs::write(out, &table).with_context(|| out.display().to_string()).map_err(Failure::Run)?;
    }
    if claims.iter().all(|c| c.holds) { Ok(()) } else { Err(Failure::Verdict) }
}
