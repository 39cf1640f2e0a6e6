use super::*;

/// Smooth difference curves: a bump of `height` at node 50 plus
/// subject-specific smooth noise, Q = 101.
fn bumps(n: usize, height: f64) -> Vec<Vec<f64>> {
    (0..n)
        .map(|j| {
            (0..101)
                .map(|k| {
                    let x = k as f64;
                    let bump = height * (-((x - 50.0) / 12.0).powi(2)).exp();
                    let noise = ((x / 9.0) + j as f64 * 1.7).sin() * 0.8 + (j as f64 - 3.0) * 0.1;
                    bump + noise
                })
                .collect()
        })
        .collect()
}

#[test]
fn a_clear_bump_gives_one_positive_cluster_by_both_methods() {
    let d = bumps(8, 4.0);
    for m in [Method::Rft, Method::Permutation] {
        let r = paired(&d, m, 0.05, true).unwrap();
        assert_eq!(r.clusters.len(), 1, "{m:?}: {:?}", r.zstar);
        let c = &r.clusters[0];
        assert_eq!(c.cluster.sign, 1);
        assert!(c.cluster.start < 50.0 && c.cluster.end > 50.0);
        assert!(c.p < 0.05, "{m:?}: p {}", c.p);
    }
    let perm = paired(&d, Method::Permutation, 0.05, true).unwrap();
    assert_eq!(perm.permutations, Some((128, true)));
}

#[test]
fn a_constant_shift_has_the_smallest_permutation_p_spm1d_gives() {
    // every subject shifted the same way: the observed labelling is the
    // most extreme of the 2^(n-1) enumerated; spm1d doubles that share for
    // two tails: 2 / 2^(n-1)
    let n: i32 = 7;
    let d: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            (0..101)
                .map(|k| 1.0 + 0.05 * ((k as f64 / 7.0) + j as f64).sin())
                .collect()
        })
        .collect();
    let r = paired(&d, Method::Permutation, 0.05, true).unwrap();
    assert_eq!(r.clusters.len(), 1);
    let c = &r.clusters[0];
    assert_eq!((c.cluster.start, c.cluster.end), (0.0, 100.0));
    assert_eq!(c.p, 2.0 / 2f64.powi(n - 1));
    let one = paired(&d, Method::Permutation, 0.05, false).unwrap();
    assert_eq!(one.clusters[0].p, 1.0 / 2f64.powi(n - 1));
}

#[test]
fn noise_alone_crosses_nowhere() {
    let d = bumps(6, 0.0);
    for m in [Method::Rft, Method::Permutation] {
        let r = paired(&d, m, 0.05, true).unwrap();
        assert!(r.clusters.is_empty(), "{m:?}");
        assert!(r.zstar > 2.0);
    }
}

#[test]
fn degenerate_inputs_are_named_not_panics() {
    let d = bumps(2, 1.0);
    assert_eq!(
        paired(&d, Method::Rft, 0.05, true),
        Err(Degenerate::TooFew(2))
    );
    let mut d = bumps(5, 1.0);
    d[2][40] = f64::NAN;
    assert_eq!(
        paired(&d, Method::Permutation, 0.05, true),
        Err(Degenerate::NonFinite)
    );
    // a node inside the curve where all differences are equal: not tested
    let mut d = bumps(5, 1.0);
    for r in d.iter_mut() {
        r[10] = 0.0;
    }
    for m in [Method::Rft, Method::Permutation] {
        let e = paired(&d, m, 0.05, true).unwrap_err();
        assert!(
            matches!(&e, Degenerate::FlatNodes { nodes, inside: true, .. } if nodes == &[10]),
            "{e}"
        );
    }
}

/// Issue 34 item 4: degenerate nodes at the ends (a cycle's fixed points,
/// where the differences are rounding noise) are left out: the inference
/// is the one on the nodes between them (whose FWHM, z* and clusters are
/// spm1d's, as the tests against spm1d check), put back on the curve.
#[test]
fn fixed_points_at_the_ends_are_left_out_of_the_test() {
    let inner = bumps(8, 1.5);
    let q = inner[0].len();
    let padded: Vec<Vec<f64>> = inner
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let noise = 1e-15 * (i as f64 - 3.5);
            let mut row = vec![noise, 2.0 * noise];
            row.extend(r);
            row.push(noise);
            row
        })
        .collect();
    for m in [Method::Rft, Method::Permutation] {
        let want = paired(&inner, m, 0.05, true).unwrap();
        let got = paired(&padded, m, 0.05, true).unwrap();
        assert_eq!(got.excluded, vec![0, 1, q + 2]);
        assert_eq!(got.fwhm, want.fwhm);
        assert_eq!(got.zstar, want.zstar);
        assert!(got.t[0].is_nan() && got.t[q + 2].is_nan());
        assert_eq!(&got.t[2..q + 2], &want.t[..]);
        assert_eq!(got.clusters.len(), want.clusters.len());
        for (g, w) in got.clusters.iter().zip(&want.clusters) {
            assert_eq!(g.p, w.p);
            assert!((g.cluster.start - w.cluster.start - 2.0).abs() < 1e-12);
            assert_eq!(g.cluster.peak, w.cluster.peak + 2);
        }
    }
    // without the exclusion the fixed points ruin the smoothness estimate
    let w = crate::stats::spm::field::fwhm(&padded);
    assert!(w < 1e-3, "{w}");
}

#[test]
fn effect_curves_by_hand() {
    let d = vec![vec![1.0], vec![2.0], vec![3.0]];
    let e = effect(&d, 0.95);
    assert_eq!(e.mean, vec![2.0]);
    assert_eq!(e.dz, vec![2.0]);
    // scipy.stats.t.ppf(0.975, 2) = 4.302652729749462
    let half = 4.302652729749462 / 3f64.sqrt();
    assert!((e.ci_high[0] - (2.0 + half)).abs() < 1e-14);
}

#[test]
fn above_sixteen_subjects_a_fixed_sample_of_flips_is_drawn() {
    let d = bumps(17, 3.0);
    let a = paired(&d, Method::Permutation, 0.05, true).unwrap();
    assert_eq!(a.permutations, Some((RANDOM_FLIPS, false)));
    // the same draws every time: the same threshold and clusters
    let b = paired(&d, Method::Permutation, 0.05, true).unwrap();
    assert_eq!(a, b);
    let bump = a
        .clusters
        .iter()
        .find(|c| c.cluster.start < 50.0 && c.cluster.end > 50.0)
        .expect("the bump is found");
    // the p floor is 1/draws, doubled for two tails
    assert!(bump.p >= 2.0 / RANDOM_FLIPS as f64 && bump.p < 0.05);
}
