//! Figures: ensemble mean ± SD across subjects over the normalised cycle, exo vs
//! no exo, as self-contained SVG (no fonts to embed, no system libraries;
//! deterministic text).
//!
//! A subject's curve per condition is the mean over its trials (each first
//! averaged over its cycles), QC-excluded trials left out, as the tables and
//! the curve tests take it; the ensemble is the mean and SD (ddof = 1) of the
//! subject curves, point by point. The phases the first `[spm]` method that
//! ran finds are shaded (the caption names it), and each figure has an `spm_` twin with the SPM{t} curve and
//! ± z*. [`relaxation`] draws an erector's envelope against the lumbar
//! angle with the silence marked.

pub mod relaxation;

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::model::Variable;
use crate::outcome::{CurveKey, CurveTest, SessionResult};
use crate::pipeline::Pipeline;
use crate::stats::curves::ensemble;

/// One line with its band.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Colour (`#rrggbb`).
    pub colour: String,
    /// Mean per point.
    pub mean: Vec<f64>,
    /// SD per point (NaN: no band).
    pub sd: Vec<f64>,
    /// Subjects.
    pub n: usize,
    /// The x of each point (empty: the cycle's points, 0–100 %).
    pub x: Vec<f64>,
}

/// A figure.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Figure {
    /// Title.
    pub title: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Series.
    pub series: Vec<Series>,
    /// Phases shaded behind the series (the clusters of a curve test).
    pub shaded: Vec<Shade>,
    /// Dashed horizontal lines (a critical threshold).
    pub hlines: Vec<f64>,
    /// A line under the plot saying what the shading is (empty: none).
    pub caption: String,
    /// The x axis' label (empty: the cycle, %), when the series carry x.
    pub x_label: String,
    /// Dotted vertical lines at x, each with its colour and label.
    pub vlines: Vec<VLine>,
}

/// A dotted vertical line.
#[derive(Debug, Clone, PartialEq)]
pub struct VLine {
    /// Where, in x units.
    pub at: f64,
    /// Colour (`#rrggbb`).
    pub colour: String,
    /// Label printed at its top.
    pub label: String,
}

/// A shaded phase, % of the cycle, with a label printed at its top.
#[derive(Debug, Clone, PartialEq)]
pub struct Shade {
    /// Start, %.
    pub start_pct: f64,
    /// End, %.
    pub end_pct: f64,
    /// Label (`p = 0.008`).
    pub label: String,
}

fn nice_step(span: f64) -> f64 {
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let r = raw / mag;
    let s = if r < 1.5 {
        1.0
    } else if r < 3.0 {
        2.0
    } else if r < 7.0 {
        5.0
    } else {
        10.0
    };
    s * mag
}

