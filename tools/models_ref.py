#!/usr/bin/env python3
"""Reference numbers for spinelab's repeated-measures models, from pingouin
0.7 and statsmodels.

    python3 tools/models_ref.py > fixtures/ref/models.json

Four simulated exoskeleton studies in long form (one row per subject, exo
condition, load and repetition: [subject, exo, load_kg, repetition, value])
are drawn from fixed numpy default_rng seeds: a subject random intercept
(sd 2), fixed effects of exo, load and exo x load, residual noise (sd 1),
and for "three_loads" also subject random load and exo x load slopes with a
load-dependent noise sd, so that sphericity fails there. The cases are

  balanced_2x2   8 subjects, exo {0,1} x load {0,8}, 3 repetitions, complete
  missing_reps   10 subjects, same design, 5 single repetitions deleted and
                 subject S03 without the cell exo=1, load=8
  three_loads    9 subjects, exo {0,1} x load {0,5,10}, 3 repetitions
  small_n        4 subjects, exo {0,1} x load {0,8}, 2 repetitions

and for each one the script records

  * rm_anova: pingouin.rm_anova(within=["exo", "load_kg"], detailed=True)
    on the subject x cell means (mean over the repetitions present), run
    with effsize="ng2" and with effsize="np2";
  * lmm: statsmodels mixedlm("value ~ C(exo) * C(load_kg)", groups=subject)
    fitted by REML on the repetition rows, with several optimisers; the fit
    with the highest REML log-likelihood is kept;
  * icc: pingouin.intraclass_corr with every subject x condition cell as a
    target and the repetitions as raters (nan_policy="omit"), rows ICC(C,1)
    and ICC(C,k).

Each number is also recomputed here with plain numpy from the formulas in
the top-level "notes" (read from the pingouin and statsmodels sources), and
the script stops if the two disagree, so the notes describe what the
libraries actually did. Pingouin's rounding (including its default 2-decimal
rounding of CI95) is switched off. The output is byte-identical from run to
run for the same library versions (see "versions"). Run it by hand; the Rust
tests only read the JSON.
"""
import json
import platform
import sys
import warnings

import numpy as np
import pandas as pd
import pingouin as pg
import scipy
import scipy.optimize
import scipy.stats
import statsmodels
import statsmodels.formula.api as smf

FORMULA = "value ~ C(exo) * C(load_kg)"
# (label, MixedLM.fit kwargs). MixedLM.fit only forwards gtol, maxiter, eps,
# maxcor, ftol, tol, disp, maxls to the optimiser, so lbfgs keeps scipy's
# default pgtol/factr.
LMM_PLANS = [
    ("default (bfgs, lbfgs, cg)", {}),
    ("bfgs gtol=1e-10", dict(method="bfgs", gtol=1e-10, maxiter=5000)),
    ("lbfgs", dict(method="lbfgs", maxiter=5000)),
    ("cg gtol=1e-10", dict(method="cg", gtol=1e-10, maxiter=5000)),
    ("powell ftol=1e-14", dict(method="powell", ftol=1e-14, maxiter=5000)),
]
POLISH = "score root (brentq) + bfgs gtol=1e-8 from it"
WITHIN = ["exo", "load_kg"]
CHECK_RTOL = 1e-9

# ---------------------------------------------------------------- data


def simulate(seed, n_subj, loads, n_rep, slope_sd=0.0, int_slope_sd=0.0, het=0.0):
    """Long rows [subject, exo, load_kg, repetition, value] of one study.

    value = 10 + u_s - 1.5 exo + (0.25 + g_s) load - (0.1 - h_s) exo load + e
    u_s ~ N(0, 2^2), g_s ~ N(0, slope_sd^2), h_s ~ N(0, int_slope_sd^2),
    e ~ N(0, (1 + het * load / max(load))^2). The draws are made in this
    order: u (all subjects), g, h, then e in row order.
    """
    rng = np.random.default_rng(seed)
    u = rng.normal(0.0, 2.0, n_subj)
    g = rng.normal(0.0, slope_sd, n_subj)
    h = rng.normal(0.0, int_slope_sd, n_subj)
    top = max(loads)
    rows = []
    for s in range(n_subj):
        for exo in (0, 1):
            for load in loads:
                mu = 10.0 + u[s] - 1.5 * exo + (0.25 + g[s]) * load + (-0.1 + h[s]) * exo * load
                sd = 1.0 + het * load / top
                for rep in range(1, n_rep + 1):
                    e = rng.normal(0.0, sd)
                    rows.append([f"S{s + 1:02d}", exo, float(load), rep, float(mu + e)])
    return rows


