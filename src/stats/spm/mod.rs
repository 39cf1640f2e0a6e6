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
//! three subjects or with a non-finite value are refused ([`Degenerate`]);
//! nodes where every difference is equal are counted
//! ([`Inference::flat_nodes`]): there spm1d's t is 0 (all equal to 0) or
//! huge (`mean / sqrt(eps)`), and the caller says so.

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

/// Why an SPM was not computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Degenerate {
    /// Fewer than 3 subjects: no variance estimate worth a field.
    #[error("{0} subjects with both conditions; SPM needs at least 3")]
    TooFew(usize),
    /// A curve with NaN or infinity.
    #[error("a difference curve holds a value that is not finite")]
    NonFinite,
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
    /// Nodes where the differences (almost) do not vary: their SD below
    /// 1e-12 of the largest node's.
    pub flat_nodes: usize,
}

/// Refuse too few subjects or a non-finite value; count the nodes where
/// the differences (almost) do not vary: their SD below 1e-12 of the
/// largest node's (at a cycle's fixed points, e.g. the angle that defines
/// the cycle at 0 and 100 %). There the RFT smoothness estimate divides by
/// ~0 and collapses.
fn check(d: &[Vec<f64>]) -> Result<usize, Degenerate> {
    if d.len() < 3 {
        return Err(Degenerate::TooFew(d.len()));
    }
    if d.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Degenerate::NonFinite);
    }
    let ss = field::residual_ss(d);
    let top = ss.iter().copied().fold(0.0f64, f64::max);
    Ok(ss.iter().filter(|&&s| s <= 1e-24 * top).count())
}

/// The SPM{t} of the difference curves `d` by `method`.
pub fn paired(
    d: &[Vec<f64>],
    method: Method,
    alpha: f64,
    two_tailed: bool,
) -> Result<Inference, Degenerate> {
    let flat_nodes = check(d)?;
    let n = d.len();
    if method == Method::Permutation && n <= MAX_EXACT_N && alpha < 1.0 / 2f64.powi(n as i32) {
        return Err(Degenerate::TooFewFlips {
            n,
            flips: 1 << n,
            alpha,
        });
    }
    let mut r = match method {
        Method::Rft => rft_inference(d, alpha, two_tailed),
        Method::Permutation => perm_inference(d, alpha, two_tailed),
    };
    r.flat_nodes = flat_nodes;
    Ok(r)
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
        flat_nodes: 0,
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
        flat_nodes: 0,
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
