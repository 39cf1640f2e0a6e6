//! SPM{t} of paired curves against spm1d 0.4 (`tools/spm_ref.py`, vectors in
//! `fixtures/ref/spm.json`): per case the t field, FWHM, z*, clusters and
//! their p for random field theory and for the exact permutation test.
//! Tolerances (issue 16): RFT z* and FWHM 1e-6 relative, endpoints 1e-3
//! nodes (= 1e-3 % of the cycle), cluster p 1e-4; permutation exact to
//! rounding where spm1d enumerates every flip.

use spinelab::stats::spm::{self, Inference, Method};

use crate::common::{nums, reference};

fn curves(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(nums).collect()
}

/// A case's `a − b`, subject by subject (the test is exo − no exo).
fn differences(case: &serde_json::Value) -> Vec<Vec<f64>> {
    let (a, b) = (curves(&case["a"]), curves(&case["b"]));
    a.iter()
        .zip(&b)
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p - q).collect())
        .collect()
}

/// Largest relative deviations, printed for the issue note.
#[derive(Default)]
struct Dev {
    zstar: f64,
    fwhm: f64,
    ends: f64,
    p: f64,
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / b.abs().max(1e-300)
    }
}

fn check_clusters(
    name: &str,
    got: &Inference,
    want: &serde_json::Value,
    dev: &mut Dev,
    p_tol: f64,
    end_tol: f64,
) {
    let want = want["clusters"].as_array().unwrap();
    assert_eq!(
        got.clusters.len(),
        want.len(),
        "{name} {:?}: clusters",
        got.method
    );
    for (c, w) in got.clusters.iter().zip(want) {
        let (s, e) = (w["start"].as_f64().unwrap(), w["end"].as_f64().unwrap());
        let d = (c.cluster.start - s).abs().max((c.cluster.end - e).abs());
        assert!(
            d <= end_tol,
            "{name} {:?}: ends {} {} vs {s} {e}",
            got.method,
            c.cluster.start,
            c.cluster.end
        );
        assert_eq!(
            f64::from(c.cluster.sign),
            w["sign"].as_f64().unwrap(),
            "{name}"
        );
        let wp = w["p"].as_f64().unwrap();
        assert!(
            (c.p - wp).abs() <= p_tol,
            "{name} {:?}: p {} vs {wp}",
            got.method,
            c.p
        );
        dev.ends = dev.ends.max(d);
        dev.p = dev.p.max((c.p - wp).abs());
    }
}

#[test]
fn paired_spm_matches_spm1d() {
    let r = reference("spm.json");
    let (mut rft, mut perm) = (Dev::default(), Dev::default());
    let cases = r["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 7);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let d = differences(case);
        let alpha = case["alpha"].as_f64().unwrap();
        let w = &case["rft"];
        let g = spm::paired(&d, Method::Rft, alpha, true).unwrap();
        for (t, wt) in g.t.iter().zip(nums(&w["t"])) {
            assert!(rel(*t, wt) < 1e-10, "{name}: t {t} vs {wt}");
        }
        let (wf, wz) = (w["fwhm"].as_f64().unwrap(), w["zstar"].as_f64().unwrap());
        rft.fwhm = rft.fwhm.max(rel(g.fwhm.unwrap(), wf));
        rft.zstar = rft.zstar.max(rel(g.zstar, wz));
        assert!(
            rel(g.fwhm.unwrap(), wf) < 1e-6,
            "{name}: fwhm {:?} vs {wf}",
            g.fwhm
        );
        assert!(rel(g.zstar, wz) < 1e-6, "{name}: z* {} vs {wz}", g.zstar);
        check_clusters(name, &g, w, &mut rft, 1e-4, 1e-3);
        if let (Some(ps), Some(wp)) = (g.p_set, w["p_set"].as_f64()) {
            assert!((ps - wp).abs() <= 1e-4, "{name}: p_set {ps} vs {wp}");
        }
        let w = &case["perm"];
        let g = spm::paired(&d, Method::Permutation, alpha, true).unwrap();
        assert_eq!(
            g.permutations,
            Some((w["nperm"].as_u64().unwrap() as usize, true))
        );
        let wz = w["zstar"].as_f64().unwrap();
        perm.zstar = perm.zstar.max(rel(g.zstar, wz));
        assert!(
            rel(g.zstar, wz) < 1e-12,
            "{name}: perm z* {} vs {wz}",
            g.zstar
        );
        check_clusters(name, &g, w, &mut perm, 1e-15, 1e-9);
    }
    println!(
        "spm1d, largest deviations: RFT z* {:.1e} rel, FWHM {:.1e} rel, endpoints {:.1e} nodes, cluster p {:.1e}; permutation z* {:.1e} rel, endpoints {:.1e}, p {:.1e}",
        rft.zstar, rft.fwhm, rft.ends, rft.p, perm.zstar, perm.ends, perm.p
    );
}

#[test]
fn the_permutation_distribution_is_spm1ds() {
    // where the file has it (n <= 8): the sorted max |t| of every flip
    let r = reference("spm.json");
    let mut seen = 0;
    for case in r["cases"].as_array().unwrap() {
        let Some(pdf) = case["perm"].get("pdf") else {
            continue;
        };
        let d = differences(case);
        let got = spm::perm::permute(&d, spm::MAX_EXACT_N, 0, 0);
        for (g, w) in got.max_t.iter().zip(nums(pdf)) {
            assert!(rel(*g, w) < 1e-12, "{}: {g} vs {w}", case["name"]);
        }
        seen += 1;
    }
    assert!(seen >= 4);
}
