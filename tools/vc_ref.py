#!/usr/bin/env python3
"""Reference numbers for spinelab's design mixed model (stats::models::vc):
an exact REML profile written here with dense numpy, and statsmodels'
MixedLM with variance components where it fits the same model.

    python3 tools/vc_ref.py > fixtures/ref/vc.json

The model: value ~ exo * load (sum coded as spinelab's default: exo +-1/2,
each load above the lowest as 1[load = L] - 1/k) with random intercepts per
subject and per subject x exo, subject x load and subject x exo x load cell,
each kept only where its groups differ from the observations themselves and
from the components kept before it (the rule spinelab states).

The REML criterion is written with the full N x N covariance (no blocks, no
scoring), sigma^2 profiled out; its optimum over the variance ratios is
found by L-BFGS-B from several starts and then polished by solving the
profiled score equations (analytic, numpy) for the interior components with
scipy.optimize.root to machine precision, so the estimates are those of the
exact optimum, not of an optimiser's stopping rule. At that optimum the
script records beta, the SEs sqrt(diag((X'V^-1 X)^-1)), the variance
components, the REML log-likelihood and Satterthwaite's df with the
expected REML information (0.5 tr(P M_k P M_l), every component included).

Cases: the four studies of fixtures/ref/models.json (rows read from there),
and pingouin's bundled "blandaltman" data as a paired design (30 subjects,
A vs B, one observation each: the paired t-test). Where statsmodels'
MixedLM (vc_formula) converges, its estimates are recorded too. Run by
hand; the Rust tests only read the JSON.
"""
import json
import platform
import sys
import warnings

import numpy as np
import scipy
import scipy.optimize


def design(rows):
    """X (sum coded), y, subject index, component label vectors and names."""
    subjects = sorted({r[0] for r in rows})
    loads = sorted({float(r[2]) for r in rows})
    k = len(loads)
    x, y, g = [], [], []
    lab = {"subject": [], "subject x exo": [], "subject x load": [], "subject x exo x load": []}
    for s, exo, load, _rep, v in rows:
        li = loads.index(float(load))
        e = 0.5 if exo else -0.5
        d = [(1.0 if li == j else 0.0) - 1.0 / k for j in range(1, k)]
        x.append([1.0, e] + d + [e * v_ for v_ in d])
        y.append(v)
        g.append(subjects.index(s))
        lab["subject"].append(0)
        lab["subject x exo"].append(int(bool(exo)))
        lab["subject x load"].append(li)
        lab["subject x exo x load"].append(2 * li + int(bool(exo)))
    x, y, g = np.array(x), np.array(y), np.array(g)
    n = len(y)
    kept, names = [], []

    def groups(l):
        return set(zip(g.tolist(), l))

    for name, l in lab.items():
        if len(groups(l)) == n:
            continue  # the residual
        same = False
        for other in kept:
            joint = set(zip(g.tolist(), l, other))
            if len(joint) == len(groups(l)) == len(groups(other)):
                same = True
        if not same:
            kept.append(l)
            names.append(name)
    mats = [np.eye(n)]
    for l in kept:
        la = np.array(l)
        mats.append(((g[:, None] == g[None, :]) & (la[:, None] == la[None, :])).astype(float))
    return x, y, mats, names


def pieces(x, y, mats, gam):
    """H = I + sum gam_k M_k, its inverse, P (for H), and y'Py."""
    h = mats[0] + sum(gk * m for gk, m in zip(gam, mats[1:]))
    hi = np.linalg.inv(h)
    a = x.T @ hi @ x
    ai = np.linalg.inv(a)
    p = hi - hi @ x @ ai @ x.T @ hi
    return h, hi, a, ai, p, y @ p @ y


def profiled(x, y, mats, gam):
    n, pp = x.shape
    h, _hi, a, _ai, _p, q = pieces(x, y, mats, gam)
    m = n - pp
    s2 = q / m
    return -0.5 * (m * np.log(2 * np.pi * s2) + np.linalg.slogdet(h)[1] + np.linalg.slogdet(a)[1] - pp * np.log(s2) + m)


def score(x, y, mats, gam):
    """d profiled / d gam_k = -0.5 [tr(P M_k) - m y'P M_k P y / y'P y]."""
    n, pp = x.shape
    _h, _hi, _a, _ai, p, q = pieces(x, y, mats, gam)
    py = p @ y
    return np.array([-0.5 * (np.trace(p @ mk) - (n - pp) * (py @ mk @ py) / q) for mk in mats[1:]])


