//! dhis-report: what a person reads, drawn from result folders — for a `dhis reproduce`
//! folder the counterparts of the paper's Figures 5–13 and the paper's qualitative claims as
//! executable checks, for any single study folder figures and tables by design kind — as
//! figures (plotters, SVG and PNG at journal column widths), a Markdown report and the same as
//! one self-contained HTML page. It reads result files and writes report files; it never runs
//! the model, so a report always describes exactly the data beside it.

pub mod claims;
pub mod figures;
pub mod labels;
pub mod report;
pub mod results;
pub mod study;
pub mod text;

use std::path::PathBuf;

use thiserror::Error;

pub use claims::{Claim, check_claims, claims_markdown, parse_claims_markdown};
pub use figures::{Figure, Format, Width, paper_figures};
pub use report::{FolderKind, ReportFiles, folder_kind, write_folder_report, write_report};
pub use results::{Results, StudyFolder};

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
    /// A folder or file that is not the results of a dhis study.
    #[error("{}: {why}", .path.display())]
    NotAStudy {
        /// Folder or file concerned.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A report asked for with no figure format.
    #[error("a report needs at least one figure format (svg, png)")]
    NoFormat,
    /// plotters could not draw or save a figure.
    #[error("drawing {}: {message}", .path.display())]
    Draw {
        /// Figure file concerned.
        path: PathBuf,
        /// The backend's explanation.
        message: String,
    },
}