fn fmt_tick(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The canvas, the plot area within its margins and the y-axis scale.
#[derive(Debug, Clone, Copy)]
struct Canvas {
    /// Width.
    w: f64,
    /// Height.
    h: f64,
    /// Left margin.
    ml: f64,
    /// Top margin.
    mt: f64,
    /// Plot area width.
    pw: f64,
    /// Plot area height.
    ph: f64,
    /// Bottom of the y axis.
    y0: f64,
    /// Top of the y axis.
    y1: f64,
    /// y tick step.
    step: f64,
    /// Left and right ends of the x axis and its tick step.
    x0: f64,
    x1: f64,
    xstep: f64,
}

impl Canvas {
    /// The 640 × 400 canvas with a y axis covering `lo..hi` and an x axis
    /// covering `xs` (the cycle's 0–100 % when `None`), in nice steps.
    fn new(lo: f64, hi: f64, xs: Option<(f64, f64)>) -> Self {
        let (w, h) = (640.0, 400.0);
        let (ml, mr, mt, mb) = (70.0, 20.0, 40.0, 50.0);
        let (pw, ph) = (w - ml - mr, h - mt - mb);
        let step = nice_step(hi - lo);
        let (y0, y1) = ((lo / step).floor() * step, (hi / step).ceil() * step);
        let (x0, x1, xstep) = match xs {
            None => (0.0, 100.0, 10.0),
            Some((a, b)) => {
                let xstep = nice_step(b - a);
                (
                    (a / xstep).floor() * xstep,
                    (b / xstep).ceil() * xstep,
                    xstep,
                )
            }
        };
        Canvas {
            w,
            h,
            ml,
            mt,
            pw,
            ph,
            y0,
            y1,
            step,
            x0,
            x1,
            xstep,
        }
    }

    /// Horizontal position of an x value (a cycle percentage by default).
    fn x(&self, v: f64) -> f64 {
        self.ml + (v - self.x0) / (self.x1 - self.x0) * self.pw
    }

    /// Vertical position of a value.
    fn y(&self, v: f64) -> f64 {
        self.mt + (self.y1 - v) / (self.y1 - self.y0) * self.ph
    }
}

/// The y range the series' mean ± SD span (0..1 when none is finite; at
/// least 1 wide).
fn y_range(f: &Figure) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in &f.series {
        for (m, d) in s.mean.iter().zip(&s.sd) {
            let d = if d.is_nan() { 0.0 } else { *d };
            if m.is_finite() {
                lo = lo.min(m - d);
                hi = hi.max(m + d);
            }
        }
    }
    for &v in &f.hlines {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        lo = 0.0;
        hi = 1.0;
    }
    if hi - lo < 1e-12 {
        hi = lo + 1.0;
    }
    (lo, hi)
}

/// The x range the series' x values and the vertical lines span (`None`:
/// the cycle; at least 1 wide).
fn x_range(f: &Figure) -> Option<(f64, f64)> {
    let xs = f
        .series
        .iter()
        .flat_map(|s| &s.x)
        .chain(f.vlines.iter().map(|v| &v.at));
    let (lo, hi) = xs
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return None;
    }
    Some((lo, hi.max(lo + 1.0)))
}

/// Writes the opening `<svg>` tag, the background and the title.
fn write_head(out: &mut String, f: &Figure, c: Canvas) {
    let Canvas { w, h, .. } = c;
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="Helvetica, Arial, sans-serif" font-size="12">"#
    );
    let _ = writeln!(out, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        out,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        w / 2.0,
        esc(&f.title)
    );
}

/// Writes the horizontal grid lines and the y tick labels.
fn write_y_grid(out: &mut String, c: Canvas) {
    let Canvas {
        ml,
        pw,
        y0,
        y1,
        step,
        ..
    } = c;
    let mut v = y0;
    while v <= y1 + step * 1e-9 {
        let yy = c.y(v);
        let _ = writeln!(
            out,
            r##"<line x1="{ml}" y1="{yy:.2}" x2="{:.2}" y2="{yy:.2}" stroke="#dddddd"/>"##,
            ml + pw
        );
        let _ = writeln!(
            out,
            r#"<text x="{:.2}" y="{:.2}" text-anchor="end">{}</text>"#,
            ml - 6.0,
            yy + 4.0,
            fmt_tick(v, step)
        );
        v += step;
    }
}

/// Writes the x ticks and labels (every 10 % of the cycle by default).
fn write_x_ticks(out: &mut String, c: Canvas) {
    let Canvas {
        mt, ph, x0, xstep, ..
    } = c;
    let ticks = ((c.x1 - x0) / xstep).round() as usize;
    for k in 0..=ticks {
        let v = x0 + k as f64 * xstep;
        let xx = c.x(v);
        let _ = writeln!(
            out,
            r##"<line x1="{xx:.2}" y1="{:.2}" x2="{xx:.2}" y2="{:.2}" stroke="#333333"/>"##,
            mt + ph,
            mt + ph + 5.0
        );
        let _ = writeln!(
            out,
            r#"<text x="{xx:.2}" y="{:.2}" text-anchor="middle">{}</text>"#,
            mt + ph + 18.0,
            fmt_tick(v, xstep)
        );
    }
}

