//! Shards on a scheduler: `--shard auto` (or no `--shard` inside a Slurm job array) takes shard I of N
//! from the array's environment, and `ridesweep shards OUT` tells each shard's state and the `sbatch
//! --array=` line that reruns exactly the shards that are not done.
//!
//! Slurm sets `SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_MIN`, `SLURM_ARRAY_TASK_MAX`,
//! `SLURM_ARRAY_TASK_STEP` and `SLURM_ARRAY_TASK_COUNT` in every task of an array (sbatch(1), "OUTPUT
//! ENVIRONMENT VARIABLES"); a task's shard is its place in the array: (ID − MIN)/STEP + 1 of COUNT.

use super::job::Shard;
use std::path::Path;

/// The shard a command line asks for: `I/N`, `auto` (from the Slurm job array, which must be set), or
/// nothing (the array's shard inside a job array of more than one task, else the whole sweep).
pub fn resolve(arg: Option<&str>, env: &dyn Fn(&str) -> Option<String>) -> Result<Option<Shard>, String> {
    match arg {
        Some("auto") => from_slurm(env)?.map(Some).ok_or_else(|| {
            "--shard auto: SLURM_ARRAY_TASK_ID is not set (this is not a task of a Slurm job array); give --shard I/N"
                .to_string()
        }),
        Some(text) => text.parse().map(Some),
        None => Ok(from_slurm(env)?.filter(|s| s.count > 1)),
    }
}

/// This task's shard from the Slurm job array's variables, or `None` outside an array.
pub fn from_slurm(env: &dyn Fn(&str) -> Option<String>) -> Result<Option<Shard>, String> {
    let Some(id) = env("SLURM_ARRAY_TASK_ID") else { return Ok(None) };
    let number = |name: &str, default: Option<usize>| -> Result<usize, String> {
        match env(name) {
            Some(v) => v.trim().parse().map_err(|_| format!("{name} = \"{v}\" is not a whole number")),
            None => default.ok_or_else(|| format!("SLURM_ARRAY_TASK_ID is set but {name} is not")),
        }
    };
    let id: usize = id.trim().parse().map_err(|_| format!("SLURM_ARRAY_TASK_ID = \"{id}\" is not a whole number"))?;
    let min = number("SLURM_ARRAY_TASK_MIN", None)?;
    let max = number("SLURM_ARRAY_TASK_MAX", None)?;
    let step = number("SLURM_ARRAY_TASK_STEP", Some(1))?.max(1);
    let count = number("SLURM_ARRAY_TASK_COUNT", Some((max.saturating_sub(min)) / step + 1))?;
    if id < min || id > max || !(id - min).is_multiple_of(step) {
        return Err(format!("SLURM_ARRAY_TASK_ID = {id} is not a task of the array {min}-{max}:{step}"));
    }
    let index = (id - min) / step + 1;
    if index > count {
        return Err(format!("SLURM_ARRAY_TASK_ID = {id} is task {index} of an array of {count}"));
    }
    Ok(Some(Shard { index, count }))
}

/// Where one shard of a sharded run stands.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ShardState {
    /// Its manifest is written: every output is there.
    Done,
    /// Started: this many batches finished, no manifest yet.
    Partial { batches: usize },
    /// No folder.
    Missing,
}

impl std::fmt::Display for ShardState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ShardState::Done => write!(f, "done"),
            ShardState::Partial { batches } => write!(f, "partial: {batches} batch(es) finished"),
            ShardState::Missing => write!(f, "missing"),
        }
    }
}

