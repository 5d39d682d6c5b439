#!/usr/bin/env python3
"""scikit-learn reference timing for the k-means speed requirement (thesis section 3.2.2).

Reads the raw little-endian f64 matrix that the Rust speed benchmark writes
(`pam::cluster::benchmark_data(100_000, 10, 0)`: i.i.d. standard normal values,
row-major, shape (100000, 10)), runs
KMeans(n_clusters=100, n_init=1, init='k-means++', algorithm='lloyd', random_state=0,
max_iter=300, tol=1e-4) three times and prints one line:

    sklearn_kmeans_seconds <median> inertia <value> iterations <n>

Usage: python3 benches/kmeans_sklearn.py DATA.f64 [N_COLS]
For a fair timing, run without the OpenBLAS overrides this machine may set:
    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python3 benches/kmeans_sklearn.py DATA.f64
"""

import statistics
import sys
import time

import numpy as np
from sklearn.cluster import KMeans


def main() -> None:
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    n_cols = int(sys.argv[2]) if len(sys.argv) == 3 else 10
    x = np.fromfile(sys.argv[1], dtype="<f8")
    if x.size % n_cols:
        sys.exit(f"{sys.argv[1]}: {x.size} values is not a multiple of {n_cols} columns")
    x = x.reshape(-1, n_cols)
    times, fit = [], None
    for _ in range(3):
        km = KMeans(
            n_clusters=100,
            n_init=1,
            init="k-means++",
            algorithm="lloyd",
            random_state=0,
            max_iter=300,
            tol=1e-4,
        )
        start = time.perf_counter()
        fit = km.fit(x)
        times.append(time.perf_counter() - start)
    print(
        f"sklearn_kmeans_seconds {statistics.median(times):.3f} "
        f"inertia {fit.inertia_:.10g} iterations {fit.n_iter_}"
    )


if __name__ == "__main__":
    main()
