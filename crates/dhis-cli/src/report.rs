//! `dhis report` and `dhis check-claims`: thin wrappers over dhis-report.

use std::fs;

use anyhow::{Context, Result};
use dhis_report::{Results, check_claims as evaluate, claims_markdown, write_report};

use crate::args::{CheckClaimsArgs, ReportConfig};

pub fn report(c: &ReportConfig) -> Result<()> {
    let results = Results::load(&c.results)?;
    let files = write_report(&results, &c.out, &c.formats)?;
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

/// Prints the claims table; `Ok(false)` when any claim does not hold.
pub fn check_claims(c: &CheckClaimsArgs) -> Result<bool> {
    let claims = evaluate(&Results::load(&c.results)?)?;
    let table = claims_markdown(&claims);
    print!("{table}");
    if let Some(out) = &c.out {
        fs::write(out, &table).with_context(|| out.display().to_string())?;
    }
    Ok(claims.iter().all(|c| c.holds))
}