def fit(x, y, mats):
    kk = len(mats) - 1
    best = None
    for start in [0.1, 1.0, 10.0]:
        r = scipy.optimize.minimize(
            lambda gm: -profiled(x, y, mats, gm),
            np.full(kk, start),
            jac=lambda gm: -score(x, y, mats, gm),
            method="L-BFGS-B",
            bounds=[(0.0, None)] * kk,
            options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 10000},
        )
        if best is None or r.fun < best.fun:
            best = r
    gam = best.x.copy()
    # components at the bound whose score is negative stay at 0; the rest
    # are solved exactly from the score equations
    free = [i for i in range(kk) if gam[i] > 1e-9 or score(x, y, mats, gam)[i] > 0]
    for i in range(kk):
        if i not in free:
            gam[i] = 0.0
    if free:
        def eq(v):
            gm = gam.copy()
            gm[free] = v
            return score(x, y, mats, gm)[free]

        sol = scipy.optimize.root(eq, gam[free], method="hybr", options={"xtol": 1e-15})
        gam[free] = sol.x
    n, pp = x.shape
    h, hi, a, ai, p, q = pieces(x, y, mats, gam)
    s2 = q / (n - pp)
    theta = np.concatenate([[s2], s2 * gam])
    v = s2 * h
    vi = np.linalg.inv(v)
    av = x.T @ vi @ x
    cov = np.linalg.inv(av)
    beta = cov @ x.T @ vi @ y
    pv = vi - vi @ x @ cov @ x.T @ vi
    info = np.array([[0.5 * np.trace(pv @ mk @ pv @ ml) for ml in mats] for mk in mats])
    ic = np.linalg.inv(info)
    dfs = []
    for j in range(pp):
        c = np.zeros(pp)
        c[j] = 1.0
        var = c @ cov @ c
        grad = np.array([c @ cov @ x.T @ vi @ mk @ vi @ x @ cov @ c for mk in mats])
        dfs.append(2 * var * var / (grad @ ic @ grad))
    llf = -0.5 * ((n - pp) * np.log(2 * np.pi) + np.linalg.slogdet(v)[1] + np.linalg.slogdet(av)[1] + (y - x @ beta) @ vi @ (y - x @ beta))
    return {
        "beta": beta.tolist(),
        "se": np.sqrt(np.diag(cov)).tolist(),
        "theta": theta.tolist(),
        "df": dfs,
        "reml_llf": float(llf),
        "free_components": [i + 1 for i in free],
        "free_score_at_optimum": score(x, y, mats, gam)[free].tolist() if free else [],
    }


def blandaltman_rows():
    import pingouin as pg

    df = pg.read_dataset("blandaltman")
    rows = []
    for i, (a, b) in enumerate(zip(df["A"], df["B"])):
        rows.append([f"S{i:02d}", 1, 0.0, 1, float(a)])
        rows.append([f"S{i:02d}", 0, 0.0, 1, float(b)])
    return rows


def statsmodels_fit(rows, names):
    import pandas as pd
    import statsmodels.formula.api as smf

    loads = sorted({float(r[2]) for r in rows})
    d = pd.DataFrame(rows, columns=["subject", "exo", "load_kg", "repetition", "value"])
    d["e"] = np.where(d["exo"] == 1, 0.5, -0.5)
    k = len(loads)
    terms = []
    for j in range(1, k):
        d[f"l{j}"] = (d["load_kg"] == loads[j]).astype(float) - 1.0 / k
        d[f"el{j}"] = d["e"] * d[f"l{j}"]
    # spinelab's column order: the loads, then their interactions
    terms = [f"l{j}" for j in range(1, k)] + [f"el{j}" for j in range(1, k)]
    d["li"] = d["load_kg"].map(loads.index)
    d["cell"] = 2 * d["li"] + d["exo"]
    vcf = {}
    for name in names[1:] if names and names[0] == "subject" else names:
        vcf[name] = {
            "subject x exo": "0 + C(exo)",
            "subject x load": "0 + C(li)",
            "subject x exo x load": "0 + C(cell)",
        }[name]
    formula = "value ~ e" + "".join(f" + {t}" for t in terms)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = smf.mixedlm(formula, d, groups="subject", re_formula="1", vc_formula=vcf or None)
        best = None
        for method in ["lbfgs", "bfgs", "powell", "nm"]:
            try:
                r = m.fit(reml=True, method=method, maxiter=20000)
            except Exception:
                continue
            if best is None or r.llf > best.llf:
                best = r
    if best is None:
        return None
    return {
        "beta": best.fe_params.tolist(),
        "se": best.bse_fe.tolist(),
        "llf": float(best.llf),
        "vcomp": [float(v) for v in np.atleast_1d(best.vcomp)],
        "cov_re": float(np.asarray(best.cov_re)[0, 0]),
        "scale": float(best.scale),
    }


def main():
    models = json.load(open("fixtures/ref/models.json"))
    cases = {name: c["rows"] for name, c in models["cases"].items()}
    cases["blandaltman_paired"] = blandaltman_rows()
    out = {}
    for name, rows in cases.items():
        x, y, mats, names = design(rows)
        r = fit(x, y, mats)
        r["components"] = names
        r["rows"] = rows
        try:
            r["statsmodels"] = statsmodels_fit(rows, names)
        except Exception as e:  # noqa: BLE001 - recorded, not hidden
            r["statsmodels"] = {"error": str(e)}
        out[name] = r
    import statsmodels

    json.dump(
        {
            "versions": {
                "python": platform.python_version(),
                "numpy": np.__version__,
                "scipy": scipy.__version__,
                "statsmodels": statsmodels.__version__,
            },
            "cases": out,
        },
        sys.stdout,
        indent=1,
        sort_keys=True,
    )
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
