//! `ridesweep report OUT`: one self-contained HTML file (no script, no network, every chart an inline
//! SVG) that a seat engineer can hand on, from a finished run and the studies made of it: the run's
//! facts, the main metrics' population statistics, per seat design the ISO 2631-1 comfort reaction at
//! P5, P50 and P95 of the occupant-side vibration total value and SEAT, the head's transmissibility
//! bands beside ISO 5982:2001's where the run poses its condition, every chart of the run and of its
//! studies (design-space maps, sensitivity bars, comfort shares), and the run's inputs and manifest.

mod bands;
mod designs;
mod html;

use crate::study::RunTables;
use std::path::{Path, PathBuf};

/// One chart of the report: its id (`<folder>__<file stem>` of the SVG it came from, or `bands__…`
/// for the report's own), its caption and its SVG.
pub struct Figure {
    pub id: String,
    pub caption: String,
    pub svg: String,
}

/// What `report` wrote.
pub struct Written {
    pub path: PathBuf,
    pub figures: Vec<String>,
}

/// Writes the report of the run in `out_dir` to `file` (default `OUT/report.html`).
pub fn write_report(out_dir: &Path, file: Option<&Path>, log: &mut dyn FnMut(&str)) -> anyhow::Result<Written> {
    let run = RunTables::open(out_dir, false, log)?;
    let summary = read_json(&out_dir.join("summary.json"))?;
    let mut figures = bands::figures(&run)?;
    figures.extend(run_figures(out_dir)?);
    figures.sort_by_key(|f| rank(&f.id));
    let designs = designs::design_rows(&run)?;
    let page = html::page(&run, &summary, &designs, &figures, &sweep_text(out_dir));
    let path = file.map_or_else(|| out_dir.join("report.html"), Path::to_path_buf);
    crate::output::atomic::write_atomically(&path, page.as_bytes())?;
    Ok(Written { path, figures: figures.into_iter().map(|f| f.id).collect() })
}

/// Where a chart goes in the page: the responses first, then the designs (the run's map and the
/// design study), the sensitivity, the comfort shares, and the metrics' distributions last.
fn rank(id: &str) -> usize {
    if id.contains("__distribution_") {
        return 5;
    }
    ["transmissibility", "bands__", "design", "study_sensitivity", "study_comfort"]
        .iter()
        .position(|p| id.contains(p))
        .unwrap_or(5)
}

fn read_json(path: &Path) -> anyhow::Result<serde_json::Value> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        anyhow::anyhow!("{}: {e}; a report reads a finished `ridesweep run`'s output folder", path.display())
    })?;
    serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: not valid JSON: {e}", path.display()))
}

/// The sweep file as the run read it (`OUT/sweep.toml`), where the run kept it.
fn sweep_text(out_dir: &Path) -> Option<String> {
    std::fs::read_to_string(out_dir.join(crate::sweep::job::SWEEP_COPY)).ok()
}

/// Every SVG chart of the run (`OUT/plots/`) and of its studies (`OUT/study_*/`), in name order.
fn run_figures(out_dir: &Path) -> anyhow::Result<Vec<Figure>> {
    let mut folders = vec![out_dir.join("plots")];
    let mut studies: Vec<PathBuf> = std::fs::read_dir(out_dir)
        .map_err(|e| anyhow::anyhow!("{}: {e}", out_dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir() && p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("study_")))
        .collect();
    studies.sort();
    folders.extend(studies);
    let mut figures = Vec::new();
    for folder in folders.iter().filter(|f| f.is_dir()) {
        let mut svgs: Vec<PathBuf> = std::fs::read_dir(folder)
            .map_err(|e| anyhow::anyhow!("{}: {e}", folder.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "svg"))
            .collect();
        svgs.sort();
        let section = folder.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned());
        for svg in svgs {
            let text =
                std::fs::read_to_string(&svg).map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", svg.display()))?;
            let stem = svg.file_stem().map_or(String::new(), |s| s.to_string_lossy().into_owned());
            figures.push(Figure {
                id: format!("{section}__{stem}"),
                caption: format!("{section}/{stem}.svg"),
                svg: text,
            });
        }
    }
    Ok(figures)
}