/// Writes the plot frame and the x and y axis labels.
fn write_axes(out: &mut String, f: &Figure, c: Canvas) {
    let Canvas {
        h, ml, mt, pw, ph, ..
    } = c;
    let _ = writeln!(
        out,
        r##"<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="#333333"/>"##
    );
    let x_label = if f.x_label.is_empty() {
        "Cycle (%; 50 % = maximum flexion)"
    } else {
        &f.x_label
    };
    let _ = writeln!(
        out,
        r#"<text x="{:.2}" y="{:.2}" text-anchor="middle">{}</text>"#,
        ml + pw / 2.0,
        h - 12.0,
        esc(x_label)
    );
    let _ = writeln!(
        out,
        r#"<text transform="translate(18,{:.2}) rotate(-90)" text-anchor="middle">{}</text>"#,
        mt + ph / 2.0,
        esc(&f.y_label)
    );
}

/// Writes one series: its ± SD band (when every SD is finite) and its mean line.
fn write_series(out: &mut String, s: &Series, c: Canvas) {
    let n = s.mean.len();
    if n < 2 {
        return;
    }
    let px = |k: usize| {
        if s.x.len() == n {
            s.x[k]
        } else {
            100.0 * k as f64 / (n - 1) as f64
        }
    };
    if s.sd.iter().all(|d| d.is_finite()) {
        let mut d = String::new();
        for k in 0..n {
            let _ = write!(
                d,
                "{}{:.2},{:.2} ",
                if k == 0 { "M" } else { "L" },
                c.x(px(k)),
                c.y(s.mean[k] + s.sd[k])
            );
        }
        for k in (0..n).rev() {
            let _ = write!(d, "L{:.2},{:.2} ", c.x(px(k)), c.y(s.mean[k] - s.sd[k]));
        }
        let _ = writeln!(
            out,
            r#"<path d="{}Z" fill="{}" fill-opacity="0.18" stroke="none"/>"#,
            d, s.colour
        );
    }
    // the line breaks where the mean is not finite (nodes a test excluded)
    let mut d = String::new();
    let mut pen_up = true;
    for k in 0..n {
        if !s.mean[k].is_finite() {
            pen_up = true;
            continue;
        }
        let _ = write!(
            d,
            "{}{:.2},{:.2} ",
            if pen_up { "M" } else { "L" },
            c.x(px(k)),
            c.y(s.mean[k])
        );
        pen_up = false;
    }
    let _ = writeln!(
        out,
        r#"<path d="{}" fill="none" stroke="{}" stroke-width="2"/>"#,
        d.trim_end(),
        s.colour
    );
    if s.x.len() == n {
        // where a loop starts
        let _ = writeln!(
            out,
            r#"<circle cx="{:.2}" cy="{:.2}" r="4" fill="white" stroke="{}" stroke-width="2"/>"#,
            c.x(px(0)),
            c.y(s.mean[0]),
            s.colour
        );
    }
}

