//! The one-sample t field of paired differences, its smoothness, and the
//! supra-threshold clusters, each computed as spm1d 0.4 does.
//!
//! - t at node q: `mean / sqrt(s² / J + eps)` (spm1d's GLM adds numpy's eps
//!   so that a node of zero variance gives a finite t).
//! - FWHM from the residuals `e = d - mean`: the node gradient (numpy's
//!   `gradient`: central differences inside, one-sided at the two ends),
//!   `v_q = Σ_j g² / (Σ_j e² + eps)`, FWHM = `1 / mean_q sqrt(v_q / 4 ln 2)`.
//! - Resels for node-based sampling of one unbroken field of Q nodes:
//!   `[1, (Q - 1) / FWHM]`.
//! - A cluster is a run of nodes with `sign · t >= u`; an end inside the field
//!   is moved to where the line between the last node in and the first node
//!   out crosses u (similar triangles), so a cluster's extent is
//!   `end - start` in node units (at least 1). Its height h is the least
//!   `sign · t` over its points, the crossings (= u) included.

use super::rft::EPS;

/// A supra-threshold cluster.
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    /// `+1` for t ≥ z*, `-1` for t ≤ −z*.
    pub sign: i8,
    /// Start and end, interpolated, in nodes (0..Q-1).
    pub start: f64,
    /// End.
    pub end: f64,
    /// `end - start`, at least 1.
    pub extent: f64,
    /// Least `sign · t` over the cluster's points.
    pub h: f64,
    /// Weighted centre `Σ x t / Σ t` (spm1d orders clusters by it).
    pub centroid: f64,
    /// The points: positions and signed t (crossings included).
    pub xs: Vec<f64>,
    /// Signed t at `xs`.
    pub zs: Vec<f64>,
    /// Index of the node of largest |t| in the cluster.
    pub peak: usize,
}

/// Per node, the mean of the rows of `d` and the residual sum of squares.
fn mean_and_ss(d: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let (j, q) = (d.len() as f64, d[0].len());
    let mut m = vec![0.0; q];
    for row in d {
        for (a, &v) in m.iter_mut().zip(row) {
            *a += v;
        }
    }
    m.iter_mut().for_each(|a| *a /= j);
    let mut ss = vec![0.0; q];
    for row in d {
        for ((s, &v), &mu) in ss.iter_mut().zip(row).zip(&m) {
            *s += (v - mu) * (v - mu);
        }
    }
    (m, ss)
}

/// Per node, the sum of squared residuals of the rows of `d`.
pub fn residual_ss(d: &[Vec<f64>]) -> Vec<f64> {
    mean_and_ss(d).1
}

/// The t field of the rows of `d` (J ≥ 2 rows of Q ≥ 2 nodes), with
/// spm1d's `+ eps` under the root when `with_eps`.
pub fn t_field(d: &[Vec<f64>], with_eps: bool) -> Vec<f64> {
    let j = d.len() as f64;
    let (m, ss) = mean_and_ss(d);
    let e = if with_eps { EPS } else { 0.0 };
    m.iter()
        .zip(&ss)
        .map(|(&mu, &s)| mu / (s / (j - 1.0) / j + e).sqrt())
        .collect()
}

/// The FWHM, in nodes, that spm1d estimates from the residuals of `d`.
pub fn fwhm(d: &[Vec<f64>]) -> f64 {
    let q = d[0].len();
    let (m, ss) = mean_and_ss(d);
    let mut g2 = vec![0.0; q];
    for row in d {
        let e = |i: usize| row[i] - m[i];
        for (i, g) in g2.iter_mut().enumerate() {
            let grad = match i {
                0 => e(1) - e(0),
                _ if i == q - 1 => e(q - 1) - e(q - 2),
                _ => 0.5 * (e(i + 1) - e(i - 1)),
            };
            *g += grad * grad;
        }
    }
    let four_ln2 = 4.0 * std::f64::consts::LN_2;
    let per_node: Vec<f64> = g2
        .iter()
        .zip(&ss)
        .map(|(&g, &s)| (g / (s + EPS) / four_ln2).sqrt())
        .filter(|v| !v.is_nan())
        .collect();
    per_node.len() as f64 / per_node.iter().sum::<f64>()
}

