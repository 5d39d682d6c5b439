#!/usr/bin/env python3
"""scikit-learn reference for the GP speed requirement (thesis 3.2.1, Eqs. 2.9-2.11, 3.8).

Reads the raw little-endian f64 files the Rust speed benchmark (`bench_gp` in
benches/speed.rs) writes into DIR:

    gp_x_<N>.f64   training inputs, row-major, shape (N, D)
    gp_y_<N>.f64   training targets, shape (N,)
    gp_xs.f64      prediction inputs, row-major, shape (M, D)

and for each N fits

    GaussianProcessRegressor(
        kernel=ConstantKernel(1.0, (1e-5, 1e5)) * RBF(np.ones(D), (1e-5, 1e5))
               + WhiteKernel(1.0, (1e-5, 1e5)),
        normalize_y=True, n_restarts_optimizer=R, random_state=0)

(the kernel, bounds and starts of `pam::gp::Gp::fit` with `restarts = R`), then times
`predict(xs, return_std=True)`. One line per N:

    sklearn_gp N <n> fit_seconds <s> lml <value> predict_seconds <s> evaluations <k> starts <l0,l1,..>

(`starts`: the LML each optimiser start reached; the optimiser is sklearn's own default,
scipy's L-BFGS-B as `GaussianProcessRegressor._constrained_optimization` calls it, wrapped
only to record each start's result.)

Usage: python3 benches/gp_sklearn.py DIR D R N [N ...]
For a fair timing, run without the OpenBLAS overrides this machine may set:
    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python3 benches/gp_sklearn.py ...
"""

import sys
import time
import warnings

import numpy as np
import scipy.optimize
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as C


def read(path: str, n_cols: int) -> np.ndarray:
    x = np.fromfile(path, dtype="<f8")
    if x.size % n_cols:
        sys.exit(f"{path}: {x.size} values is not a multiple of {n_cols} columns")
    return x.reshape(-1, n_cols)


def regressor(d: int, restarts: int, per_start: list) -> GaussianProcessRegressor:
    """pam's kernel, bounds and starts in sklearn: constant x RBF-ARD + white noise, bounds
    1e-5..1e5, normalize_y, `restarts` restarts (random_state 0), with sklearn's own
    optimiser recording the LML each start reaches in `per_start`."""
    kernel = C(1.0, (1e-5, 1e5)) * RBF(np.ones(d), (1e-5, 1e5)) + WhiteKernel(1.0, (1e-5, 1e5))

    def optimizer(obj_func, initial_theta, bounds):
        # Exactly sklearn's "fmin_l_bfgs_b" branch of _constrained_optimization.
        res = scipy.optimize.minimize(
            obj_func, initial_theta, method="L-BFGS-B", jac=True, bounds=bounds
        )
        per_start.append(-res.fun)
        return res.x, res.fun

    return GaussianProcessRegressor(
        kernel=kernel,
        normalize_y=True,
        n_restarts_optimizer=restarts,
        random_state=0,
        optimizer=optimizer,
    )


def main() -> None:
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    folder, d, restarts = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    xs = read(f"{folder}/gp_xs.f64", d)
    warnings.simplefilter("ignore", ConvergenceWarning)
    for n in map(int, sys.argv[4:]):
        x = read(f"{folder}/gp_x_{n}.f64", d)
        y = read(f"{folder}/gp_y_{n}.f64", 1).ravel()
        per_start = []
        gp = regressor(d, restarts, per_start)
        # Count likelihood evaluations (the optimiser's calls) without changing them.
        calls = [0]
        lml = gp.log_marginal_likelihood

        def counted(*args, **kwargs):
            calls[0] += 1
            return lml(*args, **kwargs)

        gp.log_marginal_likelihood = counted
        start = time.perf_counter()
        gp.fit(x, y)
        fit_s = time.perf_counter() - start
        start = time.perf_counter()
        mean, std = gp.predict(xs, return_std=True)
        pred_s = time.perf_counter() - start
        assert np.all(np.isfinite(mean)) and np.all(np.isfinite(std))
        print(
            f"sklearn_gp N {n} fit_seconds {fit_s:.4f} "
            f"lml {gp.log_marginal_likelihood_value_:.10g} "
            f"predict_seconds {pred_s:.4f} evaluations {calls[0]} "
            f"starts {','.join(f'{v:.3f}' for v in per_start)}",
            flush=True,
        )


if __name__ == "__main__":
    main()
