//! Statistical parametric mapping of paired curves (exo − no exo), as
//! spm1d 0.4 (Pataky 2012; Pataky, Vanrenterghem & Robinson 2015):
//! [`Method::Rft`] is `spm1d.stats.ttest_paired(a, b).inference(alpha,
//! two_tailed, interp=True)` (random field theory, [`rft`]),
//! [`Method::Permutation`] is `spm1d.stats.nonparam.ttest_paired(a, b)
//! .inference(alpha, two_tailed, iterations=-1)` (every sign flip,
//! [`perm`]). Both read the same t field and cluster geometry ([`field`]).
//!
//! Conventions: rows of `d` are subjects' difference curves (exo − no exo),
//! all of one length Q (the cycle's points, node k = k % of the cycle when
//! Q = 101); a cluster's `start`/`end` are in nodes. Inputs with fewer than
//! three subjects or with a non-finite value are refused ([`Degenerate`]).
//!
//! Degenerate nodes: where the SD of the differences is below
//! [`FLAT_FLOOR`] of the median node's SD (a cycle's fixed points: the
//! angle that defines the cycle equals its threshold at 0 and 100 % of
//! every cycle, so its differences there are rounding noise), spm1d's t is
//! noise over noise (or `mean / sqrt(eps)`) and the RFT smoothness estimate
//! collapses (FWHM ~1e-5 instead of 10–20 nodes). Such nodes at the start
//! and the end of the curve are excluded from the field, the smoothness
//! and the threshold (the test runs on the nodes between them; the t field
//! is NaN there; [`Inference::excluded`] lists them); degenerate nodes
//! inside the curve, or more than [`MAX_FLAT_SHARE`] of the nodes, leave
//! the curve untested ([`Degenerate::FlatNodes`]).

pub mod config;
pub mod field;
pub mod perm;
pub mod rft;

use serde::{Deserialize, Serialize};

pub use config::SpmCfg;
pub use field::Cluster;

/// How an SPM{t} is thresholded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Random field theory (smooth Gaussian fields).
    Rft,
    /// Sign-flip permutation (no smoothness assumption).
    Permutation,
}

impl Method {
    /// The name in tables and pipelines.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rft => "rft",
            Method::Permutation => "permutation",
        }
    }
}

/// Above this many subjects the permutation test draws [`RANDOM_FLIPS`]
/// sign vectors from [`SEED`] instead of enumerating 2^(n−1).
pub const MAX_EXACT_N: usize = 16;
/// Sign vectors drawn above [`MAX_EXACT_N`] subjects.
pub const RANDOM_FLIPS: usize = 10_000;
/// Seed of those draws (SplitMix64).
pub const SEED: u64 = 0x5350_4D31_4421;

/// A node is degenerate where the SD of the differences is below this
/// share of the median node's SD.
pub const FLAT_FLOOR: f64 = 1e-6;
/// A curve with more than this share of degenerate nodes is not tested.
pub const MAX_FLAT_SHARE: f64 = 0.2;

/// Why an SPM was not computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Degenerate {
    /// Fewer than 3 subjects: no variance estimate worth a field.
    #[error("{0} subjects with both conditions; SPM needs at least 3")]
    TooFew(usize),
    /// A curve with NaN or infinity.
    #[error("a difference curve holds a value that is not finite")]
    NonFinite,
    /// Degenerate nodes inside the curve, or too many of them.
    #[error(
        "at {} of {q} points the differences do not vary (SD below {FLAT_FLOOR:e} of the median point's: {}){}; not tested",
        nodes.len(),
        crate::format::ranges(nodes),
        if *inside { ", some inside the cycle" } else { "" }
    )]
    FlatNodes {
        /// The degenerate nodes.
        nodes: Vec<usize>,
        /// The curve's nodes.
        q: usize,
        /// Whether some lie inside the curve (not at its ends).
        inside: bool,
    },
    /// Too few sign flips for α: spm1d refuses α < 1/2^n.
    #[error(
        "the {flips} sign flips of {n} subjects cannot reach α = {alpha} (the permutation test needs α ≥ 1/2^n: n ≥ 5 at α = 0.05)"
    )]
    TooFewFlips {
        /// Subjects.
        n: usize,
        /// 2^n.
        flips: u64,
        /// The α asked for.
        alpha: f64,
    },
}

