#!/usr/bin/env python3
"""Reference vectors for spinelab's 1D SPM (paired t test) from spm1d 0.4.

    python3 tools/spm_ref.py > fixtures/ref/spm.json

Builds seven paired data sets (exo = `a`, no exo = `b`, J subjects x 101
nodes) from fixed numpy default_rng seeds, smoothing white noise with a
Gaussian kernel (spm1d.util.smooth on a padded field, then cropped so the
fields are not circular). For each set it runs, with alpha = 0.05 and a
two-tailed test,

  * random field theory:  spm1d.stats.ttest_paired(a, b).inference(
        alpha, two_tailed=True, interp=True)
  * permutation:          spm1d.stats.nonparam.ttest_paired(a, b).inference(
        alpha, two_tailed=True, iterations=-1)   (every sign flip)

and records the t field, df, FWHM, resel counts, critical thresholds,
set-level p and each suprathreshold cluster (interpolated endpoints in node
units 0..100, extent, height, sign, centroid, p and, for the permutation
test, the cluster metric). For n <= 8 the permutation distributions are
written too. The top-level "notes" field says how spm1d computes each of
these numbers (read from its source); the Rust code has to follow them.

Run by hand (pip install spm1d==0.4.55 numpy scipy); the test suite only
reads the JSON. The output is the same on every run for the same library
versions. Warnings and exceptions raised by spm1d are recorded in the case
("warnings" / "error") instead of dropping it.
"""
import json
import math
import sys
import warnings

import numpy as np
import scipy
import spm1d

Q = 101
ALPHA = 0.05
X = np.arange(Q, dtype=float)

