//! Records the git commit dhis is built from (`DHIS_GIT_COMMIT`), for `dhis --version` and the
//! `dhis.commit` key of every result file. Outside a git checkout (a crates.io or sdist build)
//! the commit is unknown unless `DHIS_GIT_COMMIT` is set by the packager.

use std::path::Path;
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-env-changed=DHIS_GIT_COMMIT");
    if let Ok(commit) = std::env::var("DHIS_GIT_COMMIT") {
        println!("cargo:rustc-env=DHIS_GIT_COMMIT={commit}");
        return;
    }
    let manifest = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default();
    let git = Path::new(&manifest).join("../../.git");
    if git.is_dir() {
        // Rebuild when HEAD moves: HEAD itself, the branch it points at, and packed refs.
        println!("cargo:rerun-if-changed={}", git.join("HEAD").display());
        println!("cargo:rerun-if-changed={}", git.join("packed-refs").display());
        if let Ok(head) = std::fs::read_to_string(git.join("HEAD"))
            && let Some(r) = head.trim().strip_prefix("ref: ")
        {
            println!("cargo:rerun-if-changed={}", git.join(r).display());
        }
    }
    let commit = Command::new("git")
        .args(["rev-parse", "HEAD"])
        .current_dir(&manifest)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=DHIS_GIT_COMMIT={commit}");
}
