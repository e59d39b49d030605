#!/usr/bin/python3
"""Golden values for server/study's statistics -> tests/golden/anova.json.

One-way repeated-measures ANOVA by the textbook formulas (sums of squares of the two-way
subjects x conditions layout; Greenhouse-Geisser epsilon from the double-centred covariance;
Mauchly's W on orthonormal contrasts with its chi-square approximation), p values from
scipy.stats, cross-checked against statsmodels' AnovaRM when it is installed
(python3-statsmodels); pairwise paired t-tests by scipy.stats.ttest_rel with Holm's step-down
adjustment; and special-function values (scipy.special.betainc, gammaincc, scipy.stats sf).

Run with Debian's interpreter:  /usr/bin/python3 scripts/gen_golden_anova.py
"""
import itertools
import json
import os
import sys

import numpy as np
from scipy import special, stats

# Fixed data sets: rows = subjects, columns = conditions.
DATASETS = {
    # 10 subjects x 3 methods, reaching-time-like values; the third condition's spread differs
    # from the others, so sphericity is doubtful.
    "three_conditions": [
        [21.5, 27.0, 30.1], [24.0, 26.5, 35.2], [19.8, 25.1, 22.4], [26.3, 29.9, 41.0],
        [22.1, 24.8, 27.7], [25.7, 31.2, 33.3], [20.4, 23.9, 25.0], [23.3, 28.4, 38.6],
        [27.9, 30.5, 29.8], [22.6, 26.0, 31.9],
    ],
    # 6 subjects x 4 conditions
    "four_conditions": [
        [45, 50, 55, 70], [42, 42, 45, 50], [36, 41, 43, 40], [39, 35, 40, 60],
        [51, 55, 59, 64], [44, 49, 56, 71],
    ],
    # 12 subjects x 3 conditions, compatible with sphericity (Mauchly p ~ 0.5)
    "spherical": [
        [11.3, 12.0, 12.6], [5.7, 7.2, 7.6], [10.1, 10.4, 11.3], [9.2, 9.6, 9.8],
        [8.3, 9.8, 11.4], [8.6, 9.6, 11.1], [6.0, 7.4, 8.9], [9.1, 9.8, 10.9],
        [6.3, 9.6, 9.2], [12.0, 14.2, 15.2], [9.0, 9.6, 11.1], [8.5, 10.4, 10.8],
    ],
    # 5 subjects x 2 conditions (F = t^2, epsilon = 1)
    "two_conditions": [[3.1, 4.0], [2.8, 3.9], [3.5, 3.6], [4.1, 5.2], [2.9, 3.3]],
}


def rm_anova(y):
    y = np.asarray(y, dtype=float)
    n, k = y.shape
    grand = y.mean()
    ss_cond = n * ((y.mean(axis=0) - grand) ** 2).sum()
    ss_subj = k * ((y.mean(axis=1) - grand) ** 2).sum()
    ss_total = ((y - grand) ** 2).sum()
    ss_err = ss_total - ss_cond - ss_subj
    df1, df2 = k - 1, (n - 1) * (k - 1)
    F = (ss_cond / df1) / (ss_err / df2)
    p = stats.f.sf(F, df1, df2)
    S = np.cov(y, rowvar=False, ddof=1)
    D = S - S.mean(axis=0, keepdims=True) - S.mean(axis=1, keepdims=True) + S.mean()
    eps = np.trace(D) ** 2 / ((k - 1) * (D ** 2).sum())
    p_gg = stats.f.sf(F, df1 * eps, df2 * eps)
    out = dict(n=n, k=k, ss_conditions=ss_cond, ss_subjects=ss_subj, ss_error=ss_err, df1=df1, df2=df2,
               F=F, p=p, gg_epsilon=eps, p_gg=p_gg, partial_eta2=ss_cond / (ss_cond + ss_err))
    if k > 2:
        # Helmert contrasts, orthonormalised
        C = np.zeros((k - 1, k))
        for i in range(k - 1):
            C[i, : i + 1] = 1.0
            C[i, i + 1] = -(i + 1)
            C[i] /= np.linalg.norm(C[i])
        Sc = C @ S @ C.T
        pp = k - 1
        W = np.linalg.det(Sc) / (np.trace(Sc) / pp) ** pp
        chi2 = -((n - 1) - (2 * pp * pp + pp + 2) / (6 * pp)) * np.log(W)
        out["mauchly_w"] = W
        out["mauchly_p"] = stats.chi2.sf(chi2, pp * (pp + 1) / 2 - 1)
    else:
        out["mauchly_w"] = 1.0
        out["mauchly_p"] = 1.0
    return out