NOTES = """\
spm1d 0.4.55, paired t test = one-sample t test on d = a - b (a = exo, b = no exo).

RFT (spm1d.stats.ttest_paired -> stats.t.glm, inference in stats/_spm.py):
- t = mean(d) / sqrt(s2 * 1/J + eps), s2 = sum(residual^2)/(J-1), residuals e = d - mean(d) (mean via pinv of a column of ones), eps = 2.220446049250313e-16 (numpy float eps, added to the variance term). df = (1, J-1); the "df" here is df[1] = J-1.
- FWHM (rft1d.geom.estimate_fwhm on the J x Q residuals): ssq = sum_j e^2 per node; dx = second output of np.gradient(e) (derivative along nodes: central differences (e[q+1]-e[q-1])/2 inside, one-sided e[1]-e[0] and e[Q-1]-e[Q-2] at the two ends); v = sum_j dx^2 / (ssq + eps); nodes where v is NaN are dropped; reselsPerNode = sqrt(v / (4 ln 2)); FWHM = 1 / mean(reselsPerNode) (mean of the square roots, not root of the mean).
- Resels (rft1d.geom.resel_counts, node based, no ROI): [number of unbroken segments, (nNodes - segments)/FWHM] = [1, (Q-1)/FWHM] = [1, 100/FWHM].
- z* (rft1d.t.isf_resels -> rft1d.prob.isf): alpha is halved for two tailed (a = alpha/2 = 0.025). Solve P(z) = a with P from rft1d.prob.rft(c=1, k=0, 'T', z, df, resels, Q=nNodes) (withBonf=True is the default in _SPM.inference): EC0 = 1 - tcdf(z, v), EC1 = sqrt(4 ln 2)/(2 pi) * (1 + z^2/v)^((1-v)/2), each floored at eps (max(ec, eps), 'spm12' version); Ec = R0*EC0 + R1*EC1; P = 1 - exp(-(Ec + eps)) (Poisson clumping with c=1, k=0 so the extent term is 1); then P = min(P, Q * tsf(z, v)) (Bonferroni, c=1 and k=0 only) and P = max(P, tsf(z, v)) (never below the 0D p). The root is found with scipy.optimize.fmin (Nelder-Mead) on (P(z)-a)^2, xtol=1e-9, starting from z0 = t.isf(a/sum(resels), v); in these cases z* agrees with an exact root (brentq) to ~4e-11 relative.
- Clusters (_SPM._cluster_geom): nodes with t >= z* (positive) and, two tailed, -t >= z* (negative), labelled into runs. Each run is interpolated to the threshold by similar triangles on each side that is not the field end: left x0 = i0 - (z[i0]-u)/(z[i0]-z[i0-1]), right x1 = i1 + (z[i1]-u)/(z[i1]-z[i1+1]) (z = sign*t, u = z*); an end at node 0 or 100 stays exactly at the node. endpoints = (x0, x1); extent = x1 - x0 (interp=True). With interp=False the endpoints become (ceil(x0), floor(x1)) as integers and extent = their difference (minimum 1), so interp DOES change extents (and p); all values here use interp=True. Positive clusters are listed first then negative, and, when there is more than one, re-sorted by centroid x.
- centroid = (sum(x*z)/sum(z), mean(z)) over the cluster's points including the interpolated end points (z signed, at the threshold +-u there).
- h (cluster height used for p) = min(sign*z) over the same points, i.e. exactly z* whenever an end was interpolated; only a cluster touching both field ends would have h > z*.
- Cluster p (Cluster.inference -> rft1d.t.p_cluster_resels -> rft1d.prob.rft(c=1, k, 'T', u=h, df, resels, Q)): k = extentR = extent / FWHM (extent in resels, not nodes). Ec as above at height h; Ek = EC0*R1 / (R1*EC1) = EC0/EC1; with D = 1: beta = (Gamma(1.5)/Ek)^2, p_k = exp(-beta * k^2); P = 1 - exp(-(Ec + eps) * p_k) (P = 0 if p_k == 0). No Bonferroni/0D replacement because k > 0. Two tailed: p = min(1, 2P).
- p_set (rft1d.t.p_set_resels): rft(c = number of clusters, k = smallest extentR, u = z*): P = 1 - PoissonCDF(c-1, (Ec + eps)*p_k); two tailed min(1, 2P); 1.0 when there is no cluster.

Permutation (spm1d.stats.nonparam.ttest_paired -> ttest(d, mu=0); stats/nonparam/_snpm.py, mgr.py, metrics.py, _clusters.py):
- t = mean(s*d) / (std(s*d, ddof=1)/sqrt(J)) per node, without the eps of the RFT t (differs from the RFT t only in the last bits).
- Sign flips: itertools.product((1,-1), repeat=J); two tailed with iterations=-1 uses only the first half (i < 2^J/2), i.e. all flips with subject 0 at +1 (includes the identity); nperm = 2^(J-1).
- Primary distribution Z = max over nodes of |t| for each flip (two tailed). z* = np.percentile(Z, 100*(1-alpha), method='linear') (alpha NOT halved for two tailed): sorted Z, position (1-alpha)*(nperm-1), linear interpolation between the two neighbours. Ties need no special handling.
- Observed clusters: built exactly as the RFT clusters (same interpolation, endpoints, extent, h, centroid, ordering) with u = z*.
- Cluster metric: MaxClusterIntegral (default cluster_metric). Secondary distribution Z2: for each flip, the SIGNED t field (not |t|), runs of nodes with t > z* (strict, positive only), metric per run = np.trapezoid(t[run] - z*) with unit spacing over the run's nodes only (no interpolation; a single-node run gives t - z*); max over runs, 0 if no run.
- Observed cluster metric: np.trapezoid(z - u) over the cluster's points INCLUDING the interpolated end points (values at the threshold), still with unit spacing (dx = 1, the fractional x positions are ignored); for a negative cluster the result is negative and is multiplied by -1 (two tailed). So with both ends interpolated the metric = sum over the cluster's nodes of (|t| - z*), whereas the same run in Z2 gets the trapezoid over the nodes only (end nodes at half weight).
- Cluster p: P = mean(Z2 >= metric); P = min(alpha, max(P, 1/nPermUnique)) with nPermUnique = 2^J (all flips, not the 2^(J-1) used); then, two tailed, p = min(alpha, 2P). So a cluster p never exceeds alpha (a suprathreshold cluster is always reported significant at alpha) and its minimum is 2/2^J = 1/2^(J-1).
- No set-level p for the permutation test. spm1d refuses iterations=-1 when 2^J > 10000 (J >= 14) unless force_iterations=True, and requires alpha >= 1/2^J.
"""


