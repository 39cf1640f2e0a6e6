//! The curve tests as tables: `tables/spm.csv` (one row per cluster),
//! `tables/spm_curves.csv` (the effect curves, long form) and
//! `tables/spm_clusters.md` (for reading). Positions are in % of the cycle:
//! node k of Q is `100 k / (Q − 1)` (node = % for the default 101 points).
//!
//! `spm.csv` columns:
//! `variable,load_kg,n,method,alpha,fwhm,zstar,cluster,start_pct,end_pct,p`;
//! clusters are numbered from 1 left to right; a test where nothing crosses
//! z* has one row with `cluster` = 0 and empty start, end and p; a test not
//! run (fewer than 3 subjects) has that row with empty `zstar` too, and the
//! Markdown says why. `fwhm` is empty for the permutation test.

use std::fmt::Write;

use crate::format::{field, fixed, num, pvalue};
use crate::outcome::CurveTest;
use crate::stats::spm::{ClusterP, Effect, Inference, Method, SpmCfg};

/// `tables/spm.csv`.
pub fn spm_csv(tests: &[CurveTest], cfg: &SpmCfg) -> String {
    let mut out =
        String::from("variable,load_kg,n,method,alpha,fwhm,zstar,cluster,start_pct,end_pct,p\n");
    for t in tests {
        let head = format!(
            "{},{},{}",
            field(&t.variable.to_string()),
            num(t.load_kg),
            t.subjects.len()
        );
        for (m, r) in &t.results {
            let Ok(inf) = r else {
                let _ = writeln!(out, "{head},{},{},,,0,,,", m.name(), num(cfg.alpha));
                continue;
            };
            let lead = format!(
                "{head},{},{},{},{}",
                m.name(),
                num(inf.alpha),
                inf.fwhm.map(num).unwrap_or_default(),
                num(inf.zstar)
            );
            if inf.clusters.is_empty() {
                let _ = writeln!(out, "{lead},0,,,");
            }
            let pct = pct_of(inf);
            for (k, c) in inf.clusters.iter().enumerate() {
                let _ = writeln!(
                    out,
                    "{lead},{},{},{},{}",
                    k + 1,
                    num(pct(c.cluster.start)),
                    num(pct(c.cluster.end)),
                    num(c.p)
                );
            }
        }
    }
    out
}

/// Node → % of the cycle.
fn pct_of(inf: &Inference) -> impl Fn(f64) -> f64 {
    let q = inf.t.len().max(2) as f64;
    move |node| node * 100.0 / (q - 1.0)
}

/// `tables/spm_curves.csv`: per test and point the mean difference, its CI
/// and d_z.
pub fn curves_csv(tests: &[CurveTest]) -> String {
    let mut out = String::from("variable,load_kg,n,point_pct,mean_diff,ci_low,ci_high,d_z\n");
    for t in tests {
        let Some(e) = &t.effect else { continue };
        let q = e.mean.len().max(2) as f64;
        for k in 0..e.mean.len() {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{},{}",
                field(&t.variable.to_string()),
                num(t.load_kg),
                t.subjects.len(),
                num(k as f64 * 100.0 / (q - 1.0)),
                num(e.mean[k]),
                num(e.ci_low[k]),
                num(e.ci_high[k]),
                num(e.dz[k])
            );
        }
    }
    out
}

/// `tables/spm_clusters.md`.
pub fn clusters_md(tests: &[CurveTest], cfg: &SpmCfg, ci_level: f64) -> String {
    let mut out = String::from("# Curve tests: paired SPM{t}, exoskeleton − none\n\n");
    let tails = if cfg.two_tailed {
        "two-tailed"
    } else {
        "one-tailed (exo > no exo)"
    };
    let _ = writeln!(
        out,
        "Per variable and load, the subjects' mean curves (trials averaged over their cycles, then over the repetitions) are compared point by point, {tails}, α = {} per test; a cluster is a phase where the SPM{{t}} passes the critical threshold z*. Methods: {}. Peak: the node of largest |t| in the cluster, with the mean difference and its {} % CI there; d_z is averaged over the cluster's nodes.{}\n",
        cfg.alpha,
        cfg.methods
            .iter()
            .map(|m| method_words(*m))
            .collect::<Vec<_>>()
            .join("; "),
        fixed(ci_level * 100.0, 0),
        if cfg.min_extent_pct > 0.0 {
            format!(
                " Clusters shorter than {} % of the cycle are marked *short* (kept in spm.csv).",
                cfg.min_extent_pct
            )
        } else {
            String::new()
        }
    );
    for t in tests {
        write_test(&mut out, t, cfg);
    }
    out
}

