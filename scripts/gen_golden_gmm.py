#!/usr/bin/python3
"""Golden values for the GMM of the brightness model (tests/unit/test_gmm.cpp).

Seeded 2-D data sets and scikit-learn GaussianMixture's mean log-likelihood (`score`) after
fitting with full covariances, reg_covar=1e-6, 40 starts and tol=1e-6 (at scikit-learn's default
tol=1e-3 and few starts its over-specified fits land on seed-dependent local optima), K = 1..4. The data are
stored in the JSON, so the C++ test needs no Python. Run with Debian's python3 (sklearn 1.2):
    /usr/bin/python3 scripts/gen_golden_gmm.py > tests/golden/gmm.json
"""
import json
import sys

import numpy as np
import sklearn
from sklearn.mixture import GaussianMixture

N_INIT = 40  # enough starts that the fit is the global optimum, independent of the seed
TOL = 1e-6   # tight, so both implementations stop at the optimum, not near it
MAX_ITER = 2000


def blobs(rng, centres, n_per, scale):
    pts = []
    for c in centres:
        a = rng.normal(size=(2, 2)) * scale
        pts.append(rng.normal(size=(n_per, 2)) @ a + np.asarray(c))
    x = np.vstack(pts)
    rng.shuffle(x)
    return x


def datasets():
    rng = np.random.default_rng(20230613)
    out = {}
    # Standardised-[rho, alpha]-like: one correlated cloud.
    x = rng.normal(size=(120, 2)) @ np.array([[1.0, 0.6], [0.0, 0.5]])
    out["one_cloud"] = x
    out["two_blobs"] = blobs(rng, [(-2.0, 0.0), (2.0, 1.0)], 80, 0.6)
    out["three_blobs"] = blobs(rng, [(-3.0, -1.0), (0.0, 3.0), (3.0, -1.0)], 70, 0.7)
    out["four_blobs"] = blobs(rng, [(-4.0, -4.0), (-4.0, 4.0), (4.0, -4.0), (4.0, 4.0)], 50, 0.8)
    # Skewed, like the positive PSD feature: log-normal alpha against a bounded rho.
    rho = rng.beta(5.0, 2.0, size=150)
    alpha = np.exp(rng.normal(0.0, 0.7, size=150) + 2.0 * rho)
    y = np.column_stack([rho, alpha])
    out["skewed"] = (y - y.mean(0)) / y.std(0)
    return out


def main():
    cases = []
    for name, x in datasets().items():
        for k in (1, 2, 3, 4):
            g = GaussianMixture(n_components=k, covariance_type="full", reg_covar=1e-6, n_init=N_INIT,
                                tol=TOL, max_iter=MAX_ITER, init_params="kmeans", random_state=0).fit(x)
            cases.append({"name": name, "K": k, "score": float(g.score(x)), "converged": bool(g.converged_)})
    data = {name: x.tolist() for name, x in datasets().items()}
    json.dump({"generator": "scripts/gen_golden_gmm.py", "sklearn": sklearn.__version__, "numpy": np.__version__,
               "reg_covar": 1e-6, "n_init": N_INIT, "tol": TOL, "max_iter": MAX_ITER, "data": data, "cases": cases},
              sys.stdout, indent=None, separators=(",", ":"))
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