def build_cases():
    cases = []
    cases.append(
        dict(
            name="balanced_2x2",
            description="8 subjects x exo {0,1} x load {0,8} x 3 repetitions, complete.",
            seed=20240101,
            rows=simulate(20240101, 8, [0.0, 8.0], 3),
            deleted=[],
        )
    )
    rows = simulate(20240202, 10, [0.0, 8.0], 3)
    deleted = [
        ["S01", 0, 0.0, 2],
        ["S05", 1, 0.0, 3],
        ["S07", 0, 8.0, 1],
        ["S07", 0, 8.0, 3],  # S07 exo=0 load=8 keeps one repetition
        ["S10", 1, 8.0, 2],
        ["S03", 1, 8.0, 1],  # S03 loses the whole cell exo=1 load=8
        ["S03", 1, 8.0, 2],
        ["S03", 1, 8.0, 3],
    ]
    keys = {tuple(d) for d in deleted}
    rows = [r for r in rows if tuple(r[:4]) not in keys]
    cases.append(
        dict(
            name="missing_reps",
            description=(
                "10 subjects x exo {0,1} x load {0,8} x 3 repetitions, with 5 single "
                "repetition rows deleted (S07 exo=0 load=8 keeps 1 repetition, three "
                "cells keep 2) and S03 missing the whole cell exo=1 load=8."
            ),
            seed=20240202,
            rows=rows,
            deleted=deleted,
        )
    )
    cases.append(
        dict(
            name="three_loads",
            description=(
                "9 subjects x exo {0,1} x load {0,5,10} x 3 repetitions, complete; subject "
                "random slopes for load (sd 0.2/kg) and exo x load (sd 0.15/kg) and a noise "
                "sd growing from 1 at 0 kg to 2.5 at 10 kg, so GG epsilon < 1 for load and "
                "the interaction."
            ),
            seed=20240303,
            rows=simulate(20240303, 9, [0.0, 5.0, 10.0], 3, slope_sd=0.2, int_slope_sd=0.15, het=1.5),
            deleted=[],
        )
    )
    cases.append(
        dict(
            name="small_n",
            description="4 subjects x exo {0,1} x load {0,8} x 2 repetitions, complete.",
            seed=20240404,
            rows=simulate(20240404, 4, [0.0, 8.0], 2),
            deleted=[],
        )
    )
    return cases


def frame(rows):
    df = pd.DataFrame(rows, columns=["subject", "exo", "load_kg", "repetition", "value"])
    df["exo"] = df["exo"].astype(int)
    df["load_kg"] = df["load_kg"].astype(float)
    df["repetition"] = df["repetition"].astype(int)
    return df


# ---------------------------------------------------------------- helpers


def close(a, b, what, rtol=CHECK_RTOL, atol=1e-12):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if not np.allclose(a, b, rtol=rtol, atol=atol):
        raise AssertionError(f"self-check failed for {what}: {a} vs {b}")


def orthonormal_contrasts(k):
    """Any orthonormal basis of the contrasts (columns orthogonal to 1)."""
    q, _ = np.linalg.qr(np.column_stack([np.ones(k), np.eye(k)[:, : k - 1]]))
    return q[:, 1:]


def gg_eps(wide, contrasts):
    d = contrasts.shape[1]
    if d <= 1:
        return 1.0
    m = contrasts.T @ np.cov(wide, rowvar=False, ddof=1) @ contrasts
    return min(np.trace(m) ** 2 / (d * np.trace(m @ m)), 1.0)


def caught(fn):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        out = fn()
    # library deprecation notices (e.g. pandas on pingouin's dropna(inplace=True))
    # say nothing about the numbers and are not recorded
    msgs = {f"{x.category.__name__}: {x.message}" for x in w if "deprecat" not in str(x.message).lower()}
    return out, sorted(msgs)


# ---------------------------------------------------------------- rm_anova


def cell_means(df):
    return (
        df.groupby(["subject", "exo", "load_kg"], as_index=False)
        .agg(value=("value", "mean"), n_reps=("value", "size"))
        .sort_values(["subject", "exo", "load_kg"])
        .reset_index(drop=True)
    )


