//! The curve tests of a study (`[spm]`): per curve variable matching
//! `variables` and per load, the paired SPM{t} of exo − no exo
//! ([`crate::stats::spm`]) on the subjects' condition curves
//! ([`SessionResult::condition_curves`]: trials averaged over their cycles,
//! then over the repetitions, QC-excluded trials left out, as the tables).
//!
//! A subject enters a test with both conditions at that load; one with only
//! one condition, or with a curve that is not finite throughout (a gap the
//! cycle could not fill), is left out and listed with the reason.

use std::collections::BTreeMap;

use crate::model::Variable;
use crate::outcome::{CurveKey, CurveTest, SessionResult};
use crate::stats::matches_pattern;
use crate::stats::spm::{self, SpmCfg};

/// Every curve test of the study, by variable then load.
pub fn curve_tests(sessions: &[SessionResult], cfg: &SpmCfg, ci_level: f64) -> Vec<CurveTest> {
    if !cfg.enabled {
        return Vec::new();
    }
    let per_subject: Vec<(String, BTreeMap<CurveKey, Vec<f64>>)> = sessions
        .iter()
        .map(|s| (s.subject.id.clone(), s.condition_curves()))
        .collect();
    let mut keys: Vec<(Variable, u64)> = per_subject
        .iter()
        .flat_map(|(_, c)| c.keys().map(|k| (k.variable.clone(), k.load_bits)))
        .filter(|(v, _)| {
            cfg.variables
                .iter()
                .any(|p| matches_pattern(p, &v.to_string()))
        })
        .collect();
    keys.sort_by(|a, b| {
        a.0.cmp(&b.0)
            .then(f64::from_bits(a.1).total_cmp(&f64::from_bits(b.1)))
    });
    keys.dedup();
    keys.into_iter()
        .map(|(v, load)| one_test(&per_subject, v, load, cfg, ci_level))
        .collect()
}

/// The pairs of one variable at one load: the subjects with both
/// conditions, their difference curves (exo − no exo), and the subjects
/// left out with the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct Pairs {
    /// Subjects paired, in session order.
    pub subjects: Vec<String>,
    /// One difference curve per paired subject.
    pub d: Vec<Vec<f64>>,
    /// Subjects left out, and why.
    pub left_out: Vec<(String, String)>,
}

/// [`Pairs`] of `variable` at the load `load_bits` (`f64::to_bits`).
pub fn pairs(
    per_subject: &[(String, BTreeMap<CurveKey, Vec<f64>>)],
    variable: &Variable,
    load_bits: u64,
) -> Pairs {
    let key = |exo| CurveKey {
        variable: variable.clone(),
        load_bits,
        exo,
    };
    let (with, without) = (key(true), key(false));
    let mut out = Pairs {
        subjects: Vec::new(),
        d: Vec::new(),
        left_out: Vec::new(),
    };
    for (id, curves) in per_subject {
        let why = match (curves.get(&with), curves.get(&without)) {
            (Some(a), Some(b)) if a.len() == b.len() => {
                let diff: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
                if diff.iter().all(|x| x.is_finite()) {
                    out.subjects.push(id.clone());
                    out.d.push(diff);
                    continue;
                }
                "a curve is not finite throughout"
            }
            (Some(_), Some(_)) => "the two conditions' curves differ in length",
            (Some(_), None) => "no curve without the exoskeleton",
            (None, Some(_)) => "no curve with the exoskeleton",
            (None, None) => "no trial at this load",
        };
        out.left_out.push((id.clone(), why.to_string()));
    }
    out
}

/// The tests of one variable at one load.
fn one_test(
    per_subject: &[(String, BTreeMap<CurveKey, Vec<f64>>)],
    variable: Variable,
    load_bits: u64,
    cfg: &SpmCfg,
    ci_level: f64,
) -> CurveTest {
    let p = pairs(per_subject, &variable, load_bits);
    let results = cfg
        .methods
        .iter()
        .map(|&m| (m, spm::paired(&p.d, m, cfg.alpha, cfg.two_tailed)))
        .collect();
    CurveTest {
        variable,
        load_kg: f64::from_bits(load_bits),
        effect: (p.d.len() >= 2).then(|| spm::effect(&p.d, ci_level)),
        subjects: p.subjects,
        left_out: p.left_out,
        results,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curves(entries: &[(bool, Vec<f64>)]) -> BTreeMap<CurveKey, Vec<f64>> {
        entries
            .iter()
            .map(|(exo, c)| {
                let key = CurveKey {
                    variable: Variable::Angle("lumbar".into()),
                    load_bits: 8f64.to_bits(),
                    exo: *exo,
                };
                (key, c.clone())
            })
            .collect()
    }

    #[test]
    fn subjects_without_both_conditions_are_left_out_and_named() {
        let per = vec![
            (
                "S01".to_string(),
                curves(&[(true, vec![3.0, 4.0]), (false, vec![1.0, 1.0])]),
            ),
            ("S02".to_string(), curves(&[(true, vec![3.0, 4.0])])),
            (
                "S03".to_string(),
                curves(&[(true, vec![f64::NAN, 4.0]), (false, vec![1.0, 1.0])]),
            ),
            ("S04".to_string(), curves(&[(false, vec![1.0, 1.0])])),
        ];
        let p = pairs(&per, &Variable::Angle("lumbar".into()), 8f64.to_bits());
        assert_eq!(p.subjects, vec!["S01"]);
        assert_eq!(p.d, vec![vec![2.0, 3.0]]);
        let why: Vec<String> = p
            .left_out
            .iter()
            .map(|(s, w)| format!("{s}: {w}"))
            .collect();
        assert_eq!(
            why,
            vec![
                "S02: no curve without the exoskeleton",
                "S03: a curve is not finite throughout",
                "S04: no curve with the exoskeleton",
            ]
        );
        let none = pairs(&per, &Variable::Angle("lumbar".into()), 0f64.to_bits());
        assert!(
            none.left_out
                .iter()
                .all(|(_, w)| w == "no trial at this load")
        );
    }
}