/// The state of shards 1 … N of the run in `out` (N from its `shard-I-of-N` folders).
pub fn states(out: &Path) -> Result<(usize, Vec<ShardState>), String> {
    let entries = std::fs::read_dir(out).map_err(|e| format!("{}: cannot read: {e}", out.display()))?;
    let mut counts = std::collections::BTreeSet::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        if let Some((_, n)) = name.strip_prefix("shard-").and_then(|r| r.split_once("-of-"))
            && let Ok(n) = n.parse::<usize>()
        {
            counts.insert(n);
        }
    }
    let count = match counts.len() {
        1 => *counts.iter().next().expect("one"),
        0 => return Err(format!("{}: no shard-I-of-N folders: not a sharded run", out.display())),
        _ => {
            let n: Vec<String> = counts.iter().map(|n| n.to_string()).collect();
            return Err(format!(
                "{}: shards of {} different counts (N = {}); give each its own output folder",
                out.display(),
                n.len(),
                n.join(", ")
            ));
        }
    };
    let state = |index: usize| {
        let dir = out.join(Shard { index, count }.folder());
        if dir.join("manifest.json").exists() {
            ShardState::Done
        } else if dir.exists() {
            let done = std::fs::read_dir(dir.join(".parts"))
                .map_or(0, |d| d.flatten().filter(|e| e.file_name().to_string_lossy().ends_with(".done")).count());
            ShardState::Partial { batches: done }
        } else {
            ShardState::Missing
        }
    };
    Ok((count, (1..=count).map(state).collect()))
}

/// Slurm's `--array` list of `indices` (ascending): runs of consecutive ones as ranges, `2,5-7`.
pub fn array_list(indices: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let start = indices[i];
        while i + 1 < indices.len() && indices[i + 1] == indices[i] + 1 {
            i += 1;
        }
        parts.push(if indices[i] == start { start.to_string() } else { format!("{start}-{}", indices[i]) });
        i += 1;
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> + use<> {
        let vars: Vec<(String, String)> = vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        move |name| vars.iter().find(|(k, _)| k == name).map(|(_, v)| v.clone())
    }

    #[test]
    fn a_task_of_a_job_array_is_its_shard() {
        let array = [("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_MAX", "16"), ("SLURM_ARRAY_TASK_COUNT", "16")];
        let task = |id: &'static str| {
            let mut v = array.to_vec();
            v.push(("SLURM_ARRAY_TASK_ID", id));
            env(&v)
        };
        assert_eq!(resolve(Some("auto"), &task("3")).unwrap(), Some(Shard { index: 3, count: 16 }));
        assert_eq!(resolve(None, &task("16")).unwrap(), Some(Shard { index: 16, count: 16 }));
        // sbatch --array=0-30:10 runs tasks 0, 10, 20, 30: the third is shard 3 of 4.
        let stepped = env(&[
            ("SLURM_ARRAY_TASK_ID", "20"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "30"),
            ("SLURM_ARRAY_TASK_STEP", "10"),
        ]);
        assert_eq!(from_slurm(&stepped).unwrap(), Some(Shard { index: 3, count: 4 }));
        assert!(resolve(Some("auto"), &env(&[])).unwrap_err().contains("not a task of a Slurm job array"));
        assert_eq!(resolve(None, &env(&[])).unwrap(), None);
        assert_eq!(resolve(Some("2/5"), &env(&[])).unwrap(), Some(Shard { index: 2, count: 5 }));
        let odd = env(&[("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_MAX", "2")]);
        assert!(from_slurm(&odd).unwrap_err().contains("\"x\" is not a whole number"));
    }

    #[test]
    fn array_lists_join_consecutive_tasks() {
        assert_eq!(array_list(&[2, 5, 6, 7, 9]), "2,5-7,9");
        assert_eq!(array_list(&[1]), "1");
        assert_eq!(array_list(&[]), "");
    }

    #[test]
    fn shard_states_from_the_folders() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("shard-1-of-3")).unwrap();
        std::fs::write(dir.path().join("shard-1-of-3/manifest.json"), "{}").unwrap();
        std::fs::create_dir_all(dir.path().join("shard-2-of-3/.parts")).unwrap();
        std::fs::write(dir.path().join("shard-2-of-3/.parts/batch-000000.done"), "").unwrap();
        let (count, found) = states(dir.path()).unwrap();
        assert_eq!(count, 3);
        assert_eq!(found, vec![ShardState::Done, ShardState::Partial { batches: 1 }, ShardState::Missing]);
        std::fs::create_dir_all(dir.path().join("shard-1-of-4")).unwrap();
        assert!(states(dir.path()).unwrap_err().contains("N = 3, 4"));
    }
}