def check_rm_anova(means, table):
    """Recompute pingouin's two-way table with numpy (complete subjects only)."""
    wide = means.pivot_table(index="subject", columns=WITHIN, values="value").dropna()
    exos = sorted(means["exo"].unique())
    loads = sorted(means["load_kg"].unique())
    na, nb, ns = len(exos), len(loads), len(wide)
    y = np.array([[[wide.loc[s, (a, b)] for b in loads] for a in exos] for s in wide.index])
    mu = y.mean()
    m_s, m_a, m_b = y.mean(axis=(1, 2)), y.mean(axis=(0, 2)), y.mean(axis=(0, 1))
    m_ab, m_as, m_bs = y.mean(axis=0), y.mean(axis=2), y.mean(axis=1)
    ss_tot = ((y - mu) ** 2).sum()
    ss_s = na * nb * ((m_s - mu) ** 2).sum()
    ss_a = nb * ns * ((m_a - mu) ** 2).sum()
    ss_b = na * ns * ((m_b - mu) ** 2).sum()
    ss_ab = ns * ((m_ab - mu) ** 2).sum() - ss_a - ss_b
    ss_as = nb * ((m_as - mu) ** 2).sum() - ss_s - ss_a
    ss_bs = na * ((m_bs - mu) ** 2).sum() - ss_s - ss_b
    ss_abs = ss_tot - ss_a - ss_b - ss_s - ss_ab - ss_as - ss_bs
    df1 = np.array([na - 1, nb - 1, (na - 1) * (nb - 1)], dtype=float)
    df2 = df1 * (ns - 1)
    ss = np.array([ss_a, ss_b, ss_ab])
    err = np.array([ss_as, ss_bs, ss_abs])
    fval = (ss / df1) / (err / df2)
    ca, cb = orthonormal_contrasts(na), orthonormal_contrasts(nb)
    eps = np.array(
        [
            gg_eps(m_as, ca),  # subject x exo means (averaged over load)
            gg_eps(m_bs, cb),  # subject x load means (averaged over exo)
            gg_eps(y.reshape(ns, na * nb), np.kron(ca, cb)),  # full pivot, exo-major
        ]
    )
    p = scipy.stats.f.sf(fval, df1, df2)
    pgg = scipy.stats.f.sf(fval, np.maximum(df1 * eps, 1), np.maximum(df2 * eps, 1))
    ng2 = ss / (ss + ss_s + ss_as + ss_bs + ss_abs)
    np2 = ss / (ss + err)
    for key, mine in [
        ("SS", ss), ("ddof1", df1), ("ddof2", df2), ("F", fval), ("p_unc", p),
        ("p_GG_corr", pgg), ("eps", eps), ("ng2", ng2), ("np2", np2),
    ]:
        close([r[key] for r in table], mine, f"rm_anova {key}")
    return ns


def rm_anova(means):
    out = {}
    msgs = []
    for eff in ("ng2", "np2"):
        aov, w = caught(
            lambda: pg.rm_anova(
                data=means, dv="value", within=WITHIN, subject="subject", detailed=True, effsize=eff
            )
        )
        msgs += w
        out[eff] = aov
    a, b = out["ng2"], out["np2"]
    table = []
    for i in range(len(a)):
        for col in ("Source", "SS", "ddof1", "ddof2", "MS", "F", "p_unc", "p_GG_corr", "eps"):
            if col == "Source":
                assert a.at[i, col] == b.at[i, col]
            else:
                close(a.at[i, col], b.at[i, col], f"rm_anova ng2/np2 runs, {col}", rtol=0, atol=0)
        table.append(
            {
                "source": str(a.at[i, "Source"]),
                "SS": float(a.at[i, "SS"]),
                "ddof1": float(a.at[i, "ddof1"]),
                "ddof2": float(a.at[i, "ddof2"]),
                "MS": float(a.at[i, "MS"]),
                "F": float(a.at[i, "F"]),
                "p_unc": float(a.at[i, "p_unc"]),
                "p_GG_corr": float(a.at[i, "p_GG_corr"]),
                "ng2": float(a.at[i, "ng2"]),
                "np2": float(b.at[i, "np2"]),
                "eps": float(a.at[i, "eps"]),
            }
        )
    assert [r["source"] for r in table] == ["exo", "load_kg", "exo * load_kg"]
    ns = check_rm_anova(means, table)
    wide = means.pivot_table(index="subject", columns=WITHIN, values="value")
    dropped = sorted(wide.index[wide.isna().any(axis=1)].tolist())
    res = {"n_subjects": int(ns), "subjects_dropped": dropped, "table": table}
    if msgs:
        res["warnings"] = sorted(set(msgs))
    return res


