//! dhis-report: what a person reads, drawn from the folders `dhis reproduce` writes — the
//! counterparts of the paper's Figures 5–13 (plotters, SVG and PNG), a Markdown report and the
//! same as one self-contained HTML page, and the paper's qualitative claims as executable
//! checks. It reads result files and writes report files; it never runs the model, so a report
//! always describes exactly the data beside it.

pub mod claims;
pub mod figures;
pub mod labels;
pub mod report;
pub mod results;

use std::path::PathBuf;

use thiserror::Error;

pub use claims::{Claim, check_claims, claims_markdown, parse_claims_markdown};
pub use figures::{Figure, Format, paper_figures};
pub use report::{ReportFiles, write_report};
pub use results::Results;

/// Why a report or a claim check could not be made.
#[derive(Debug, Error)]
pub enum ReportError {
    /// File-system failure on `path`.
    #[error("{}: {source}", .path.display())]
    Io {
        /// File concerned.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A result file that cannot be read, or lacks a column.
    #[error(transparent)]
    File(#[from] dhis_study::FileError),
    /// A results file that does not match its study (incomplete, no metadata).
    #[error(transparent)]
    Incomplete(#[from] dhis_study::AnalysisError),
    /// A paper study whose results are not in the folder.
    #[error("{}: not found; `dhis reproduce --out {}` writes it", .path.display(), .dir.display())]
    MissingStudy {
        /// The file looked for.
        path: PathBuf,
        /// The results folder.
        dir: PathBuf,
    },
    /// A study folder without the rows a figure or claim needs.
    #[error("{}: no usable rows for {what}", .path.display())]
    NoData {
        /// File concerned.
        path: PathBuf,
        /// What was looked for.
        what: String,
    },
    /// plotters could not draw or save a figure.
    #[error("drawing {}: {message}", .path.display())]
    Draw {
        /// Figure file concerned.
        path: PathBuf,
        /// The backend's explanation.
        message: String,
    },
}
