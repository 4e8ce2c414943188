//! Plots as SVG, with no plotting dependency: line charts with bands (transmissibility curves with the
//! population's P5–P95 band), histograms (metric distributions), and scatter charts coloured by a value
//! (a design-space map, a Pareto front). Axes are linear or logarithmic, with ticks at round numbers.

use std::fmt::Write;

/// Colours of successive series (colour-blind safe, Okabe–Ito).
pub const PALETTE: [&str; 7] = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"];

/// What a chart draws.
pub enum Layer {
    Line {
        points: Vec<(f64, f64)>,
        colour: String,
        label: String,
        dashed: bool,
    },
    /// A filled band between `lower` and `upper` over `x`.
    Band {
        x: Vec<f64>,
        lower: Vec<f64>,
        upper: Vec<f64>,
        colour: String,
        label: String,
    },
    /// Points, each coloured by its value on the range of `values` (blue low, red high), or in `colour`.
    Scatter {
        points: Vec<(f64, f64)>,
        values: Option<Vec<f64>>,
        colour: String,
        label: String,
    },
    /// Bars: (left edge, right edge, height).
    Bars {
        bins: Vec<(f64, f64, f64)>,
        colour: String,
        label: String,
    },
    /// Vertical interval whiskers: (x, low, high), such as bootstrap confidence intervals.
    Whiskers {
        intervals: Vec<(f64, f64, f64)>,
        colour: String,
        label: String,
    },
}

pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_log: bool,
    pub y_log: bool,
    pub layers: Vec<Layer>,
    /// Names of categories at x = 0, 1, … (a bar chart's inputs), drawn instead of numeric x ticks.
    pub x_categories: Vec<String>,
}

const W: f64 = 720.0;
const H: f64 = 440.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 190.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 60.0;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The data extent of a chart and how it maps onto the plot area (SVG pixels).
struct Frame {
    x: [f64; 2],
    y: [f64; 2],
    x_log: bool,
    y_log: bool,
}

impl Frame {
    fn unit(v: f64, [lo, hi]: [f64; 2], log: bool) -> f64 {
        if log { (v.ln() - lo.ln()) / (hi.ln() - lo.ln()) } else { (v - lo) / (hi - lo) }
    }

    fn px(&self, x: f64) -> f64 {
        LEFT + Self::unit(x, self.x, self.x_log) * (W - LEFT - RIGHT)
    }

    fn py(&self, y: f64) -> f64 {
        H - BOTTOM - Self::unit(y, self.y, self.y_log) * (H - TOP - BOTTOM)
    }

    /// Whether the point can be drawn (finite, and positive on a log axis).
    fn ok(&self, x: f64, y: f64) -> bool {
        x.is_finite() && y.is_finite() && (!self.x_log || x > 0.0) && (!self.y_log || y > 0.0)
    }