# ---------------------------------------------------------------- lmm


def reml_by_hand(df, exog, scale, group_var):
    """statsmodels' REML log-likelihood and GLS pieces, from scratch."""
    y = df["value"].to_numpy()
    n, p = exog.shape
    psi = group_var / scale  # random-intercept variance relative to the residual one
    logdet_v, qf, xvx, xvy = 0.0, 0.0, np.zeros((p, p)), np.zeros(p)
    for s in pd.unique(df["subject"]):
        ix = np.flatnonzero(df["subject"].to_numpy() == s)
        v = np.eye(len(ix)) + psi * np.ones((len(ix), len(ix)))
        vi = np.linalg.inv(v)
        xg, yg = exog[ix], y[ix]
        logdet_v += np.linalg.slogdet(v)[1]
        xvx += xg.T @ vi @ xg
        xvy += xg.T @ vi @ yg
    beta = np.linalg.solve(xvx, xvy)
    for s in pd.unique(df["subject"]):
        ix = np.flatnonzero(df["subject"].to_numpy() == s)
        v = np.eye(len(ix)) + psi * np.ones((len(ix), len(ix)))
        r = y[ix] - exog[ix] @ beta
        qf += r @ np.linalg.solve(v, r)
    m = n - p
    sigma2 = qf / m
    llf = -0.5 * (m * np.log(2 * np.pi * sigma2) + logdet_v + np.linalg.slogdet(xvx)[1] + m)
    bse_gls = np.sqrt(np.diag(np.linalg.inv(xvx)) * sigma2)
    return llf, beta, sigma2, bse_gls


