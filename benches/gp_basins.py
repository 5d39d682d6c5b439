#!/usr/bin/env python3
"""Which optima of the GP marginal likelihood a joint of a `pam fit-gp` model file has, and
how often scipy's L-BFGS-B (scikit-learn's optimiser) reaches each from random starts in
pam's restart box (issue 14: pam's LML against sklearn's, one joint at a time).

Usage: python3 benches/gp_basins.py MODEL.json JOINT_INDEX [STARTS] [SEED]

For the joint it prints
1. pam's result and each of pam's starts (from the model file);
2. sklearn's fit with 2 restarts (random_state 0) on the very same matrices, each start's LML;
3. the LML along the straight line from pam's optimum to sklearn's (a dip between them means
   two basins, not an early stop on one ridge);
4. where a tight L-BFGS-B goes from pam's optimum (an early stop would move on);
5. the LML scipy's L-BFGS-B reaches from STARTS (default 16) starts drawn log-uniform in
   pam's restart box (lengthscales 0.1x-10x each input's spread, signal variance 0.1-10,
   noise variance 1e-4-0.5: `gp::restart_box`).
"""
import json
import sys
import warnings

import numpy as np
import scipy.optimize

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from gp_sklearn import regressor  # noqa: E402


def main() -> None:
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    warnings.simplefilter("ignore")
    model = json.load(open(sys.argv[1]))
    joint = int(sys.argv[2])
    starts = int(sys.argv[3]) if len(sys.argv) > 3 else 16
    seed = int(sys.argv[4]) if len(sys.argv) > 4 else 1
    g = model["joints"][joint]["gp"]
    n, d = g["n"], g["d"]
    x = np.array(g["x"]).reshape(n, d)
    y = np.array(g["y"])
    h = g["hyper"]
    pam = np.array([h["log_signal_var"]] + h["log_lengthscale"] + [h["log_noise_var"]])
    print(f"pam: LML {g['lml']:.4f}; starts " +
          ", ".join(f"{s['lml']:.4f} ({s['stopped']})" for s in g["starts"]))
    per_start = []
    reg = regressor(d, 2, per_start).fit(x, y)
    print("sklearn: LML {:.4f}; starts {}".format(
        reg.log_marginal_likelihood_value_, ", ".join(f"{v:.4f}" for v in per_start)))
    print(f"sklearn's LML at pam's optimum: {reg.log_marginal_likelihood(pam):.4f}")
    sk = reg.kernel_.theta
    line = [reg.log_marginal_likelihood((1 - a) * pam + a * sk) for a in np.linspace(0, 1, 11)]
    print("line pam -> sklearn: " + " ".join(f"{v:.3f}" for v in line))

    def negative(theta):
        lml, grad = reg.log_marginal_likelihood(theta, eval_gradient=True)
        return -lml, -grad

    tight = scipy.optimize.minimize(negative, pam, method="L-BFGS-B", jac=True,
                                    bounds=reg.kernel_.bounds,
                                    options=dict(ftol=1e-15, gtol=1e-12, maxiter=5000))
    print(f"scipy L-BFGS-B (ftol 1e-15, gtol 1e-12) from pam's optimum: {-tight.fun:.4f}, "
          f"moved {np.abs(tight.x - pam).max():.2e} in log hyperparameters")
    spread = x.std(axis=0)
    lo = np.r_[np.log(0.1), np.log(0.1 * spread), np.log(1e-4)]
    hi = np.r_[np.log(10.0), np.log(10.0 * spread), np.log(0.5)]
    rng = np.random.RandomState(seed)
    reached = []
    for _ in range(starts):
        res = scipy.optimize.minimize(negative, rng.uniform(lo, hi), method="L-BFGS-B",
                                      jac=True, bounds=reg.kernel_.bounds)
        reached.append(-res.fun)
    print(f"scipy L-BFGS-B from {starts} starts in pam's restart box: " +
          " ".join(f"{v:.3f}" for v in sorted(reached)))


if __name__ == "__main__":
    main()