    /// Draws `layer`; returns its legend entry (text, colour, kind).
    fn draw(&self, layer: &Layer, s: &mut String) -> (String, String, &'static str) {
        match layer {
            Layer::Band { x, lower, upper, colour, label } => {
                let mut path = String::new();
                let edge = |ys: &[f64]| -> Vec<(f64, f64)> {
                    x.iter()
                        .zip(ys)
                        .filter(|(x, y)| self.ok(**x, **y))
                        .map(|(x, y)| (self.px(*x), self.py(*y)))
                        .collect()
                };
                let (fwd, back) = (edge(upper), edge(lower));
                for (i, (a, b)) in fwd.iter().chain(back.iter().rev()).enumerate() {
                    let _ = write!(path, "{}{a:.1},{b:.1} ", if i == 0 { "M" } else { "L" });
                }
                let _ = writeln!(s, r#"<path d="{path}Z" fill="{colour}" fill-opacity="0.25" stroke="none"/>"#);
                (label.clone(), colour.clone(), "band")
            }
            Layer::Line { points, colour, label, dashed } => {
                let pts: Vec<String> = points
                    .iter()
                    .filter(|(x, y)| self.ok(*x, *y))
                    .map(|(x, y)| format!("{:.1},{:.1}", self.px(*x), self.py(*y)))
                    .collect();
                let dash = if *dashed { r#" stroke-dasharray="5,4""# } else { "" };
                let _ = writeln!(
                    s,
                    r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="1.8"{dash}/>"#,
                    pts.join(" ")
                );
                (label.clone(), colour.clone(), "line")
            }
            Layer::Scatter { points, values, colour, label } => {
                self.scatter(points, values.as_deref(), colour, label, s)
            }
            Layer::Bars { bins, colour, label } => {
                for (a, b, h) in bins.iter().filter(|(a, b, h)| self.ok(*a, *h) && self.ok(*b, *h)) {
                    // From the baseline (0, or the axis' bottom above it) up, or down for a negative value.
                    let (xa, xb, yh, y0) = (self.px(*a), self.px(*b), self.py(*h), self.py(self.y[0].max(0.0)));
                    let _ = writeln!(
                        s,
                        r#"<rect x="{xa:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{colour}" fill-opacity="0.7" stroke="white"/>"#,
                        yh.min(y0),
                        (xb - xa).max(0.5),
                        (y0 - yh).abs()
                    );
                }
                (label.clone(), colour.clone(), "band")
            }
            Layer::Whiskers { intervals, colour, label } => {
                for (x, lo, hi) in intervals.iter().filter(|(x, lo, hi)| self.ok(*x, *lo) && self.ok(*x, *hi)) {
                    let (px, ya, yb) = (self.px(*x), self.py(*lo), self.py(*hi));
                    let _ = writeln!(
                        s,
                        r#"<path d="M{:.1},{ya:.1} L{:.1},{ya:.1} M{px:.1},{ya:.1} L{px:.1},{yb:.1} M{:.1},{yb:.1} L{:.1},{yb:.1}" stroke="{colour}" stroke-width="1.4" fill="none"/>"#,
                        px - 4.0,
                        px + 4.0,
                        px - 4.0,
                        px + 4.0
                    );
                }
                (label.clone(), colour.clone(), "line")
            }
        }
    }

    /// Dots, coloured by `values` on a blue-to-red scale where given.
    fn scatter(
        &self,
        points: &[(f64, f64)],
        values: Option<&[f64]>,
        colour: &str,
        label: &str,
        s: &mut String,
    ) -> (String, String, &'static str) {
        let (vlo, vhi) = values.map_or((0.0, 1.0), |v| {
            v.iter()
                .filter(|x| x.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)))
        });
        for (i, (x, y)) in points.iter().enumerate().filter(|(_, (x, y))| self.ok(*x, *y)) {
            let fill = match values {
                Some(v) => heat((v[i] - vlo) / (vhi - vlo).max(1e-300)),
                None => colour.to_string(),
            };
            let _ = writeln!(
                s,
                r#"<circle cx="{:.1}" cy="{:.1}" r="4" fill="{fill}" fill-opacity="0.85"/>"#,
                self.px(*x),
                self.py(*y)
            );
        }
        match values {
            Some(_) => {
                (format!("{label}: {} (blue) to {} (red)", self::label(vlo), self::label(vhi)), heat(1.0), "dot")
            }
            None => (label.to_string(), colour.to_string(), "dot"),
        }
    }
}

/// The legend, one entry per layer, right of the plot area.
fn write_legend(legend: &[(String, String, &str)], s: &mut String) {
    for (i, (text, colour, kind)) in legend.iter().enumerate() {
        let (x, y) = (W - RIGHT + 12.0, TOP + 14.0 + 18.0 * i as f64);
        match *kind {
            "line" => {
                let _ = writeln!(
                    s,
                    r#"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="{colour}" stroke-width="2"/>"#,
                    x + 18.0
                );
            }
            "dot" => {
                let _ = writeln!(s, r#"<circle cx="{}" cy="{y}" r="4" fill="{colour}"/>"#, x + 9.0);
            }
            _ => {
                let _ = writeln!(
                    s,
                    r#"<rect x="{x}" y="{}" width="18" height="10" fill="{colour}" fill-opacity="0.4"/>"#,
                    y - 5.0
                );
            }
        }
        let _ = writeln!(s, r#"<text x="{}" y="{}" font-size="11">{}</text>"#, x + 24.0, y + 4.0, escape(text));
    }
}

/// Round tick values covering `[lo, hi]`.
fn ticks(lo: f64, hi: f64, log: bool) -> Vec<f64> {
    if log {
        let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let mut out = Vec::new();
        for e in a..=b {
            for m in [1.0, 2.0, 5.0] {
                let v = m * 10f64.powi(e);
                if v >= lo * 0.999 && v <= hi * 1.001 {
                    out.push(v);
                }
            }
        }
        return out;
    }
    let span = (hi - lo).max(1e-300);
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * mag).find(|s| span / s <= 7.0).unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|i| i as f64 * step).collect()
}

fn label(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// A value on a blue–red scale, t in [0, 1].
fn heat(t: f64) -> String {
    let t = t.clamp(0.0, 1.0);
    let (r, g, b) = (40.0 + 200.0 * t, 90.0 + 60.0 * (1.0 - (2.0 * t - 1.0).abs()), 220.0 - 190.0 * t);
    format!("rgb({},{},{})", r as u8, g as u8, b as u8)
}

/// A population's curve over frequency: its members' values at each frequency (keys in mHz), drawn as
/// the P5–P95 band (where it has at least `band_from` members) and the P50 line.
pub struct PopulationCurve<'a> {
    pub by_mhz: &'a std::collections::BTreeMap<i64, Vec<f64>>,
    pub colour: &'a str,
    /// The band's legend entry (empty: none).
    pub band_label: String,
    pub line_label: String,
    pub dashed: bool,
    pub band_from: usize,
}

