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
    // a node where all differences are equal is counted, and the field stays finite
    let mut d = bumps(5, 1.0);
    for r in d.iter_mut() {
        r[10] = 0.0;
    }
    for m in [Method::Rft, Method::Permutation] {
        let r = paired(&d, m, 0.05, true).unwrap();
        assert_eq!(r.flat_nodes, 1);
        assert_eq!(r.t[10], 0.0);
        assert!(r.zstar.is_finite());
    }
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