/// Writes the shaded phases with their labels, the dashed thresholds and
/// the caption.
fn write_shades(out: &mut String, f: &Figure, c: Canvas) {
    let Canvas {
        mt, ph, h, ml, pw, ..
    } = c;
    for s in &f.shaded {
        let (x0, x1) = (c.x(s.start_pct), c.x(s.end_pct));
        let _ = writeln!(
            out,
            r##"<rect x="{x0:.2}" y="{mt}" width="{:.2}" height="{ph}" fill="#888888" fill-opacity="0.15" stroke="none"/>"##,
            (x1 - x0).max(0.5)
        );
        let _ = writeln!(
            out,
            r##"<text x="{:.2}" y="{:.2}" text-anchor="middle" font-size="10" fill="#444444">{}</text>"##,
            (x0 + x1) / 2.0,
            mt + 12.0,
            esc(&s.label)
        );
    }
    for (i, v) in f.vlines.iter().enumerate() {
        let xx = c.x(v.at);
        let _ = writeln!(
            out,
            r#"<line x1="{xx:.2}" y1="{mt}" x2="{xx:.2}" y2="{:.2}" stroke="{}" stroke-dasharray="2,3"/>"#,
            mt + ph,
            v.colour
        );
        // below the legend, staggered, left of the line
        let _ = writeln!(
            out,
            r#"<text x="{:.2}" y="{:.2}" text-anchor="end" font-size="10" fill="{}">{}</text>"#,
            xx - 3.0,
            mt + 64.0 + 12.0 * i as f64,
            v.colour,
            esc(&v.label)
        );
    }
    for &v in &f.hlines {
        let yy = c.y(v);
        let _ = writeln!(
            out,
            r##"<line x1="{ml}" y1="{yy:.2}" x2="{:.2}" y2="{yy:.2}" stroke="#333333" stroke-dasharray="5,4"/>"##,
            ml + pw
        );
    }
    if !f.caption.is_empty() {
        let _ = writeln!(
            out,
            r##"<text x="{ml}" y="{:.2}" font-size="10" fill="#444444">{}</text>"##,
            h - 2.0,
            esc(&f.caption)
        );
    }
}

/// Writes the legend: a swatch and a label per series.
fn write_legend(out: &mut String, f: &Figure, c: Canvas) {
    let Canvas { ml, mt, pw, .. } = c;
    for (i, s) in f.series.iter().enumerate() {
        let ly = mt + 14.0 + 18.0 * i as f64;
        let lx = ml + pw - 262.0;
        let _ = writeln!(
            out,
            r#"<rect x="{lx:.2}" y="{:.2}" width="22" height="10" fill="{}" fill-opacity="0.35" stroke="{}"/>"#,
            ly - 9.0,
            s.colour,
            s.colour
        );
        let what = if s.sd.iter().all(|d| d.is_nan()) {
            ""
        } else {
            "mean ± SD, "
        };
        let _ = writeln!(
            out,
            r#"<text x="{:.2}" y="{ly:.2}">{} ({what}n = {})</text>"#,
            lx + 28.0,
            esc(&s.label),
            s.n
        );
    }
}

/// Render a figure as SVG.
pub fn svg(f: &Figure) -> String {
    let (lo, hi) = y_range(f);
    let c = Canvas::new(lo, hi, x_range(f));
    let mut out = String::new();
    write_head(&mut out, f, c);
    // grid and ticks
    write_y_grid(&mut out, c);
    write_x_ticks(&mut out, c);
    write_axes(&mut out, f, c);
    write_shades(&mut out, f, c);
    for s in &f.series {
        write_series(&mut out, s, c);
    }
    // legend
    write_legend(&mut out, f, c);
    out.push_str("</svg>\n");
    out
}

/// The subjects' curves per condition, in session order
/// ([`SessionResult::condition_curves`], as the curve tests read them).
fn subject_curves(sessions: &[SessionResult]) -> BTreeMap<CurveKey, Vec<Vec<f64>>> {
    let mut out: BTreeMap<CurveKey, Vec<Vec<f64>>> = BTreeMap::new();
    for s in sessions {
        for (k, c) in s.condition_curves() {
            out.entry(k).or_default().push(c);
        }
    }
    out
}

/// The loads of the curves (as f64 bits), ascending.
fn loads_of(curves: &BTreeMap<CurveKey, Vec<Vec<f64>>>) -> Vec<u64> {
    let mut loads: Vec<u64> = curves.keys().map(|k| k.load_bits).collect();
    loads.sort_by(|a, b| f64::from_bits(*a).total_cmp(&f64::from_bits(*b)));
    loads.dedup();
    loads
}