def smooth_fields(rng, J, fwhm, sd=1.0):
    """J smooth Gaussian fields of Q nodes, unit-ish variance times sd."""
    pad = int(math.ceil(3 * fwhm))
    w = rng.standard_normal((J, Q + 2 * pad))
    y = spm1d.util.smooth(w, fwhm=fwhm)[:, pad:pad + Q]
    s = fwhm / math.sqrt(8 * math.log(2))
    return sd * y * math.sqrt(2 * math.sqrt(math.pi) * s)  # kernel L2 norm


def bump(centre, width, amp):
    return amp * np.exp(-0.5 * ((X - centre) / width) ** 2)


def base_curves(rng, J, fwhm=25.0):
    """No-exo curves: a common gait-like shape plus smooth subject noise."""
    mean = 10 * np.sin(np.pi * X / 100) + 3 * np.sin(2 * np.pi * X / 100)
    return mean + smooth_fields(rng, J, fwhm, sd=2.0)


def case_smooth_cluster():
    rng = np.random.default_rng(101)
    J = 8
    b = base_curves(rng, J)
    a = b + bump(50, 12, 1.2) + smooth_fields(rng, J, 20, sd=1.0)
    return ("smooth_cluster",
            "n=8, FWHM~20 smooth noise in the differences, positive Gaussian "
            "bump (amp 1.2, sd 12 nodes) at node 50: one positive cluster "
            "in the middle (about nodes 46-59)", a, b)


def case_rough_two_clusters():
    rng = np.random.default_rng(202)
    J = 10
    b = base_curves(rng, J)
    a = (b + bump(28, 5, 2.2) + bump(72, 5, -2.2)
         + smooth_fields(rng, J, 8, sd=1.0))
    return ("rough_two_clusters",
            "n=10, FWHM~8 noise in the differences, positive bump at node 28 "
            "and negative bump at node 72 (amp 2.2, sd 5 nodes): one "
            "positive and one negative cluster", a, b)


def case_no_cluster():
    rng = np.random.default_rng(303)
    J = 6
    b = base_curves(rng, J)
    a = b + smooth_fields(rng, J, 15, sd=1.0)
    return ("no_cluster",
            "n=6, pure FWHM~15 noise in the differences, no effect: nothing "
            "crosses either threshold", a, b)


def case_edge_cluster():
    rng = np.random.default_rng(404)
    J = 12
    b = base_curves(rng, J)
    a = b + bump(0, 9, 1.5) + smooth_fields(rng, J, 12, sd=1.0)
    return ("edge_cluster",
            "n=12, FWHM~12 noise, positive half-bump centred on node 0 (amp "
            "1.5, sd 9 nodes): a cluster starting exactly at the field end",
            a, b)


def case_small_n5():
    rng = np.random.default_rng(505)
    J = 5
    b = base_curves(rng, J)
    a = b + bump(55, 10, 2.2) + smooth_fields(rng, J, 15, sd=1.0)
    return ("small_n5",
            "n=5, FWHM~15 noise, moderate positive bump (amp 2.2, sd 10) at "
            "node 55; the permutation test has 2^5 = 32 flips (16 used two "
            "tailed)", a, b)


def case_constant_shift():
    rng = np.random.default_rng(606)
    J = 7
    b = base_curves(rng, J)
    d = (1.0 + 0.3 * np.sin(2 * np.pi * X / 100)
         + smooth_fields(rng, J, 15, sd=0.1))
    a = b + d
    return ("constant_shift",
            "n=7, a = b + (1 + 0.3 sin(2 pi x/100) + FWHM~15 noise of sd "
            "0.1): every difference positive at every node, so the identity "
            "labelling has the largest |t| everywhere and the whole field is "
            "one cluster", a, b)


