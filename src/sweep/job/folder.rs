//! Whether an output folder holds a run, and clearing one (`ridesweep run --force`): a run never
//! writes over another run's tables unasked, nor leaves that run's files beside its own.

use std::path::Path;

/// What in `dir` belongs to an earlier run (`None`: nothing; a folder that does not exist holds none).
pub fn earlier_run(dir: &Path) -> Option<String> {
    let marks = [
        ("manifest.json", "a finished run (manifest.json)"),
        (".parts", "an interrupted run (.parts/)"),
        ("variants.parquet", "a run's tables (variants.parquet)"),
    ];
    if let Some((_, what)) = marks.iter().find(|(name, _)| dir.join(name).exists()) {
        return Some(what.to_string());
    }
    let shards = std::fs::read_dir(dir).ok()?.flatten().find(|e| {
        let name = e.file_name().to_string_lossy().to_string();
        name.starts_with("shard-") && name.contains("-of-") && e.path().is_dir()
    })?;
    Some(format!("a sharded run's shards ({}/)", shards.file_name().to_string_lossy()))
}

/// Removes `dir` and everything in it, then makes it again, empty.
pub fn clear_run(dir: &Path) -> anyhow::Result<()> {
    std::fs::remove_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("{}: cannot clear the earlier run: {e}", dir.display()))?;
    std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: cannot create the output folder: {e}", dir.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_folder_is_recognised_and_cleared() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        assert_eq!(earlier_run(&out), None);
        std::fs::create_dir_all(out.join("shard-2-of-3")).unwrap();
        assert_eq!(earlier_run(&out).as_deref(), Some("a sharded run's shards (shard-2-of-3/)"));
        std::fs::write(out.join("manifest.json"), "{}").unwrap();
        std::fs::write(out.join("notes.txt"), "x").unwrap();
        assert_eq!(earlier_run(&out).as_deref(), Some("a finished run (manifest.json)"));
        clear_run(&out).unwrap();
        assert_eq!(earlier_run(&out), None);
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
    }
}