def fit_lmm(df):
    # (label, fit kwargs). statsmodels' MixedLM.fit only forwards gtol, maxiter,
    # eps, maxcor, ftol, tol, disp, maxls to the optimiser, so lbfgs keeps
    # scipy's default pgtol/factr.
    plans = LMM_PLANS
    fits, failed = [], []
    for label, kw in plans:
        model = smf.mixedlm(FORMULA, data=df, groups=df["subject"])
        try:
            res, w = caught(lambda: model.fit(reml=True, **kw))
        except (np.linalg.LinAlgError, ValueError) as e:
            # e.g. lbfgs stepping to a singular X'V^-1 X; recorded, not used
            failed.append({"method": label, "error": f"{type(e).__name__}: {e}"})
            continue
        fits.append((label, res, w))

    # Polish: solve d llf / d sqrt(psi) = 0 (statsmodels' analytic profile
    # REML score in its packed parameter sqrt(group_var / scale)) with brentq
    # around the best fit so far, then hand that point to statsmodels as the
    # start of a bfgs fit, which accepts it at once (|gradient| < gtol).
    model = smf.mixedlm(FORMULA, data=df, groups=df["subject"])
    model.reml, model.cov_pen, model.fe_pen, model._cov_sing, model._freepat = True, None, None, 0, None
    x0 = float(np.sqrt(max(fits, key=lambda t: t[1].llf)[1].params["Group Var"]))

    def score(x):
        return float(model.score(np.array([x]))[0])

    lo, hi = 0.9 * x0, 1.1 * x0
    while score(lo) < 0:
        lo *= 0.5
    while score(hi) > 0:
        hi *= 2.0
    root = scipy.optimize.brentq(score, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=500)
    res, w = caught(
        lambda: model.fit(reml=True, start_params=np.array([root]), method="bfgs", gtol=1e-8, maxiter=5000)
    )
    fits.append((POLISH, res, w))

    def abs_score(r):
        m = smf.mixedlm(FORMULA, data=df, groups=df["subject"])
        m.reml, m.cov_pen, m.fe_pen, m._cov_sing, m._freepat = True, None, None, 0, None
        return abs(float(m.score(np.array([np.sqrt(r.params["Group Var"])]))[0]))

    scores = [abs_score(r) for _, r, _ in fits]
    # Highest llf among converged fits; fits within 1e-10 of it are ties
    # (llf is flat at the optimum) and the one with the smallest |score| wins.
    ok = [i for i in range(len(fits)) if fits[i][1].converged] or list(range(len(fits)))
    top = max(fits[i][1].llf for i in ok)
    i_best = min((i for i in ok if fits[i][1].llf >= top - 1e-10), key=lambda i: (scores[i], i))
    label, fit, w_best = fits[i_best]
    names = list(fit.model.exog_names)
    fe = np.asarray(fit.fe_params, dtype=float)
    scale = float(fit.scale)
    group_var = float(np.asarray(fit.cov_re)[0, 0])

    methods = []
    for (lab, r, w), sc in zip(fits, scores):
        methods.append(
            {
                "method": lab,
                "llf": float(r.llf),
                "converged": bool(r.converged),
                "abs_score": sc,
                "llf_minus_best": float(r.llf - fit.llf),
                "max_abs_fe_diff": float(np.max(np.abs(np.asarray(r.fe_params) - fe))),
                "max_abs_bse_diff": float(np.max(np.abs(np.asarray(r.bse_fe) - np.asarray(fit.bse_fe)))),
                "rel_group_var_diff": float(abs(np.asarray(r.cov_re)[0, 0] / group_var - 1)),
                "scale": float(r.scale),
                "group_var": float(np.asarray(r.cov_re)[0, 0]),
                "warnings": w,
            }
        )

    methods += failed

    # Self-checks against the formulas in the notes.
    exog = np.asarray(fit.model.exog)
    llf, beta, sigma2, bse_gls = reml_by_hand(df, exog, scale, group_var)
    close(llf, fit.llf, "REML llf by hand", rtol=1e-11)
    close(beta, fe, "GLS fixed effects")
    close(sigma2, scale, "scale = qf / (N - p)")
    z = fe / np.asarray(fit.bse_fe)
    close(z, np.asarray(fit.tvalues)[: len(names)], "z = params / bse")
    close(2 * scipy.stats.norm.sf(np.abs(z)), np.asarray(fit.pvalues)[: len(names)], "normal p")
    close(fit.params["Group Var"] * scale, group_var, "Group Var param = group_var / scale")

    def keyed(v):
        return {n: float(x) for n, x in zip(names, np.asarray(v)[: len(names)])}

    out = {
        "formula": FORMULA,
        "method": "REML",
        "best_method": label,
        "converged": bool(fit.converged),
        "fe_names": names,
        "params": keyed(fe),
        "bse": keyed(fit.bse_fe),
        "bse_gls": keyed(bse_gls),
        "tvalues": keyed(fit.tvalues),
        "pvalues": keyed(fit.pvalues),
        "scale": scale,
        "group_var": group_var,
        "group_var_param": float(fit.params["Group Var"]),
        "group_var_param_bse": float(fit.bse["Group Var"]),
        "llf": float(fit.llf),
        "n_obs": int(fit.nobs),
        "n_groups": int(len(fit.model.group_labels)),
        "fit_methods": methods,
    }
    if w_best:
        out["warnings"] = w_best
    return out


# ---------------------------------------------------------------- icc


def cell_label(row):
    return f"{row['subject']}|{row['exo']}|{row['load_kg']}"


