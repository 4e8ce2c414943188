//! The report's page: plain HTML with an inline style sheet and inline SVG charts, nothing fetched.

use super::Figure;
use super::designs::{COMFORT_METRIC, DesignRow};
use crate::study::RunTables;
use std::fmt::Write;

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}\
th{background:#eee}td.l,th.l{text-align:left}figure.chart{margin:1.5em 0}figure.chart svg{max-width:100%;height:auto}\
figcaption{font-size:90%;color:#555}div.wide{overflow-x:auto}div.charts{display:grid;grid-template-columns:repeat(auto-fill,minmax(520px,1fr));gap:0 1.5em}pre{background:#f6f6f6;padding:1em;overflow:auto;font-size:85%}";

pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The whole page.
pub fn page(
    run: &RunTables,
    summary: &serde_json::Value,
    designs: &[DesignRow],
    figures: &[Figure],
    sweep: &Option<String>,
) -> String {
    let m = &run.manifest;
    let name = m["sweep_name"].as_str().unwrap_or("run");
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><link rel=\"icon\" href=\"data:,\">\
         <title>ridesweep report: {}</title><style>{STYLE}</style></head><body>\n<h1>{}</h1>\n",
        escape(name),
        escape(name)
    );
    facts(&mut s, run);
    metrics_table(&mut s, summary);
    designs_table(&mut s, designs);
    let _ = writeln!(s, "<h2 id=\"charts\">Charts</h2><div class=\"charts\">");
    for f in figures {
        let _ = writeln!(
            s,
            "<figure class=\"chart\" id=\"{}\">{}<figcaption>{}</figcaption></figure>",
            escape(&f.id),
            f.svg,
            escape(&f.caption)
        );
    }
    s.push_str("</div>\n");
    inputs(&mut s, m, sweep);
    s.push_str("</body></html>\n");
    s
}

fn facts(s: &mut String, run: &RunTables) {
    let m = &run.manifest;
    let text = |k: &str| match &m[k] {
        serde_json::Value::String(v) => v.clone(),
        serde_json::Value::Null => "—".into(),
        v => v.to_string(),
    };
    let _ = writeln!(s, "<h2 id=\"run\">The run</h2><table>");
    for (label, key) in [
        ("ridesweep version", "ridesweep_version"),
        ("git revision", "git_revision"),
        ("variants in the sweep", "variants_in_sweep"),
        ("status counts", "status_counts"),
        ("backend", "backend"),
        ("precision", "precision"),
        ("integrator", "integrator"),
        ("time step (s)", "time_step_s"),
        ("recording rate (Hz)", "sample_rate_hz"),
        ("seed", "seed"),
        ("wall time (s)", "wall_s"),
    ] {
        let _ = writeln!(s, "<tr><th class=\"l\">{label}</th><td class=\"l\">{}</td></tr>", escape(&text(key)));
    }
    let _ = writeln!(
        s,
        "<tr><th class=\"l\">folder</th><td class=\"l\">{}</td></tr></table>",
        escape(&run.dir.display().to_string())
    );
}

/// summary.json's rows: each main metric's P5, P50, P95 and worst over the variants.
fn metrics_table(s: &mut String, summary: &serde_json::Value) {
    let _ = writeln!(
        s,
        "<h2 id=\"metrics\">Main metrics over the population</h2><table><tr><th class=\"l\">metric</th><th>n</th>\
         <th>P5</th><th>P50</th><th>P95</th><th>worst</th><th>worst variant</th><th>P50 female</th><th>P50 male</th></tr>"
    );
    let number = |v: &serde_json::Value| v.as_f64().map_or("—".to_string(), |x| format!("{x:.4}"));
    for row in summary.as_array().into_iter().flatten() {
        let _ = writeln!(
            s,
            "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(row["metric"].as_str().unwrap_or("")),
            row["count"],
            number(&row["p5"]),
            number(&row["p50"]),
            number(&row["p95"]),
            number(&row["worst"]),
            row["worst_variant"],
            number(&row["p50_female"]),
            number(&row["p50_male"]),
        );
    }
    s.push_str("</table>\n");
}

/// The most designs the table lists one by one; a larger design shows its best and worst halves of
/// this many by the P50 of the comfort metric.
const MAX_DESIGN_ROWS: usize = 20;

/// The designs the table shows: all, or the best and worst [`MAX_DESIGN_ROWS`]/2 by the P50.
fn shown(designs: &[DesignRow]) -> Vec<&DesignRow> {
    if designs.len() <= MAX_DESIGN_ROWS {
        return designs.iter().collect();
    }
    let mut by_p50: Vec<&DesignRow> = designs.iter().collect();
    by_p50.sort_by(|a, b| {
        let p50 = |d: &DesignRow| d.comfort_mps2.map_or(f64::INFINITY, |c| c[1]);
        p50(a).total_cmp(&p50(b))
    });
    let half = MAX_DESIGN_ROWS / 2;
    by_p50[..half].iter().chain(&by_p50[by_p50.len() - half..]).copied().collect()
}

/// Per design: the comfort reaction at P5, P50 and P95 and SEAT.
fn designs_table(s: &mut String, designs: &[DesignRow]) {
    let _ = writeln!(
        s,
        "<h2 id=\"designs\">Comfort and SEAT per seat design</h2><p>ISO 2631-1:1997 Annex C.2.3's likely comfort \
         reaction to the occupant-side vibration total value (<code>{COMFORT_METRIC}</code>, the pelvis's side of \
         the cushion) at P5, P50 and P95 of each design's population, and SEAT (the pelvis's a_w over the seat's), \
         the population median per axis.</p>"
    );
    let variables: Vec<&str> =
        designs.first().map_or(vec![], |d| d.variables.iter().map(|(n, _)| n.as_str()).collect());
    let axes: Vec<&str> = designs.first().map_or(vec![], |d| d.seat.iter().map(|(a, _)| a.as_str()).collect());
    let rows = shown(designs);
    if rows.len() < designs.len() {
        let _ = writeln!(
            s,
            "<p>The {} designs with the lowest and the {} with the highest P50, of {} (every design's row is in \
             <code>variants.parquet</code> and <code>metrics.parquet</code>; <code>ridesweep study design</code> \
             ranks them).</p>",
            rows.len() / 2,
            rows.len() / 2,
            designs.len()
        );
    }
    let _ = write!(
        s,
        "<div class=\"wide\"><table class=\"designs\" data-designs=\"{}\" data-shown=\"{}\"><tr><th>design</th>",
        designs.len(),
        rows.len()
    );
    for v in &variables {
        let _ = write!(s, "<th>{}</th>", escape(v));
    }
    s.push_str("<th>n</th><th>P5 (m/s²)</th><th class=\"l\">reaction</th><th>P50</th><th class=\"l\">reaction</th><th>P95</th><th class=\"l\">reaction</th>");
    for a in &axes {
        let _ = write!(s, "<th>SEAT {a}</th>");
    }
    s.push_str("</tr>\n");
    for d in rows {
        let _ = write!(s, "<tr><td>{}</td>", d.design_point);
        for (_, v) in &d.variables {
            let _ = write!(s, "<td>{v:.4}</td>");
        }
        let _ = write!(s, "<td>{}</td>", d.variants);
        for k in 0..3 {
            let value = d.comfort_mps2.map_or("—".to_string(), |c| format!("{:.3}", c[k]));
            let _ = write!(s, "<td>{value}</td><td class=\"l\">{}</td>", escape(&d.comfort_class[k]));
        }
        for (_, v) in &d.seat {
            let _ = write!(s, "<td>{:.1} %</td>", v * 100.0);
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table></div>\n");
}

/// The run's inputs (the resolved sweep where the run kept it) and its manifest.
fn inputs(s: &mut String, manifest: &serde_json::Value, sweep: &Option<String>) {
    let _ = writeln!(s, "<h2 id=\"inputs\">Inputs and manifest</h2>");
    if let Some(text) = sweep {
        let _ = writeln!(
            s,
            "<details open><summary>The sweep file as the run read it (sweep.toml)</summary><pre>{}</pre></details>",
            escape(text)
        );
    }
    let pretty = serde_json::to_string_pretty(manifest).unwrap_or_default();
    let _ = writeln!(s, "<details><summary>manifest.json</summary><pre>{}</pre></details>", escape(&pretty));
}