/// The variables the figures show: %MVC per muscle, the lumbar angle and
/// the chain's base joint torque, with title and y label.
fn figure_variables(p: &Pipeline) -> Vec<(Variable, String, String)> {
    let mut vars: Vec<(Variable, String, String)> = p
        .emg
        .muscles
        .iter()
        .map(|m| {
            (
                Variable::PctMvc(m.clone()),
                format!("{m} EMG"),
                "EMG (%MVC)".to_string(),
            )
        })
        .collect();
    if p.angles.contains_key("lumbar") {
        vars.push((
            Variable::Angle("lumbar".into()),
            "Lumbar flexion".into(),
            "Lumbar angle (deg, flexion +)".into(),
        ));
    }
    if p.rhythm.enabled() {
        vars.push((
            Variable::LumbarShareCurve(p.rhythm.lumbar.clone()),
            "Lumbopelvic rhythm".into(),
            format!(
                "{} share of {} flexion (%)",
                p.rhythm.lumbar, p.rhythm.trunk
            ),
        ));
    }
    if let Some(j) = p.chain.joint_names().first() {
        vars.push((
            Variable::Torque(j.clone()),
            format!("{j} joint torque (the body's own)"),
            format!("Torque at {j} (N m, extensor +)"),
        ));
        let level = crate::dynamics::spine::LEVEL;
        vars.push((
            Variable::Compression(level.into()),
            "L5/S1 disc compression".into(),
            "Compression (N)".into(),
        ));
        if p.exo.enabled() {
            for (pad, name) in [("chest", "Chest"), ("back", "Back")] {
                vars.push((
                    Variable::ExoForce(pad.into()),
                    format!("{name} traction of the exoskeleton"),
                    format!("{name} pad force (N, zero without the device)"),
                ));
            }
            vars.push((
                Variable::ExoMoment(j.clone()),
                format!("Exoskeleton moment about {j}"),
                format!("Device moment at {j} (N m, extensor +)"),
            ));
        }
    }
    vars
}

/// The inference of `var` at `load` the figures show: the first `[spm]`
/// method that ran (the caption names it).
fn shown_test<'a>(
    tests: &'a [CurveTest],
    var: &Variable,
    load: u64,
) -> Option<&'a crate::stats::spm::Inference> {
    let t = tests
        .iter()
        .find(|t| t.variable == *var && t.load_kg.to_bits() == load)?;
    t.results.iter().find_map(|(_, r)| r.as_ref().ok())
}

/// The clusters of an inference as shaded phases, and the caption naming it.
fn shades(inf: &crate::stats::spm::Inference) -> (Vec<Shade>, String) {
    let q = inf.t.len().max(2) as f64;
    let pct = |x: f64| x * 100.0 / (q - 1.0);
    let shaded = inf
        .clusters
        .iter()
        .map(|c| Shade {
            start_pct: pct(c.cluster.start),
            end_pct: pct(c.cluster.end),
            label: format!("p = {}", crate::format::pvalue(c.p)),
        })
        .collect();
    let caption = format!(
        "Shaded: phases where the paired SPM{{t}} ({}, α = {}) crosses z* = {}",
        inf.method.name(),
        inf.alpha,
        crate::format::fixed(inf.zstar, 2)
    );
    (shaded, caption)
}

/// The study's figures: %MVC per muscle × load, the lumbar angle and the base
/// joint torque per load, with the phases the first curve test finds shaded,
/// and beside each its SPM{t} with ± z*; then the flexion–relaxation
/// figures ([`relaxation`]). Returns (file name, SVG).
pub fn study_figures(
    sessions: &[SessionResult],
    tests: &[CurveTest],
    p: &Pipeline,
) -> Vec<(String, String)> {
    use rayon::prelude::*;
    let curves = subject_curves(sessions);
    let loads = loads_of(&curves);
    let vars = figure_variables(p);
    let pairs: Vec<(&(Variable, String, String), u64)> = vars
        .iter()
        .flat_map(|v| loads.iter().map(move |&l| (v, l)))
        .collect();
    // each (variable, load) pair is drawn on its own; collected in order
    let mut out: Vec<(String, String)> = pairs
        .par_iter()
        .map(|&((var, title, ylab), load)| {
            condition_figures((var, title, ylab), load, &curves, tests)
        })
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect();
    out.extend(relaxation::relaxation_figures(sessions, &curves, p));
    out
}