def icc(df):
    d = df.copy()
    d["cell"] = d.apply(cell_label, axis=1)
    tab, w = caught(
        lambda: pg.intraclass_corr(
            data=d, targets="cell", raters="repetition", ratings="value", nan_policy="omit"
        )
    )
    wide = d.pivot_table(index="cell", columns="repetition", values="value")
    complete = wide.dropna()
    dropped = sorted(wide.index[wide.isna().any(axis=1)].tolist())
    n, k = complete.shape
    # numpy check of ICC(C,1), ICC(C,k), F and the CIs
    x = complete.to_numpy()
    mu = x.mean()
    msb = k * ((x.mean(axis=1) - mu) ** 2).sum() / (n - 1)
    res = x - x.mean(axis=1, keepdims=True) - x.mean(axis=0, keepdims=True) + mu
    mse = (res**2).sum() / ((n - 1) * (k - 1))
    df1, df2 = n - 1, (n - 1) * (k - 1)
    fv = msb / mse
    fl = fv / scipy.stats.f.ppf(0.975, df1, df2)
    fu = fv * scipy.stats.f.ppf(0.975, df2, df1)
    mine = {
        "ICC(C,1)": ((msb - mse) / (msb + (k - 1) * mse), [(fl - 1) / (fl + k - 1), (fu - 1) / (fu + k - 1)]),
        "ICC(C,k)": ((msb - mse) / msb, [1 - 1 / fl, 1 - 1 / fu]),
    }
    rows = []
    t = tab.set_index("Type")
    for typ in ("ICC(C,1)", "ICC(C,k)"):
        r = t.loc[typ]
        ci = [float(v) for v in np.asarray(r["CI95"], dtype=float)]
        close(r["ICC"], mine[typ][0], f"{typ} value")
        close(ci, mine[typ][1], f"{typ} CI95")
        close([r["F"], r["df1"], r["df2"]], [fv, df1, df2], f"{typ} F/df")
        close(r["pval"], scipy.stats.f.sf(fv, df1, df2), f"{typ} p")
        rows.append(
            {
                "type": typ,
                "ICC": float(r["ICC"]),
                "F": float(r["F"]),
                "df1": float(r["df1"]),
                "df2": float(r["df2"]),
                "pval": float(r["pval"]),
                "CI95": ci,
            }
        )
    out = {
        "targets": "subject|exo|load_kg (e.g. \"S01|1|8.0\")",
        "raters": "repetition",
        "n_targets": int(n),
        "k": int(k),
        "targets_dropped": dropped,
        "rows": rows,
    }
    if w:
        out["warnings"] = w
    return out


# ---------------------------------------------------------------- notes

