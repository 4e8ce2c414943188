//! Past one machine (issue 21): a sharded run merged, or studied without merging, gives the unsharded
//! run's tables and studies; a single shard is studied only when asked; a changed input file (the
//! population file here) is refused by name by `--resume` and by `merge`.

mod common;

use common::ReplaceOnce;
use polars::prelude::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn ridesweep(args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_ridesweep"));
    command.arg("--quiet").args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    for (k, v) in env {
        command.env(k, v);
    }
    command.output().unwrap()
}

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn refused(o: &std::process::Output) -> String {
    assert!(!o.status.success(), "expected a refusal; stdout {}", String::from_utf8_lossy(&o.stdout));
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn read(path: &Path) -> DataFrame {
    ridesweep::output::parquet::read_parquet(path).unwrap()
}

fn assert_same_table(a: &Path, b: &Path) {
    let (x, y) = (read(a), read(b));
    assert_eq!(x.height(), y.height(), "{}: rows", b.display());
    assert_eq!(x.get_column_names(), y.get_column_names(), "{}: columns", b.display());
    for name in x.get_column_names() {
        assert!(x.column(name).unwrap().equals_missing(y.column(name).unwrap()), "{}: {name} differs", b.display());
    }
}

/// Every Parquet table and JSON/CSV/Markdown file a study wrote into `a` is the same in `b`.
fn assert_same_study(a: &Path, b: &Path) -> usize {
    let mut compared = 0;
    for entry in std::fs::read_dir(a).unwrap() {
        let path = entry.unwrap().path();
        let other = b.join(path.file_name().unwrap());
        match path.extension().and_then(|e| e.to_str()) {
            Some("parquet") => assert_same_table(&path, &other),
            Some("json" | "csv" | "md" | "txt") => {
                assert_eq!(
                    std::fs::read_to_string(&path).unwrap(),
                    std::fs::read_to_string(&other).unwrap(),
                    "{other:?}"
                )
            }
            _ => continue,
        }
        compared += 1;
    }
    compared
}

/// A Morris design over two seat variables (6 seats) for the subjects of a population file: 12 variants
/// of 4 s, one per batch.
fn sweep_with_population(dir: &Path) -> PathBuf {
    std::fs::write(
        dir.join("pop.toml"),
        "schema_version = 1\nname = \"two\"\npercentiles = [\"ansur_F05\", \"ansur_M95\"]\n",
    )
    .unwrap();
    let design = r#"
[seat.design]
kind = "morris"
trajectories = 2
levels = 4
seed = 3

[seat.design.variables]
buttock_stiffness_n_per_m = { min = 20000.0, max = 80000.0, scale = "log" }
backrest_angle_deg = { min = 6.0, max = 20.0 }
"#;
    let text =
        common::short_sweep("", design, "batch_variants = 1").replace_once("subjects = []", "file = \"pop.toml\"");
    let sweep = dir.join("s.toml");
    std::fs::write(&sweep, text).unwrap();
    sweep
}

#[test]
fn merged_and_sharded_runs_equal_the_unsharded_run_and_changed_inputs_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = sweep_with_population(dir.path());
    let sweep = sweep.to_str().unwrap();
    let (whole, sharded) = (dir.path().join("whole"), dir.path().join("sharded"));
    let (whole_s, sharded_s) = (whole.to_str().unwrap(), sharded.to_str().unwrap());
    ok(&ridesweep(&["run", sweep, "--out", whole_s, "--backend", "cpu"], &[]));
    for i in 1..=3 {
        ok(&ridesweep(&["run", sweep, "--out", sharded_s, "--backend", "cpu", "--shard", &format!("{i}/3")], &[]));
    }

    // Studies read the sharded run directly and give the unsharded run's results.
    for study in ["comfort", "sensitivity"] {
        ok(&ridesweep(&["study", study, whole_s], &[]));
        ok(&ridesweep(&["study", study, sharded_s], &[]));
        let (a, b) = (whole.join(format!("study_{study}")), sharded.join(format!("study_{study}")));
        assert!(assert_same_study(&a, &b) >= 1, "{study}: nothing compared");
    }
    // One shard alone is a slice of the population: refused unless asked for.
    let shard = sharded.join("shard-2-of-3");
    let why = refused(&ridesweep(&["study", "comfort", shard.to_str().unwrap()], &[]));
    assert!(why.contains("this is shard 2/3 of a sharded run") && why.contains("--allow-partial"), "{why}");
    ok(&ridesweep(&["study", "comfort", shard.to_str().unwrap(), "--allow-partial"], &[]));

    // The merge gives the unsharded tables row for row, its summary, and a manifest of the shards.
    let stdout = ok(&ridesweep(&["merge", sharded_s], &[]));
    assert!(stdout.contains("merged 3 shard(s): 12 variant(s)"), "{stdout}");
    for table in ["variants", "metrics", "effort", "spectra"] {
        assert_same_table(&whole.join(format!("{table}.parquet")), &sharded.join(format!("{table}.parquet")));
    }
    let summary = |d: &Path| std::fs::read_to_string(d.join("summary.json")).unwrap();
    assert_eq!(summary(&whole), summary(&sharded));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sharded.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["shards"].as_array().unwrap().len(), 3);
    assert_eq!(manifest["status_counts"]["ok"], 12);
    assert!(manifest["shard"].is_null());
    let roles: Vec<&str> =
        manifest["inputs"]["files"].as_array().unwrap().iter().map(|f| f["role"].as_str().unwrap()).collect();
    assert_eq!(roles, ["sweep", "population.file"]);
    // The merged run studies like the unsharded one.
    ok(&ridesweep(&["study", "comfort", sharded_s], &[]));
    assert!(assert_same_study(&whole.join("study_comfort"), &sharded.join("study_comfort")) >= 1);

    // The population file changes: a resumed shard and the merge refuse, naming it.
    let killed = ridesweep(
        &["run", sweep, "--out", sharded_s, "--backend", "cpu", "--shard", "2/3", "--force"],
        &[("RIDESWEEP_ABORT_AFTER_BATCHES", "1")],
    );
    assert!(!killed.status.success());
    // Resumed from another working folder, through relative paths: the same files, so it resumes.
    let o = Command::new(env!("CARGO_BIN_EXE_ridesweep"))
        .args(["run", "s.toml", "--out", "sharded", "--backend", "cpu", "--shard", "2/3", "--resume"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && stderr.contains("resuming: 1 variant(s) already done"), "{stderr}");
    let killed = ridesweep(
        &["run", sweep, "--out", sharded_s, "--backend", "cpu", "--shard", "2/3", "--force"],
        &[("RIDESWEEP_ABORT_AFTER_BATCHES", "1")],
    );
    assert!(!killed.status.success());
    let pop = dir.path().join("pop.toml");
    std::fs::write(&pop, std::fs::read_to_string(&pop).unwrap().replace("M95", "M50")).unwrap();
    let why =
        refused(&ridesweep(&["run", sweep, "--out", sharded_s, "--backend", "cpu", "--shard", "2/3", "--resume"], &[]));
    assert!(why.contains("pop.toml (population.file) changed since the interrupted run"), "{why}");
    ok(&ridesweep(&["run", sweep, "--out", sharded_s, "--backend", "cpu", "--shard", "2/3", "--force"], &[]));
    let why = refused(&ridesweep(&["merge", sharded_s], &[]));
    assert!(why.contains("shard-2-of-3") && why.contains("pop.toml (population.file) changed"), "{why}");
    // The merged tables are older than shard 2 now: a study refuses them.
    let why = refused(&ridesweep(&["study", "comfort", sharded_s], &[]));
    assert!(why.contains("shard 2 of 3 was run again after the merge"), "{why}");
    // A finished shard resumed with other inputs is refused too.
    let why =
        refused(&ridesweep(&["run", sweep, "--out", sharded_s, "--backend", "cpu", "--shard", "1/3", "--resume"], &[]));
    assert!(why.contains("pop.toml (population.file) changed since the finished run"), "{why}");

    // A missing shard: the merge says which and how to run it.
    std::fs::remove_dir_all(sharded.join("shard-3-of-3")).unwrap();
    let why = refused(&ridesweep(&["merge", sharded_s], &[]));
    assert!(why.contains("shard(s) 3 (missing) of 3 not done") && why.contains("sbatch --array=3"), "{why}");
}
