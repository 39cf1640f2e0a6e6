//! Flexion–relaxation figures: an erector's %MVC envelope against the
//! lumbar angle over the normalised cycle, one loop per condition (flexion
//! from standing to maximum flexion, then extension back), with the
//! silence's mean onset and end angles and the silence threshold marked.
//!
//! Each condition's loop is the ensemble mean across subjects of their
//! condition curves (as the other figures take them), point by point, for
//! the angle (x) and the envelope (y) alike. The silence lines are means
//! across subjects of the subjects' mean onset and end lumbar angles
//! (`silence_onset_<muscle>_lumbar_deg`, `silence_end_…`), over the cycles
//! that have a silence; a condition whose cycles have none draws no lines
//! and says so in the caption.

use std::collections::BTreeMap;

use super::{Figure, Series, VLine, loads_of, svg};
use crate::model::Variable;
use crate::outcome::{CurveKey, SessionResult};
use crate::pipeline::Pipeline;
use crate::stats::aggregate::{condition_means, subject_means_plain};
use crate::stats::curves::ensemble;

/// The angle the figures put on x (the analysis reports the silence as
/// trunk and lumbar angles; the seed's question is the lumbar spine's).
const ANGLE: &str = "lumbar";

/// The conditions: exoskeleton or not, legend label, colour.
const CONDITIONS: [(bool, &str, &str); 2] = [
    (false, "No exoskeleton", "#1f77b4"),
    (true, "Exoskeleton", "#d62728"),
];

/// The mean across subjects of a per-subject mean, by (variable, exo, load
/// bits), with the number of subjects; subjects whose mean is NaN (no
/// silent cycle) are left out.
type Means = BTreeMap<(String, bool, u64), (f64, usize)>;

fn subject_level_means(sessions: &[SessionResult]) -> Means {
    let rows: Vec<_> = sessions
        .iter()
        .flat_map(|s| s.metrics())
        .filter(|m| m.variable.starts_with("silence_"))
        .cloned()
        .collect();
    let mut means = subject_means_plain(&rows);
    means.retain(|m| m.value.is_finite());
    condition_means(&means)
}

/// One figure per flexion–relaxation muscle and load. Returns (file name,
/// SVG).
/// `curves` are the subjects' condition curves ([`super::subject_curves`]),
/// which the other figures read too.
pub(super) fn relaxation_figures(
    sessions: &[SessionResult],
    curves: &BTreeMap<CurveKey, Vec<Vec<f64>>>,
    p: &Pipeline,
) -> Vec<(String, String)> {
    let fr = &p.emg.flexion_relaxation;
    if fr.muscles.is_empty() || !p.angles.contains_key(ANGLE) {
        return Vec::new();
    }
    let means = subject_level_means(sessions);
    let loads = loads_of(curves);
    let mut out = Vec::new();
    for m in &fr.muscles {
        for &load in &loads {
            if let Some(fig) = figure(m, load, curves, &means, p) {
                let kg = crate::format::fixed(f64::from_bits(load), 0);
                out.push((format!("relaxation_{m}_{kg}kg.svg"), svg(&fig)));
            }
        }
    }
    out
}

/// The figure of muscle `m` at `load`, if any condition has both curves.
fn figure(
    m: &str,
    load: u64,
    curves: &BTreeMap<CurveKey, Vec<Vec<f64>>>,
    means: &Means,
    p: &Pipeline,
) -> Option<Figure> {
    let key = |variable: Variable, exo: bool| CurveKey {
        variable,
        load_bits: load,
        exo,
    };
    let (mut series, mut vlines, mut absent) = (Vec::new(), Vec::new(), Vec::new());
    for (exo, label, colour) in CONDITIONS {
        let angle = curves.get(&key(Variable::Angle(ANGLE.into()), exo));
        let envelope = curves.get(&key(Variable::PctMvc(m.into()), exo));
        let (Some(angle), Some(envelope)) = (angle, envelope) else {
            continue;
        };
        series.push(Series {
            label: label.into(),
            colour: colour.into(),
            mean: ensemble(envelope).0,
            sd: vec![f64::NAN; envelope[0].len()],
            n: envelope.len().min(angle.len()),
            x: ensemble(angle).0,
        });
        let line = |what: &str| {
            let v = format!("silence_{what}_{m}_{ANGLE}_deg");
            means.get(&(v, exo, load)).map(|&(at, n)| VLine {
                at,
                colour: colour.into(),
                label: format!("{what} (n = {n})"),
            })
        };
        match (line("onset"), line("end")) {
            (Some(a), Some(b)) => vlines.extend([a, b]),
            _ => absent.push(label.to_lowercase()),
        }
    }
    if series.is_empty() {
        return None;
    }
    let kg = crate::format::fixed(f64::from_bits(load), 0);
    let fr = &p.emg.flexion_relaxation;
    let mut caption = format!(
        "Loops from standing (circle) to full flexion and back. Dotted: mean silence onset and end; dashed: {} %MVC.",
        fr.silence_pct_mvc
    );
    if !absent.is_empty() {
        caption.push_str(&format!(" No silence: {}.", absent.join(", ")));
    }
    Some(Figure {
        title: format!("{m} flexion–relaxation, {kg} kg"),
        y_label: format!("{m} EMG (%MVC)"),
        series,
        hlines: vec![fr.silence_pct_mvc],
        caption,
        x_label: format!("{ANGLE} angle (deg, flexion +)"),
        vlines,
        ..Figure::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loop_is_drawn_against_its_own_x() {
        let fig = Figure {
            title: "LES flexion–relaxation, 8 kg".into(),
            y_label: "LES EMG (%MVC)".into(),
            series: vec![Series {
                label: "Exoskeleton".into(),
                colour: "#d62728".into(),
                mean: vec![5.0, 30.0, 1.0, 30.0, 5.0],
                sd: vec![f64::NAN; 5],
                n: 3,
                x: vec![0.0, 20.0, 40.0, 20.0, 0.0],
            }],
            hlines: vec![3.0],
            vlines: vec![VLine {
                at: 35.0,
                colour: "#d62728".into(),
                label: "onset (n = 3)".into(),
            }],
            x_label: "lumbar angle (deg, flexion +)".into(),
            ..Figure::default()
        };
        let s = svg(&fig);
        assert!(s.contains("lumbar angle (deg") && !s.contains("Cycle (%"));
        assert!(s.contains("onset (n = 3)") && s.contains("stroke-dasharray=\"2,3\""));
        assert!(s.contains("<circle"));
        // no band for a loop, and the x ticks are the angle's (0 … 40)
        assert!(!s.contains("fill-opacity=\"0.18\""));
        assert!(s.contains(">40</text>") && !s.contains(">100</text>"));
    }
}