fn method_words(m: Method) -> &'static str {
    match m {
        Method::Permutation => {
            "permutation = every sign flip of the differences (spm1d `nonparam.ttest_paired`), cluster p from the largest cluster integral"
        }
        Method::Rft => {
            "rft = random field theory (spm1d `ttest_paired`), z* and cluster p from the estimated smoothness (FWHM)"
        }
    }
}

fn write_test(out: &mut String, t: &CurveTest, cfg: &SpmCfg) {
    let unit = t.variable.unit();
    let _ = writeln!(
        out,
        "## {}, {} kg (n = {})\n",
        t.variable,
        fixed(t.load_kg, 0),
        t.subjects.len()
    );
    if !t.left_out.is_empty() {
        let who: Vec<String> = t
            .left_out
            .iter()
            .map(|(s, why)| format!("{s} ({why})"))
            .collect();
        let _ = writeln!(out, "Left out: {}.\n", who.join("; "));
    }
    let _ = writeln!(
        out,
        "| method | z* | FWHM | cluster | phase (% cycle) | peak t (at %) | mean diff at peak ({unit}) [CI] | mean d_z | p |\n|---|---|---|---|---|---|---|---|---|"
    );
    let mut notes = Vec::new();
    for (m, r) in &t.results {
        match r {
            Err(e) => {
                let _ = writeln!(out, "| {} | – | – | – | not tested | | | | |", m.name());
                notes.push(format!("{}: {e}.", m.name()));
            }
            Ok(inf) => {
                write_rows(out, inf, t.effect.as_ref(), cfg);
                if !inf.excluded.is_empty() {
                    notes.push(format!(
                        "{}: points {} (of 0–{}) left out of the field, the smoothness and the threshold: there the differences do not vary (SD below {:e} of the median point's; a fixed point of the cycle); the test ran on the points between them.",
                        m.name(),
                        crate::format::ranges(&inf.excluded),
                        inf.t.len().saturating_sub(1),
                        crate::stats::spm::FLAT_FLOOR
                    ));
                }
            }
        }
    }
    for n in notes {
        let _ = writeln!(out, "\n{n}");
    }
    out.push('\n');
}

fn write_rows(out: &mut String, inf: &Inference, e: Option<&Effect>, cfg: &SpmCfg) {
    let fwhm = inf.fwhm.map_or("–".into(), |w| fixed(w, 1));
    let m = inf.method.name();
    if inf.clusters.is_empty() {
        let max = inf.t.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let _ = writeln!(
            out,
            "| {m} | {} | {fwhm} | none (max \\|t\\| = {}) | | | | | |",
            fixed(inf.zstar, 3),
            fixed(max, 2)
        );
        return;
    }
    let pct = pct_of(inf);
    for (k, c) in inf.clusters.iter().enumerate() {
        let (a, b) = (pct(c.cluster.start), pct(c.cluster.end));
        let short = if b - a < cfg.min_extent_pct {
            " *short*"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "| {m} | {} | {fwhm} | {}{short} | {}–{} | {} ({}) | {} | {} | {} |",
            fixed(inf.zstar, 3),
            k + 1,
            fixed(a, 1),
            fixed(b, 1),
            fixed(inf.t[c.cluster.peak], 2),
            fixed(pct(c.cluster.peak as f64), 0),
            at_peak(c, e),
            e.map_or("–".into(), |e| fixed(mean_dz(c, e), 2)),
            pvalue(c.p)
        );
    }
}

/// `mean [low, high]` of the difference at the cluster's peak node.
fn at_peak(c: &ClusterP, e: Option<&Effect>) -> String {
    let Some(e) = e else { return "–".into() };
    let k = c.cluster.peak;
    format!(
        "{} [{}, {}]",
        fixed(e.mean[k], 2),
        fixed(e.ci_low[k], 2),
        fixed(e.ci_high[k], 2)
    )
}

/// d_z averaged over the nodes inside the cluster.
fn mean_dz(c: &ClusterP, e: &Effect) -> f64 {
    let nodes: Vec<f64> = (0..e.dz.len())
        .filter(|&k| k as f64 >= c.cluster.start && k as f64 <= c.cluster.end)
        .map(|k| e.dz[k])
        .collect();
    nodes.iter().sum::<f64>() / nodes.len() as f64
}