/// A cluster with its p.
#[derive(Debug, Clone, PartialEq)]
pub struct ClusterP {
    /// Where it is.
    pub cluster: Cluster,
    /// Its p (corrected).
    pub p: f64,
    /// The permutation metric (integral above z*); `None` for RFT.
    pub metric: Option<f64>,
}

/// One SPM{t} and its inference.
#[derive(Debug, Clone, PartialEq)]
pub struct Inference {
    /// How it was thresholded.
    pub method: Method,
    /// Type I error rate.
    pub alpha: f64,
    /// Both signs tested.
    pub two_tailed: bool,
    /// Subjects.
    pub n: usize,
    /// The t field.
    pub t: Vec<f64>,
    /// Estimated smoothness, nodes (RFT).
    pub fwhm: Option<f64>,
    /// Critical threshold.
    pub zstar: f64,
    /// Clusters, left to right.
    pub clusters: Vec<ClusterP>,
    /// Set-level p (RFT, when any cluster).
    pub p_set: Option<f64>,
    /// Permutations used, and whether they were all of them.
    pub permutations: Option<(usize, bool)>,
    /// The degenerate nodes at the curve's ends left out of the test
    /// (their t is NaN).
    pub excluded: Vec<usize>,
}

/// Refuse too few subjects or a non-finite value; the nodes to test: all
/// but the degenerate ones at the ends, or [`Degenerate::FlatNodes`].
fn check(d: &[Vec<f64>]) -> Result<std::ops::Range<usize>, Degenerate> {
    if d.len() < 3 {
        return Err(Degenerate::TooFew(d.len()));
    }
    if d.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Degenerate::NonFinite);
    }
    let q = d[0].len();
    let flat = flat_nodes(d);
    let lead = (0..q).take_while(|k| flat.contains(k)).count();
    let trail = (0..q)
        .rev()
        .take_while(|k| flat.contains(k))
        .count()
        .min(q - lead);
    let inside = flat.len() > lead + trail;
    if inside || flat.len() as f64 > MAX_FLAT_SHARE * q as f64 || q - lead - trail < 2 {
        return Err(Degenerate::FlatNodes {
            nodes: flat,
            q,
            inside,
        });
    }
    Ok(lead..q - trail)
}

/// The nodes where the SD of the differences is below [`FLAT_FLOOR`] of
/// the median node's SD (every node where they all equal, when the median
/// is 0).
pub fn flat_nodes(d: &[Vec<f64>]) -> Vec<usize> {
    let ss = field::residual_ss(d);
    let mut sorted = ss.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let floor = FLAT_FLOOR * FLAT_FLOOR * median;
    (0..ss.len()).filter(|&k| ss[k] <= floor).collect()
}

/// The SPM{t} of the difference curves `d` by `method`.
pub fn paired(
    d: &[Vec<f64>],
    method: Method,
    alpha: f64,
    two_tailed: bool,
) -> Result<Inference, Degenerate> {
    let keep = check(d)?;
    let n = d.len();
    if method == Method::Permutation && n <= MAX_EXACT_N && alpha < 1.0 / 2f64.powi(n as i32) {
        return Err(Degenerate::TooFewFlips {
            n,
            flips: 1 << n,
            alpha,
        });
    }
    let q = d[0].len();
    let inner: Vec<Vec<f64>> = d.iter().map(|r| r[keep.clone()].to_vec()).collect();
    let mut r = match method {
        Method::Rft => rft_inference(&inner, alpha, two_tailed),
        Method::Permutation => perm_inference(&inner, alpha, two_tailed),
    };
    if keep.len() < q {
        shift(&mut r, keep.start, q);
        r.excluded = (0..keep.start).chain(keep.end..q).collect();
    }
    Ok(r)
}

/// Put an inference on the inner nodes `from..` back on the curve's `q`
/// nodes: the field NaN outside, the clusters' positions shifted.
fn shift(r: &mut Inference, from: usize, q: usize) {
    let mut t = vec![f64::NAN; q];
    t[from..from + r.t.len()].copy_from_slice(&r.t);
    r.t = t;
    let dx = from as f64;
    for c in &mut r.clusters {
        let c = &mut c.cluster;
        c.start += dx;
        c.end += dx;
        c.centroid += dx;
        c.peak += from;
        c.xs.iter_mut().for_each(|x| *x += dx);
    }
}

