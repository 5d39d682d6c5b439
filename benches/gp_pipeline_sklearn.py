#!/usr/bin/env python3
"""scikit-learn on the very matrices of pam's GP dynamics models (issue 14, `cargo bench
--bench speed -- gp-pipeline`).

Reads each pam model file (`pam fit-gp` JSON) given on the command line and, for every joint,
takes the GP's training inputs (`gp.x`, already standardised by pam, row-major n x d) and
targets (`gp.y`, as given), and fits

    GaussianProcessRegressor(
        kernel=ConstantKernel(1.0, (1e-5, 1e5)) * RBF(np.ones(d), (1e-5, 1e5))
               + WhiteKernel(1.0, (1e-5, 1e5)),
        normalize_y=True, n_restarts_optimizer=R, random_state=0)

(`gp_sklearn.regressor`: the kernel, bounds and first start of `pam fit-gp --kernel se`;
sklearn draws its R restarts log-uniformly over the whole bounds). One line per joint:

    sklearn_pipeline model <path> joint <j> n <n> d <d> fit_seconds <s> lml <value> pam_lml <value> starts <l0,l1,..>

(`starts`: the LML each sklearn optimiser start reached; `pam_lml`: the LML in pam's file).

Usage: python3 benches/gp_pipeline_sklearn.py R MODEL.json [MODEL.json ...]
"""

import json
import os
import sys
import time
import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gp_sklearn import regressor  # noqa: E402  (the same regressor as the GP speed bench)


def fit(x, y, restarts):
    starts = []
    g = regressor(x.shape[1], restarts, starts)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        g.fit(x, y)
    return time.perf_counter() - t0, g.log_marginal_likelihood_value_, starts


def main():
    restarts = int(sys.argv[1])
    for path in sys.argv[2:]:
        with open(path) as f:
            model = json.load(f)
        for jm in model["joints"]:
            gp = jm["gp"]
            n, d = gp["n"], gp["d"]
            x = np.array(gp["x"], dtype=float).reshape(n, d)
            y = np.array(gp["y"], dtype=float)
            secs, lml, starts = fit(x, y, restarts)
            print(
                f"sklearn_pipeline model {path} joint {jm['joint']} n {n} d {d} "
                f"fit_seconds {secs:.4f} lml {lml:.6f} pam_lml {gp['lml']:.6f} "
                f"starts {','.join(f'{s:.4f}' for s in starts)}",
                flush=True,
            )


if __name__ == "__main__":
    main()