impl PopulationCurve<'_> {
    /// The most members at any frequency.
    pub fn members(&self) -> usize {
        self.by_mhz.values().map(Vec::len).max().unwrap_or(0)
    }
}

impl Chart {
    /// Adds a population's P5–P95 band and P50 line.
    pub fn push_population(&mut self, c: PopulationCurve) {
        use crate::math::sampling::percentile;
        let x: Vec<f64> = c.by_mhz.keys().map(|f| *f as f64 / 1000.0).collect();
        let p = |q: f64| c.by_mhz.values().map(|g| percentile(g, q)).collect::<Vec<f64>>();
        if c.members() >= c.band_from {
            self.layers.push(Layer::Band {
                x: x.clone(),
                lower: p(5.0),
                upper: p(95.0),
                colour: c.colour.into(),
                label: c.band_label,
            });
        }
        self.layers.push(Layer::Line {
            points: x.into_iter().zip(p(50.0)).collect(),
            colour: c.colour.into(),
            label: c.line_label,
            dashed: c.dashed,
        });
    }

    pub fn new(title: &str, x_label: &str, y_label: &str) -> Chart {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_log: false,
            y_log: false,
            layers: vec![],
            x_categories: vec![],
        }
    }

    fn extent(&self) -> ([f64; 2], [f64; 2]) {
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for layer in &self.layers {
            match layer {
                Layer::Line { points, .. } | Layer::Scatter { points, .. } => {
                    points.iter().for_each(|(x, y)| {
                        xs.push(*x);
                        ys.push(*y)
                    });
                }
                Layer::Band { x, lower, upper, .. } => {
                    xs.extend(x);
                    ys.extend(lower);
                    ys.extend(upper);
                }
                Layer::Bars { bins, .. } => {
                    for (a, b, h) in bins {
                        xs.extend([*a, *b]);
                        ys.extend([0.0, *h]);
                    }
                }
                Layer::Whiskers { intervals, .. } => {
                    for (x, lo, hi) in intervals {
                        xs.push(*x);
                        ys.extend([*lo, *hi]);
                    }
                }
            }
        }
        let usable = |v: &f64, log: bool| v.is_finite() && (!log || *v > 0.0);
        let range = |v: &[f64], log: bool| {
            let (lo, hi) = v
                .iter()
                .filter(|x| usable(x, log))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
            if !lo.is_finite() {
                return if log { [1.0, 10.0] } else { [0.0, 1.0] };
            }
            if hi <= lo {
                return if log {
                    [lo / 2.0, lo * 2.0]
                } else {
                    [lo - 0.5 * lo.abs().max(1.0), hi + 0.5 * hi.abs().max(1.0)]
                };
            }
            if log { [lo, hi] } else { [lo - 0.04 * (hi - lo), hi + 0.04 * (hi - lo)] }
        };
        (range(&xs, self.x_log), range(&ys, self.y_log))
    }

    /// The chart as an SVG document.
    pub fn to_svg(&self) -> String {
        let ([x0, x1], [y0, y1]) = self.extent();
        let frame = Frame { x: [x0, x1], y: [y0, y1], x_log: self.x_log, y_log: self.y_log };
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(s, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="22" font-size="15" text-anchor="middle">{}</text>"#,
            (W - RIGHT + LEFT) / 2.0,
            escape(&self.title)
        );
        self.axes(&frame, &mut s);
        let drawn: Vec<(String, String, &str)> = self.layers.iter().map(|layer| frame.draw(layer, &mut s)).collect();
        let legend: Vec<(String, String, &str)> = drawn.into_iter().filter(|(text, _, _)| !text.is_empty()).collect();
        write_legend(&legend, &mut s);
        s.push_str("</svg>\n");
        s
    }

    /// The plot area, the grid with its tick labels, and the axis labels.
    fn axes(&self, frame: &Frame, s: &mut String) {
        let (plot_w, plot_h) = (W - LEFT - RIGHT, H - TOP - BOTTOM);
        let _ = writeln!(
            s,
            r##"<rect x="{LEFT}" y="{TOP}" width="{plot_w}" height="{plot_h}" fill="none" stroke="#444"/>"##
        );
        if self.x_categories.is_empty() {
            for t in ticks(frame.x[0], frame.x[1], self.x_log) {
                let x = frame.px(t);
                let _ =
                    writeln!(s, r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{}" stroke="#ddd"/>"##, H - BOTTOM);
                let _ = writeln!(
                    s,
                    r#"<text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"#,
                    H - BOTTOM + 16.0,
                    label(t)
                );
            }
        }
        for (i, name) in self.x_categories.iter().enumerate() {
            let (x, y) = (frame.px(i as f64), H - BOTTOM + 10.0);
            let _ = writeln!(
                s,
                r#"<text x="{x:.1}" y="{y}" font-size="9" text-anchor="end" transform="rotate(-35 {x:.1} {y})">{}</text>"#,
                escape(name)
            );
        }
        for t in ticks(frame.y[0], frame.y[1], self.y_log) {
            let y = frame.py(t);
            let _ = writeln!(s, r##"<line x1="{LEFT}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#ddd"/>"##, W - RIGHT);
            let _ = writeln!(s, r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#, LEFT - 6.0, y + 4.0, label(t));
        }
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            LEFT + plot_w / 2.0,
            H - 18.0,
            escape(&self.x_label)
        );
        let _ = writeln!(
            s,
            r#"<text x="18" y="{0}" text-anchor="middle" transform="rotate(-90 18 {0})">{1}</text>"#,
            TOP + plot_h / 2.0,
            escape(&self.y_label)
        );
    }

    /// Writes the chart to `path` (through a temporary name).
    pub fn write(&self, path: &std::path::Path) -> anyhow::Result<()> {
        crate::output::atomic::write_atomically(path, self.to_svg().as_bytes())
    }
}

/// A histogram of `values` in `bins` equal bins: (left, right, count).
pub fn histogram(values: &[f64], bins: usize) -> Vec<(f64, f64, f64)> {
    histograms(&[values], bins).remove(0)
}

/// Histograms of several groups on one grid of `bins` equal bins over the range of them all, so that
/// their bars compare (each group binned on its own range would not): per group, (left, right, count).
pub fn histograms(groups: &[&[f64]], bins: usize) -> Vec<Vec<(f64, f64, f64)>> {
    let finite = || groups.iter().flat_map(|g| g.iter().copied()).filter(|x| x.is_finite());
    let (lo, hi) = finite().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if lo > hi || bins == 0 {
        return vec![vec![]; groups.len()];
    }
    let width = if hi > lo { (hi - lo) / bins as f64 } else { lo.abs().max(1.0) * 0.01 };
    groups
        .iter()
        .map(|g| {
            let mut counts = vec![0.0; bins];
            for x in g.iter().filter(|x| x.is_finite()) {
                counts[(((x - lo) / width) as usize).min(bins - 1)] += 1.0;
            }
            counts.iter().enumerate().map(|(i, c)| (lo + i as f64 * width, lo + (i + 1) as f64 * width, *c)).collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(ticks(0.0, 10.0, false), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(ticks(0.5, 20.0, true), vec![0.5, 1.0, 2.0, 5.0, 10.0, 20.0]);
    }

    #[test]
    fn a_histogram_counts_every_value_once() {
        let h = histogram(&[0.0, 0.1, 0.5, 0.9, 1.0, f64::NAN], 2);
        assert_eq!(h.iter().map(|b| b.2).sum::<f64>(), 5.0);
        assert_eq!(h[0], (0.0, 0.5, 2.0));
    }

    #[test]
    fn groups_share_one_grid() {
        let h = histograms(&[&[0.0, 1.0], &[3.0, 4.0]], 4);
        assert_eq!(
            h[0].iter().map(|b| (b.0, b.1)).collect::<Vec<_>>(),
            h[1].iter().map(|b| (b.0, b.1)).collect::<Vec<_>>()
        );
        assert_eq!(h[0].iter().map(|b| b.2).collect::<Vec<_>>(), [1.0, 1.0, 0.0, 0.0]);
        assert_eq!(h[1].iter().map(|b| b.2).collect::<Vec<_>>(), [0.0, 0.0, 0.0, 2.0]);
        assert_eq!(h[1][3], (3.0, 4.0, 2.0), "the top edge falls in the last bin");
    }

    #[test]
    fn the_svg_has_every_layer_and_escapes_text() {
        let mut c = Chart::new("a <b>", "f (Hz)", "gain");
        c.x_log = true;
        c.layers.push(Layer::Band {
            x: vec![1.0, 2.0],
            lower: vec![0.5, 0.6],
            upper: vec![1.5, 1.6],
            colour: PALETTE[0].into(),
            label: "P5–P95".into(),
        });
        c.layers.push(Layer::Line {
            points: vec![(1.0, 1.0), (2.0, 1.1)],
            colour: PALETTE[1].into(),
            label: "P50".into(),
            dashed: false,
        });
        let svg = c.to_svg();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("a &lt;b&gt;") && svg.contains("<path d=\"M") && svg.contains("<polyline"));
    }
}