def statsmodels_check(y, expected):
    try:
        import pandas as pd
        from statsmodels.stats.anova import AnovaRM
    except ImportError:
        return None
    y = np.asarray(y, dtype=float)
    n, k = y.shape
    df = pd.DataFrame([(s, c, y[s, c]) for s in range(n) for c in range(k)], columns=["subject", "cond", "value"])
    res = AnovaRM(df, "value", "subject", within=["cond"]).fit().anova_table
    F, p = float(res["F Value"].iloc[0]), float(res["Pr > F"].iloc[0])
    assert abs(F - expected["F"]) <= 1e-9 * abs(F), (F, expected["F"])
    assert abs(p - expected["p"]) <= 1e-9 * max(p, 1e-300) + 1e-15, (p, expected["p"])
    return {"F": F, "p": p}


def pairwise(y):
    y = np.asarray(y, dtype=float)
    k = y.shape[1]
    rows = []
    for a, b in itertools.combinations(range(k), 2):
        r = stats.ttest_rel(y[:, a], y[:, b])
        rows.append(dict(a=a, b=b, mean_diff=float((y[:, a] - y[:, b]).mean()), t=float(r.statistic),
                         df=y.shape[0] - 1, p=float(r.pvalue)))
    # Holm step-down
    order = sorted(range(len(rows)), key=lambda i: rows[i]["p"])
    m, running = len(rows), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, rows[i]["p"] * (m - rank)))
        rows[i]["p_holm"] = running
    return rows


def main():
    out = {"generator": "scripts/gen_golden_anova.py", "scipy": __import__("scipy").__version__,
           "numpy": np.__version__, "datasets": {}}
    for name, y in DATASETS.items():
        a = rm_anova(y)
        check = statsmodels_check(y, a)
        out["datasets"][name] = {"y": y, "anova": {k: float(v) for k, v in a.items()}, "pairwise": pairwise(y),
                                 "statsmodels": check}
    betas = []
    for a, b, x in [(0.5, 0.5, 0.3), (1.0, 1.0, 0.42), (2.0, 3.0, 0.4), (5.0, 2.5, 0.9), (10.0, 10.0, 0.5),
                    (0.1, 20.0, 0.001), (30.0, 0.7, 0.98), (150.0, 200.0, 0.44), (4.5, 0.5, 0.999999),
                    (1e-3, 1e-3, 0.5), (7.0, 1.0, 0.2), (3.0, 9.0, 0.05)]:
        betas.append({"a": a, "b": b, "x": x, "value": float(special.betainc(a, b, x))})
    gammas = []
    for a, x in [(0.5, 0.2), (1.0, 2.0), (3.0, 2.5), (10.0, 15.0), (2.5, 0.01), (50.0, 40.0), (1.0, 0.0)]:
        gammas.append({"a": a, "x": x, "q": float(special.gammaincc(a, x))})
    f_sf = [{"f": f, "df1": d1, "df2": d2, "p": float(stats.f.sf(f, d1, d2))}
            for f, d1, d2 in [(3.2, 2, 18), (10.5, 1.37, 12.3), (0.4, 3, 15), (25.0, 2, 98), (1.0, 5, 5)]]
    t_sf = [{"t": t, "df": d, "p": float(2 * stats.t.sf(abs(t), d))}
            for t, d in [(2.262, 9), (-3.5, 4), (0.1, 30), (12.0, 7), (1.96, 1000)]]
    chi2_sf = [{"x": x, "df": d, "p": float(stats.chi2.sf(x, d))} for x, d in [(5.99, 2), (1.0, 5), (20.0, 9)]]
    out.update(incomplete_beta=betas, incomplete_gamma_q=gammas, f_sf=f_sf, t_sf_two_sided=t_sf, chi2_sf=chi2_sf)
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "golden", "anova.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print("wrote", os.path.normpath(path), file=sys.stderr)


if __name__ == "__main__":
    main()