fn rft_inference(d: &[Vec<f64>], alpha: f64, two_tailed: bool) -> Inference {
    let (n, q) = (d.len(), d[0].len());
    let t = field::t_field(d, true);
    let w = field::fwhm(d);
    let df = (n - 1) as f64;
    let region = rft::Region {
        resels: [1.0, (q - 1) as f64 / w],
        nodes: q as f64,
    };
    let a = if two_tailed { alpha / 2.0 } else { alpha };
    let zstar = rft::zstar(a, df, region);
    let tails = |p: f64| if two_tailed { (2.0 * p).min(1.0) } else { p };
    let clusters: Vec<ClusterP> = field::clusters(&t, zstar, two_tailed)
        .into_iter()
        .map(|c| {
            let p = tails(rft::p_rft(1.0, c.extent / w, c.h, df, region));
            ClusterP {
                cluster: c,
                p,
                metric: None,
            }
        })
        .collect();
    let p_set = (!clusters.is_empty()).then(|| {
        let k = clusters
            .iter()
            .map(|c| c.cluster.extent / w)
            .fold(f64::INFINITY, f64::min);
        tails(rft::p_rft(clusters.len() as f64, k, zstar, df, region))
    });
    Inference {
        method: Method::Rft,
        alpha,
        two_tailed,
        n,
        t,
        fwhm: Some(w),
        zstar,
        clusters,
        p_set,
        permutations: None,
        excluded: Vec::new(),
    }
}

fn perm_inference(d: &[Vec<f64>], alpha: f64, two_tailed: bool) -> Inference {
    let n = d.len();
    let t = field::t_field(d, true);
    let perms = perm::permute(d, MAX_EXACT_N, RANDOM_FLIPS, SEED);
    let zstar = perm::percentile(&perms.max_t, 1.0 - alpha);
    let pdf = perms.cluster_pdf(zstar);
    let clusters = field::clusters(&t, zstar, two_tailed)
        .into_iter()
        .map(|c| {
            let m = perm::cluster_metric(&c, zstar);
            ClusterP {
                p: perm::cluster_p(m, &pdf, perms.n_perm, alpha, two_tailed),
                cluster: c,
                metric: Some(m),
            }
        })
        .collect();
    let exact = n <= MAX_EXACT_N;
    Inference {
        method: Method::Permutation,
        alpha,
        two_tailed,
        n,
        t,
        fwhm: None,
        zstar,
        clusters,
        p_set: None,
        permutations: Some((perms.max_t.len(), exact)),
        excluded: Vec::new(),
    }
}

/// The mean difference curve with its pointwise CI and the d_z curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Effect {
    /// Mean of exo − no exo per node.
    pub mean: Vec<f64>,
    /// Lower CI bound (t quantile, n − 1 df).
    pub ci_low: Vec<f64>,
    /// Upper CI bound.
    pub ci_high: Vec<f64>,
    /// Mean / SD of the differences (ddof = 1): Cohen's d_z.
    pub dz: Vec<f64>,
}

/// [`Effect`] of the difference curves `d` (n ≥ 2) at `level` (e.g. 0.95).
pub fn effect(d: &[Vec<f64>], level: f64) -> Effect {
    let n = d.len() as f64;
    let q = d.first().map_or(0, Vec::len);
    let tq = if n >= 2.0 {
        super::ttest::t_upper_quantile((1.0 - level) / 2.0, n - 1.0)
    } else {
        f64::NAN
    };
    let mut e = Effect {
        mean: Vec::with_capacity(q),
        ci_low: Vec::with_capacity(q),
        ci_high: Vec::with_capacity(q),
        dz: Vec::with_capacity(q),
    };
    for k in 0..q {
        let col: Vec<f64> = d.iter().map(|r| r[k]).collect();
        let m = super::describe::mean(&col);
        let s = super::describe::sd(&col);
        let half = tq * s / n.sqrt();
        e.mean.push(m);
        e.ci_low.push(m - half);
        e.ci_high.push(m + half);
        e.dz.push(m / s);
    }
    e
}

#[cfg(test)]
mod tests;