/// The mean ± SD figure of one variable at one load (load as f64 bits), and
/// its SPM{t} figure when a curve test was run on it.
fn condition_figures(
    (var, title, ylab): (&Variable, &str, &str),
    load: u64,
    curves: &BTreeMap<CurveKey, Vec<Vec<f64>>>,
    tests: &[CurveTest],
) -> Vec<(String, String)> {
    let kg = crate::format::fixed(f64::from_bits(load), 0);
    let mut series = Vec::new();
    for (exo, label, colour) in [
        (false, "No exoskeleton", "#1f77b4"),
        (true, "Exoskeleton", "#d62728"),
    ] {
        let key = CurveKey {
            variable: var.clone(),
            load_bits: load,
            exo,
        };
        if let Some(c) = curves.get(&key) {
            let (mean, sd) = ensemble(c);
            series.push(Series {
                label: label.into(),
                colour: colour.into(),
                mean,
                sd,
                n: c.len(),
                x: Vec::new(),
            });
        }
    }
    if series.is_empty() {
        return Vec::new();
    }
    let test = shown_test(tests, var, load);
    let (shaded, caption) = test.map(shades).unwrap_or_default();
    let fig = Figure {
        title: format!("{title}, {kg} kg"),
        y_label: ylab.to_string(),
        series,
        shaded: shaded.clone(),
        caption: caption.clone(),
        ..Figure::default()
    };
    let mut out = vec![(format!("{var}_{kg}kg.svg"), svg(&fig))];
    if let Some(inf) = test {
        out.push((
            format!("spm_{var}_{kg}kg.svg"),
            spm_figure(title, &kg, inf, shaded, caption),
        ));
    }
    out
}

/// The SPM{t} curve of a test with its ± z* thresholds and clusters.
fn spm_figure(
    title: &str,
    kg: &str,
    inf: &crate::stats::spm::Inference,
    shaded: Vec<Shade>,
    caption: String,
) -> String {
    let hlines = if inf.two_tailed {
        vec![inf.zstar, -inf.zstar]
    } else {
        vec![inf.zstar]
    };
    svg(&Figure {
        title: format!("{title}, {kg} kg: SPM{{t}}, exoskeleton − none"),
        y_label: "SPM{t} (dashed: ± z*)".into(),
        series: vec![Series {
            label: format!("t ({})", inf.method.name()),
            colour: "#333333".into(),
            mean: inf.t.clone(),
            sd: vec![f64::NAN; inf.t.len()],
            n: inf.n,
            x: Vec::new(),
        }],
        shaded,
        hlines,
        caption,
        ..Figure::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_has_axes_legend_and_band() {
        let f = Figure {
            title: "LES EMG, 8 kg".into(),
            y_label: "EMG (%MVC)".into(),
            series: vec![Series {
                label: "Exoskeleton".into(),
                colour: "#d62728".into(),
                mean: (0..101)
                    .map(|k| (k as f64 / 10.0).sin() * 20.0 + 30.0)
                    .collect(),
                sd: vec![3.0; 101],
                n: 8,
                x: Vec::new(),
            }],
            shaded: vec![Shade {
                start_pct: 40.0,
                end_pct: 60.0,
                label: "p = 0.008".into(),
            }],
            hlines: vec![3.1],
            caption: "Shaded: phases".into(),
            ..Figure::default()
        };
        let s = svg(&f);
        assert!(s.starts_with("<svg"));
        assert!(s.contains("EMG (%MVC)") && s.contains("Cycle (%"));
        assert!(s.contains("fill-opacity=\"0.18\""));
        assert!(s.contains("n = 8"));
        assert!(s.contains("p = 0.008") && s.contains("stroke-dasharray"));
        assert_eq!(nice_step(47.0), 10.0);
        assert_eq!(fmt_tick(-0.0, 0.5), "0");
    }
}