NOTES = """\
Libraries: see "versions". pingouin rounding is disabled (options["round"] = None and every "round.*" key removed; by default pingouin 0.7 rounds the CI95 column to 2 decimals).
Every number below was recomputed by this script with plain numpy from these formulas and agrees with the library to ~1e-9 relative (the script aborts otherwise).

RM-ANOVA (pingouin.rm_anova with two within factors dispatches to parametric.rm_anova2; `detailed` is ignored there, the table always has SS/MS):
- Input: one value per subject x cell = mean of that cell's repetitions (the repetitions present; S07 exo=0 load=8 in missing_reps is a single repetition). pingouin pivots subject x (exo, load_kg) (pivot_table, mean) and drops every subject with any empty cell (listwise; _pivot_rm). n_subjects = subjects left; subjects_dropped lists the others.
- With a = exo (na levels), b = load (nb), s = subject (ns), mu the grand mean of the complete cells: SS_A = nb ns sum_i (mean_i.. - mu)^2; SS_B = na ns sum_j (mean_.j. - mu)^2; SS_AB = ns sum_ij (mean_ij - mu)^2 - SS_A - SS_B; SS_S = na nb sum_s (mean_s - mu)^2; SS_AS = nb sum_is (mean_is - mu)^2 - SS_S - SS_A; SS_BS = na sum_js (mean_js - mu)^2 - SS_S - SS_B; SS_ABS = SS_total - (all the others). Error terms: A vs AS, B vs BS, AB vs ABS. ddof1 = na-1, nb-1, (na-1)(nb-1); ddof2 = ddof1 (ns-1). MS = SS/ddof1; F = MS / (SS_err/ddof2); p_unc = F-distribution sf(F; ddof1, ddof2).
- ng2 (generalised eta^2, Bakeman 2005) = SS / (SS + SS_S + SS_AS + SS_BS + SS_ABS); np2 = SS / (SS + SS_err). The two pingouin runs (effsize="ng2", "np2") give identical SS/F/p/eps; only that column differs.
- GG epsilon per effect (_contrast_cov, _gg_epsilon): M = C' S C, S = sample covariance (ddof 1) across subjects of a wide table, C = orthonormal contrasts (QR of [1, I]; eps does not depend on which orthonormal basis). Main effect of exo: S from the ns x na table of subject means over load (data_piv.T.groupby(level=exo).mean()); main effect of load: the ns x nb table of subject means over exo; interaction: the full ns x (na nb) pivot (columns exo-major, load minor) with C = kron(C_exo, C_load) (row-wise Kronecker of the per-factor contrasts). eps = min(tr(M)^2 / (d tr(M M)), 1), d = columns of C; eps = 1 when d <= 1 (every two-level effect, so all of balanced_2x2, missing_reps, small_n and exo in three_loads).
- p_GG_corr (_gg_corrected_pval) = F sf(F; max(ddof1 eps, 1), max(ddof2 eps, 1)); it is reported for every effect (equal to p_unc when eps = 1). MS is not rescaled.

LMM (statsmodels MixedLM, random intercept per subject, REML):
- Design: patsy treatment coding, reference exo=0 and the lowest load (0.0); fe_names in statsmodels' column order: Intercept, C(exo)[T.1], C(load_kg)[T.<load>] for each higher load, then C(exo)[T.1]:C(load_kg)[T.<load>]. Fitted on all repetition rows (no averaging, no listwise deletion: S03's other cells are kept in missing_reps).
- Model: y_g = X_g beta + 1 b_g + e_g, b_g ~ N(0, group_var), e ~ N(0, scale I). Write psi = group_var/scale, V_g = I + psi 1 1' (unscaled marginal covariance), N = n_obs, p = number of fixed effects, m = N - p.
- For a given psi: beta = GLS (sum X'V^-1 X)^-1 sum X'V^-1 y; qf = sum_g r_g' V_g^-1 r_g with r = y - X beta; scale = qf / m.
- llf (MixedLM.loglike with REML, what fit maximises over psi through the packed parameter sqrt(psi), and what results.llf reports): llf = -1/2 sum_g log|V_g| - m/2 log(qf) - 1/2 log|sum_g X_g'V_g^-1 X_g| - m/2 log(2 pi) + m/2 log(m) - m/2, i.e. the standard restricted log-likelihood with the residual variance profiled out: -1/2 [ m log(2 pi scale) + log|V| + log|X'V^-1 X| + m ]  (equivalently -1/2[log|Sigma| + log|X'Sigma^-1 X| + r'Sigma^-1 r + m log 2 pi] with Sigma = scale V). It includes the -(N-p)/2 log(2 pi) constant; it has no +p/2 log(2 pi) and no -1/2 log|X'X| term (it is lme4's REML criterion times -1/2, not SAS's). log|V_g| = log(1 + n_g psi).
- group_var = fit.cov_re = psi * scale. statsmodels' own params vector also carries "Group Var" = psi (= group_var/scale); it is stored as group_var_param (with its Hessian bse group_var_param_bse) and is not in params/bse/tvalues/pvalues, which hold the fixed effects only.
- bse (fit.bse_fe) = sqrt of the fixed-effect diagonal of inv(-H), H = MixedLM.hessian at the optimum: the analytic Hessian of the REML log-likelihood in (beta, psi), whose beta block is -X'V^-1 X / scale (results keep inv(-H)/scale as normalized_cov_params and multiply by scale again in cov_params()). It is the observed information INCLUDING the beta-psi cross block (sum_g X_g'V_g^-1 1 1'V_g^-1 r_g terms). bse_gls = sqrt(diag(scale (X'V^-1 X)^-1)) ignores that block; the two agree exactly when every subject has the same design (balanced cases) and differ slightly in missing_reps (see the numbers).
- tvalues = params / bse (z), pvalues = 2 * normal sf(|z|) (no t distribution, no df).
- Optimisation: statsmodels maximises llf over the packed parameter sqrt(psi). Each case is fitted with: __METHODS__. Kept (best_method): the highest llf among the converged fits, where fits within 1e-10 of it count as ties (llf is flat at the optimum, its last digits are rounding noise) and the tie with the smallest |d llf / d sqrt(psi)| (abs_score) wins. Every attempt is listed in lmm.fit_methods with llf, converged, abs_score, llf_minus_best, max_abs_fe_diff, max_abs_bse_diff, rel_group_var_diff (against the kept fit) and its warnings (or "error" if it raised). Spread of the converged fits around the kept one, per case:
__SPREAD__
  The llf is flat at the optimum: statsmodels' default fit and plain lbfgs (scipy's default tolerances) reach it to ~1e-8 in llf but only to ~1e-4 relative in group_var and ~1e-5 in bse; the tight fits agree with the kept one to ~1e-8 relative or better. The fixed effects do not depend on psi when every subject has the same design (balanced cases: OLS = GLS), and barely do in missing_reps. The kept fit is the REML optimum to rounding (|score| ~ 1e-14), so a Rust fit that solves the same score equation can be held to a tight tolerance (group_var, scale, bse ~1e-8 relative; params and llf ~1e-10), whereas matching statsmodels' default fit would need ~1e-3.

ICC (pingouin.intraclass_corr, targets = "subject|exo|load_kg" cell strings such as "S01|1|8.0", raters = repetition, ratings = value, nan_policy="omit"):
- pingouin pivots targets x raters (pivot_table); nan_policy="omit" drops every target (cell) with any missing repetition (listwise, dropna(how="any")). A cell absent altogether (S03 exo=1 load=8) never becomes a target. n_targets = complete cells (n), k = repetitions per complete cell (3, or 2 in small_n); targets_dropped lists the incomplete cells.
- Two-way ANOVA without interaction on the n x k table x: MSB = k sum_t (mean_t - mu)^2 / (n-1); MSE = sum (x_tr - mean_t - mean_r + mu)^2 / ((n-1)(k-1)).
- ICC(C,1) (= ICC3) = (MSB - MSE) / (MSB + (k-1) MSE); ICC(C,k) (= ICC3k) = (MSB - MSE) / MSB. F = MSB/MSE, df1 = n-1, df2 = (n-1)(k-1), pval = F sf(F; df1, df2) (same F/p for both rows).
- CI95: FL = F / Fq(0.975; df1, df2), FU = F * Fq(0.975; df2, df1) (Fq = F quantile). ICC(C,1): [(FL-1)/(FL+k-1), (FU-1)/(FU+k-1)]; ICC(C,k): [1 - 1/FL, 1 - 1/FU]. Full precision here (pingouin would round to 2 decimals by default).
"""


