//! Sharding without a cluster: explicit shards, `--shard slurm` from the array variables
//! (stepped arrays, a task resubmitted alone, list arrays refused), studies known by content
//! rather than path, and `dhis status`. The live Slurm run is tests/slurm/check_cluster.sh.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common::scratch;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p
}

/// Runs dhis in `cwd` with `env` on top of an environment without any Slurm variable.
fn dhis_in(cwd: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dhis"));
    c.current_dir(cwd).args(args);
    for (k, _) in std::env::vars().filter(|(k, _)| k.starts_with("SLURM_")) {
        c.env_remove(k);
    }
    c.envs(env.iter().copied());
    c.output().unwrap()
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A four-chunk handling study (1024 points, S-I, short manoeuvre).
fn study(dir: &Path) -> PathBuf {
    write(
        dir,
        "four.toml",
        "name = \"four\"\nanalyses = [\"handling\"]\nsuspensions = [\"S-I\"]\n[baseline]\n\"manoeuvre.duration_s\" = 2.0\n\
         [design]\nkind = \"oat\"\n[[design.axis]]\nname = \"vehicle.m_s_kg\"\nfrom = 1000.0\nto = 1600.0\npoints = 1024\n",
    )
}

fn task(id: usize, min: usize, max: usize, step: usize, count: usize) -> Vec<(&'static str, String)> {
    vec![
        ("SLURM_ARRAY_JOB_ID", "77".to_string()),
        ("SLURM_ARRAY_TASK_ID", id.to_string()),
        ("SLURM_ARRAY_TASK_MIN", min.to_string()),
        ("SLURM_ARRAY_TASK_MAX", max.to_string()),
        ("SLURM_ARRAY_TASK_STEP", step.to_string()),
        ("SLURM_ARRAY_TASK_COUNT", count.to_string()),
    ]
}

fn run_task(dir: &Path, out: &str, env: &[(&'static str, String)]) -> Output {
    let env: Vec<(&str, &str)> = env.iter().map(|(k, v)| (*k, v.as_str())).collect();
    dhis_in(dir, &["run", "four.toml", "--out", out, "--quiet", "--shard", "slurm"], &env)
}

#[test]
fn slurm_array_tasks_share_one_folder_and_a_task_resubmitted_alone_finds_its_shard() {
    let dir = scratch("cluster_array");
    study(&dir);
    assert!(dhis_in(&dir, &["run", "four.toml", "--out", "full", "--quiet"], &[]).status.success());
    // A stepped array 0-6:2: tasks 0, 2 and 6 run; task 4 (shard 3) is lost.
    for id in [0, 2, 6] {
        let o = run_task(&dir, "shared", &task(id, 0, 6, 2, 4));
        assert!(o.status.success(), "task {id}: {}", err(&o));
    }
    let status = dhis_in(&dir, &["status", "shared"], &[]);
    let text = String::from_utf8_lossy(&status.stdout).into_owned();
    assert!(text.contains("3 of 4 chunks done"), "{text}");
    assert!(text.contains("shard 3/4 (array task 4): 1 chunks missing (2)"), "{text}");
    assert!(
        text.contains("--shard 3/4 --resume")
            && text.contains("sbatch --array=4")
            && text.contains("scontrol requeue 77_4"),
        "{text}"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&dhis_in(&dir, &["status", "--format", "json", "shared"], &[]).stdout).unwrap();
    assert_eq!(json["missing"], serde_json::json!([2]));
    assert_eq!(json["missing_by_shard"]["3"], serde_json::json!([2]));
    // Merging now is refused and says what is missing.
    let o = dhis_in(&dir, &["merge", "shared"], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(err(&o).contains("1 of 4 chunks are missing (first: chunk 2)"), "{}", err(&o));
    // `sbatch --array=4` alone: Slurm says MIN=MAX=4, COUNT=1; the folder remembers 0-6:2.
    let o = run_task(&dir, "shared", &task(4, 4, 4, 1, 1));
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("shard 3/4, 1 chunks"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(dhis_in(&dir, &["merge", "shared"], &[]).status.success());
    assert_eq!(fs::read(dir.join("full/runs.parquet")).unwrap(), fs::read(dir.join("shared/runs.parquet")).unwrap());
    // A task id foreign to the recorded array is refused.
    fs::remove_dir_all(dir.join("shared")).unwrap();
    assert!(run_task(&dir, "again", &task(0, 0, 6, 2, 4)).status.success());
    let o = run_task(&dir, "again", &task(5, 5, 5, 1, 1));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err(&o).contains("array task 5 is not one of the array this folder was started with (--array=0-6:2)"),
        "{}",
        err(&o)
    );
}

#[test]
fn sharding_is_explicit_and_list_arrays_are_refused() {
    let dir = scratch("cluster_explicit");
    study(&dir);
    // The Slurm variables alone never shard a run.
    let env = task(1, 0, 3, 1, 4);
    let env: Vec<(&str, &str)> = env.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let o = dhis_in(&dir, &["run", "four.toml", "--out", "plain", "--quiet"], &env);
    assert!(o.status.success(), "{}", err(&o));
    assert!(dir.join("plain/runs.parquet").exists() && !dir.join("plain/parts").exists());
    // --array=1,3,8: MIN 1, MAX 8, COUNT 3 is not a progression.
    let o = run_task(&dir, "list", &task(3, 1, 8, 1, 3));
    assert_eq!(o.status.code(), Some(2));
    assert!(err(&o).contains("the tasks are not MIN, MIN+STEP, ..., MAX (a list array?)"), "{}", err(&o));
    assert!(!dir.join("list").exists(), "nothing written");
    let o = dhis_in(&dir, &["run", "four.toml", "--shard", "slurm", "--out", "x"], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(err(&o).contains("SLURM_ARRAY_TASK_ID is not set"), "{}", err(&o));
    let o = dhis_in(&dir, &["run", "four.toml", "--shard", "5/4", "--out", "x"], &[]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_study_is_known_by_its_content_not_the_path_typed() {
    let dir = scratch("cluster_paths");
    study(&dir);
    fs::create_dir_all(dir.join("sub")).unwrap();
    assert!(dhis_in(&dir, &["run", "four.toml", "--out", "full", "--quiet"], &[]).status.success());
    // Shards from `./four.toml`, `four.toml`, an absolute path and a copy elsewhere.
    let copy = dir.join("sub/four-copy.toml");
    fs::copy(dir.join("four.toml"), &copy).unwrap();
    let abs = dir.join("four.toml");
    let paths = ["./four.toml", "four.toml", abs.to_str().unwrap(), copy.to_str().unwrap()];
    for (k, p) in paths.iter().enumerate() {
        let shard = format!("{}/4", k + 1);
        let o = dhis_in(&dir, &["run", p, "--out", "shared", "--quiet", "--shard", &shard], &[]);
        assert!(o.status.success(), "{p}: {}", err(&o));
    }
    let o = dhis_in(&dir.join("sub"), &["merge", "../shared"], &[]);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(fs::read(dir.join("full/runs.parquet")).unwrap(), fs::read(dir.join("shared/runs.parquet")).unwrap());
    // An interrupted unsharded run: status says to --resume.
    let o =
        dhis_in(&dir, &["run", "four.toml", "--out", "stopped", "--quiet"], &[("DHIS_TEST_STOP_AFTER_CHUNKS", "2")]);
    assert_eq!(o.status.code(), Some(130));
    let text = String::from_utf8_lossy(&dhis_in(&dir, &["status", "stopped"], &[]).stdout).into_owned();
    assert!(text.contains("2 of 4 chunks done") && text.contains("missing: chunks 2-3"), "{text}");
    assert!(text.contains("four.toml --out stopped --resume"), "{text}");
    // A changed study is another study: its shard is refused, not mixed in.
    fs::write(dir.join("four.toml"), fs::read_to_string(dir.join("four.toml")).unwrap().replace("1600.0", "1700.0"))
        .unwrap();
    let o = dhis_in(&dir, &["run", "four.toml", "--out", "stopped", "--quiet", "--resume"], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(err(&o).contains("holds parts of another study"), "{}", err(&o));
}