/// The clusters of `t` above `u` (and below `-u` when `two_tailed`), in
/// spm1d's order: by centroid when there are both signs.
pub fn clusters(t: &[f64], u: f64, two_tailed: bool) -> Vec<Cluster> {
    let mut out = signed_clusters(t, u, 1);
    if two_tailed {
        out.extend(signed_clusters(t, u, -1));
        out.sort_by(|a, b| a.centroid.total_cmp(&b.centroid));
    }
    out
}

/// The runs of `sign · t >= u`.
fn signed_clusters(t: &[f64], u: f64, sign: i8) -> Vec<Cluster> {
    let s = f64::from(sign);
    let z: Vec<f64> = t.iter().map(|v| s * v).collect();
    let q = z.len();
    let mut out = Vec::new();
    let mut i = 0;
    while i < q {
        if !(z[i] >= u) {
            i += 1;
            continue;
        }
        let i0 = i;
        while i < q && z[i] >= u {
            i += 1;
        }
        out.push(cluster(&z, i0, i - 1, u, sign));
    }
    out
}

/// The cluster of nodes `i0..=i1` of `z` (= sign · t).
fn cluster(z: &[f64], i0: usize, i1: usize, u: f64, sign: i8) -> Cluster {
    let q = z.len();
    let mut xs: Vec<f64> = (i0..=i1).map(|i| i as f64).collect();
    let mut zs: Vec<f64> = z[i0..=i1].to_vec();
    if i0 > 0 && !z[i0 - 1].is_nan() {
        let (z0, z1) = (z[i0 - 1], z[i0]);
        xs.insert(0, i0 as f64 - (z1 - u) / (z1 - z0));
        zs.insert(0, u);
    }
    if i1 < q - 1 && !z[i1 + 1].is_nan() {
        let (z0, z1) = (z[i1], z[i1 + 1]);
        xs.push(i1 as f64 + (z0 - u) / (z0 - z1));
        zs.push(u);
    }
    let (start, end) = (xs[0], xs[xs.len() - 1]);
    let extent = if end - start == 0.0 { 1.0 } else { end - start };
    let h = zs.iter().copied().fold(f64::INFINITY, f64::min);
    let s = f64::from(sign);
    let signed: Vec<f64> = zs.iter().map(|v| s * v).collect();
    let centroid =
        xs.iter().zip(&signed).map(|(x, v)| x * v).sum::<f64>() / signed.iter().sum::<f64>();
    let peak = (i0..=i1)
        .max_by(|&a, &b| z[a].total_cmp(&z[b]))
        .unwrap_or(i0);
    Cluster {
        sign,
        start,
        end,
        extent,
        h,
        centroid,
        xs,
        zs: signed,
        peak,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossings_are_interpolated_and_edges_kept() {
        let t = [0.0, 1.0, 3.0, 3.0, 1.0, 2.5, 4.0];
        let c = clusters(&t, 2.0, false);
        assert_eq!(c.len(), 2);
        assert!((c[0].start - 1.5).abs() < 1e-15 && (c[0].end - 3.5).abs() < 1e-15);
        assert_eq!(c[0].h, 2.0);
        // the second touches the field's end: no crossing there
        assert!((c[1].start - (4.0 + 1.0 / 1.5)).abs() < 1e-15);
        assert_eq!(c[1].end, 6.0);
        assert_eq!(c[1].peak, 6);
        let both = clusters(&[-3.0, 0.0, 3.0], 2.0, true);
        assert_eq!(both.iter().map(|c| c.sign).collect::<Vec<_>>(), vec![-1, 1]);
    }

    #[test]
    fn t_of_a_known_sample() {
        // differences 1, 2, 3: mean 2, s = 1, t = 2 / (1 / sqrt 3)
        let d = vec![vec![1.0, 0.0], vec![2.0, 0.0], vec![3.0, 0.0]];
        let t = t_field(&d, false);
        assert!((t[0] - 2.0 * 3f64.sqrt()).abs() < 1e-14);
        assert!(t[1].is_nan());
        assert_eq!(t_field(&d, true)[1], 0.0);
    }
}
