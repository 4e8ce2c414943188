//! The README's tour works as written: its shell blocks ("A comfort study of your own seat", "Your lab
//! data against the model") run in a fresh folder beside the repository's data, with the built
//! `ridesweep` on the PATH, and leave the files they promise. The line that takes minutes (the
//! diagnosis itself) is marked in the README and left out; `python/tests/test_readme.py` runs the Python
//! block on the study's results.

mod common;
use std::path::Path;

/// The first ```sh block after the heading `heading`.
fn block(readme: &str, heading: &str) -> String {
    let at = readme.find(heading).unwrap_or_else(|| panic!("README has no section {heading:?}"));
    let rest = &readme[at..];
    let start = rest.find("```sh\n").unwrap_or_else(|| panic!("{heading}: no ```sh block")) + "```sh\n".len();
    let len = rest[start..].find("```\n").unwrap();
    rest[start..start + len].to_string()
}

/// Runs `script` with `sh -e` in `dir`; panics with its output if it fails.
fn run(dir: &Path, script: &str) {
    let bin = Path::new(env!("CARGO_BIN_EXE_ridesweep")).parent().unwrap().to_path_buf();
    let path =
        std::env::join_paths(std::iter::once(bin).chain(std::env::split_paths(&std::env::var_os("PATH").unwrap())))
            .unwrap();
    let out = std::process::Command::new("sh")
        .args(["-e", "-c", script])
        .current_dir(dir)
        .env("PATH", path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the README's block failed:\n{script}\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_readme_tour_runs_as_written() {
    let root = common::repo_root();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for folder in ["sweeps", "populations", "references", "data"] {
        std::os::unix::fs::symlink(root.join(folder), dir.path().join(folder)).unwrap();
    }
    let study = block(&readme, "### A comfort study of your own seat");
    run(dir.path(), &study);
    let out = dir.path().join("out/my_seat");
    for file in ["manifest.json", "sweep.toml", "report.html", "study_comfort/comfort_classes.parquet"] {
        assert!(out.join(file).exists(), "{file} after the comfort study");
    }
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(page.contains("data-designs=\"2\""), "the two cushions in the report");
    let lab = block(&readme, "### Your lab data against the model");
    const SLOW: &str = "# minutes: the tests stop before this line";
    assert_eq!(lab.matches(SLOW).count(), 1, "the diagnosis line is marked");
    let quick: String = lab.lines().filter(|l| !l.contains(SLOW)).map(|l| format!("{l}\n")).collect();
    assert!(lab.lines().any(|l| l.contains(SLOW) && l.starts_with("ridesweep diagnose my_diagnosis.toml")));
    run(dir.path(), &quick);
    assert!(out.join("compare/compare.parquet").exists());
    let diagnosis = std::fs::read_to_string(dir.path().join("my_diagnosis.toml")).unwrap();
    assert!(diagnosis.contains("[diagnosis]") && diagnosis.contains("[[conditions]]"), "{diagnosis}");
}