# ---------------------------------------------------------------- main


def main():
    pg.options["round"] = None
    for key in [k for k in pg.options if k.startswith("round.")]:
        del pg.options[key]

    cases_out = {}
    spread = []
    for c in build_cases():
        df = frame(c["rows"])
        means = cell_means(df)
        lmm = fit_lmm(df)
        ok = [m for m in lmm["fit_methods"] if "error" not in m and m["converged"]]
        bad = [m["method"] + (" (raised)" if "error" in m else f" (not converged, llf {m['llf_minus_best']:+.1e})")
               for m in lmm["fit_methods"] if "error" in m or not m["converged"]]
        tight = [m for m in ok if not m["method"].startswith(("default", "lbfgs"))]

        def span(ms):
            return (
                f"llf {max(abs(m['llf_minus_best']) for m in ms):.1e}, params "
                f"{max(m['max_abs_fe_diff'] for m in ms):.1e}, bse {max(m['max_abs_bse_diff'] for m in ms):.1e}, "
                f"group_var {max(m['rel_group_var_diff'] for m in ms):.1e} relative"
            )

        spread.append(
            f"  {c['name']}: all converged fits {span(ok)}; tight ones only (not default/lbfgs) {span(tight)}; "
            f"kept |score| {min(m['abs_score'] for m in ok):.1e}"
            + ("; left out: " + ", ".join(bad) if bad else "")
        )
        cases_out[c["name"]] = {
            "description": c["description"],
            "seed": c["seed"],
            "deleted_rows": c["deleted"],
            "columns": ["subject", "exo", "load_kg", "repetition", "value"],
            "rows": c["rows"],
            "cell_means": [
                [r.subject, int(r.exo), float(r.load_kg), float(r.value), int(r.n_reps)]
                for r in means.itertuples()
            ],
            "rm_anova": rm_anova(means[["subject", "exo", "load_kg", "value"]]),
            "lmm": lmm,
            "icc": icc(df),
        }

    notes = NOTES.replace("__METHODS__", "; ".join([p[0] for p in LMM_PLANS] + [POLISH])).replace(
        "__SPREAD__", "\n".join(spread)
    )
    out = {
        "versions": {
            "python": platform.python_version(),
            "pingouin": pg.__version__,
            "statsmodels": statsmodels.__version__,
            "numpy": np.__version__,
            "scipy": scipy.__version__,
            "pandas": pd.__version__,
        },
        "notes": notes,
        "cases": cases_out,
    }
    json.dump(out, sys.stdout, indent=None, separators=(",", ":"), allow_nan=False)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
