//! dhis-study: everything around the model that touches files — study files and designs,
//! the parallel runner with its Parquet output, resume and shards, and the sensitivity
//! summaries.

pub mod gsa;
pub mod progress;
pub mod psd;
pub mod runner;
pub mod sensitivity;
pub mod study;
pub mod table;
pub mod timeseries;

pub use progress::{Progress, Silent};
pub use psd::psd_table;
pub use runner::{Analyzed, Manifest, RunError, RunOptions, Summary, analyze, assemble, read_manifest, run_study};
pub use study::{Analysis, Design, Study, StudyError, StudySource};

/// The paper's studies, built in so `dhis reproduce` needs no files: (name, TOML text).
pub const PAPER_STUDIES: [(&str, &str); 9] = [
    ("fig05", include_str!("../../../studies/fig05.toml")),
    ("fig06", include_str!("../../../studies/fig06.toml")),
    ("fig07", include_str!("../../../studies/fig07.toml")),
    ("fig08", include_str!("../../../studies/fig08.toml")),
    ("fig09", include_str!("../../../studies/fig09.toml")),
    ("fig10", include_str!("../../../studies/fig10.toml")),
    ("fig11", include_str!("../../../studies/fig11.toml")),
    ("fig12", include_str!("../../../studies/fig12.toml")),
    ("fig13", include_str!("../../../studies/fig13.toml")),
];
pub use table::{Table, TableError, write_parquet};
pub use timeseries::timeseries_table;

/// Model-spec sections this version of dhis implements, recorded in every output file.
pub const MODEL_SPEC_SECTIONS: &str = "1,2,3,4,5,6,7,8,9";

/// The dhis version, recorded in every output file.
pub const DHIS_VERSION: &str = env!("CARGO_PKG_VERSION");