def case_ties():
    rng = np.random.default_rng(707)
    J = 6
    b = base_curves(rng, J)
    a = b + bump(50, 10, 1.0) + smooth_fields(rng, J, 15, sd=1.0)
    a[1], b[1] = a[0], b[0]  # subject 1 is an exact copy of subject 0
    return ("ties",
            "n=6, FWHM~15 noise, positive bump (amp 1.0, sd 10) at node 50; "
            "subject 1 is a bitwise copy of subject 0 (a and b), so sign "
            "flips (+,-,s2..s5) and (+,-,-s2..-s5) give bitwise identical "
            "|t| fields: exact ties in the max-|t| distribution", a, b)


CASES = [case_smooth_cluster, case_rough_two_clusters, case_no_cluster,
         case_edge_cluster, case_small_n5, case_constant_shift, case_ties]


def fl(x):
    x = float(x)
    if math.isnan(x) or math.isinf(x):
        return repr(x)  # JSON has no NaN/inf; keep them visible as strings
    return x


def fl_list(v):
    return [fl(x) for x in np.asarray(v, dtype=float).ravel()]


def cluster_dict(c, nonparam):
    x0, x1 = c.endpoints
    out = {
        "start": fl(x0),
        "end": fl(x1),
        "extent": fl(c.extent),
        "p": fl(c.P),
        "h": fl(c.h),
        "threshold": fl(c.threshold),
        "sign": int(c.csign),
        "centroid": fl_list(c.centroid),
    }
    if nonparam:
        out["metric"] = fl(c.metric_value)
        out["metric_label"] = c.metric_label
    else:
        out["extent_resels"] = fl(c.extentR)
    return out


def run_rft(a, b):
    t = spm1d.stats.ttest_paired(a, b)
    ti = t.inference(ALPHA, two_tailed=True, interp=True)
    return {
        "t": fl_list(t.z),
        "df": fl(t.df[1]),
        "fwhm": fl(t.fwhm),
        "resels": [fl(r) for r in t.resels],
        "zstar": fl(ti.zstar),
        "p_set": fl(ti.p_set),
        "clusters": [cluster_dict(c, False) for c in ti.clusters],
    }


def run_perm(a, b, J):
    tn = spm1d.stats.nonparam.ttest_paired(a, b)
    tni = tn.inference(ALPHA, two_tailed=True, iterations=-1)
    out = {
        "t": fl_list(tn.z),
        "zstar": fl(tni.zstar),
        "nperm": int(tni.PDF0.size),
        "nperm_unique": int(tn.nPermUnique),
        "clusters": [cluster_dict(c, True) for c in tni.clusters],
    }
    if J <= 8:
        out["pdf"] = fl_list(np.sort(tni.PDF0))            # max |t| per flip
        out["pdf_metric"] = fl_list(np.sort(tni.PDF1))     # max cluster integral
    return out


def guarded(fn, *args):
    """Run fn, returning (result or None, error message or None, warnings)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res, err = fn(*args), None
        except Exception as e:  # noqa: BLE001 - recorded, not hidden
            res, err = None, "%s: %s" % (type(e).__name__, e)
    return res, err, ["%s: %s" % (w.category.__name__, w.message) for w in caught]


def build_case(make):
    name, what, a, b = make()
    J = a.shape[0]
    case = {"name": name, "what": what, "n": J, "alpha": ALPHA,
            "a": [fl_list(r) for r in a], "b": [fl_list(r) for r in b]}
    errors, warns = [], []
    for key, fn, args in (("rft", run_rft, (a, b)),
                          ("perm", run_perm, (a, b, J))):
        res, err, w = guarded(fn, *args)
        if res is not None:
            case[key] = res
        if err:
            errors.append("%s: %s" % (key, err))
        warns += ["%s: %s" % (key, m) for m in w]
    if errors:
        case["error"] = "; ".join(errors)
    if warns:
        case["warnings"] = warns
    return case


def main():
    out = {
        "versions": {"spm1d": spm1d.__version__, "numpy": np.__version__,
                     "scipy": scipy.__version__},
        "nodes": Q,
        "notes": NOTES,
        "cases": [build_case(m) for m in CASES],
    }
    json.dump(out, sys.stdout, indent=None, separators=(",", ":"))
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
