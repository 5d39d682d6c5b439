#!/usr/bin/env python3
"""scikit-optimize reference for the BO engine (issue 5): gp_minimize with EI on the test
functions of benches/speed.rs (`bench_bo`), same budget, same number of random initial
points, several seeds. One line per (function, seed):

    skopt_bo <function> seed <s> seconds <optimiser seconds> best <b1,b2,...>

`best`: the best value after each evaluation; `seconds`: wall time of gp_minimize less the
time spent in the objective (negligible for these functions).

Usage: python3 benches/bo_skopt.py FUNCTION BUDGET INITIAL SEED [SEED ...]

Ask/tell mode, for objectives that run in the Rust benchmark (the joint-tuning objective of
`pam tune-bo`): `python3 benches/bo_skopt.py asktell BUDGET INITIAL SEED LO,HI LO,HI ...`
prints each point to evaluate as one line of comma-separated numbers and reads its value as
one line from stdin; at the end it prints `seconds <optimiser seconds>` (ask + tell only).
"""
import math
import sys
import time

import numpy as np
from skopt import gp_minimize


def branin(x):
    a, b, c = 1.0, 5.1 / (4 * math.pi ** 2), 5 / math.pi
    r, s, t = 6.0, 10.0, 1 / (8 * math.pi)
    return a * (x[1] - b * x[0] ** 2 + c * x[0] - r) ** 2 + s * (1 - t) * math.cos(x[0]) + s


H6_A = np.array([[10, 3, 17, 3.5, 1.7, 8], [0.05, 10, 17, 0.1, 8, 14],
                 [3, 3.5, 1.7, 10, 17, 8], [17, 8, 0.05, 10, 0.1, 14]])
H6_P = 1e-4 * np.array([[1312, 1696, 5569, 124, 8283, 5886], [2329, 4135, 8307, 3736, 1004, 9991],
                        [2348, 1451, 3522, 2883, 3047, 6650], [4047, 8828, 8732, 5743, 1091, 381]])
H6_ALPHA = np.array([1.0, 1.2, 3.0, 3.2])


def hartmann6(x):
    x = np.asarray(x)
    return float(-np.sum(H6_ALPHA * np.exp(-np.sum(H6_A * (x - H6_P) ** 2, axis=1))))


FUNCS = {
    "branin": (branin, [(-5.0, 10.0), (0.0, 15.0)]),
    "hartmann6": (hartmann6, [(0.0, 1.0)] * 6),
}


def asktell():
    from skopt import Optimizer
    budget, initial, seed = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    space = [tuple(map(float, b.split(","))) for b in sys.argv[5:]]
    opt = Optimizer(space, base_estimator="GP", acq_func="EI", n_initial_points=initial,
                    random_state=seed)
    secs = 0.0
    for _ in range(budget):
        t = time.perf_counter()
        x = opt.ask()
        secs += time.perf_counter() - t
        print(",".join(repr(float(v)) for v in x), flush=True)
        y = float(sys.stdin.readline())
        t = time.perf_counter()
        opt.tell(x, y)
        secs += time.perf_counter() - t
    print(f"seconds {secs:.4f}", flush=True)


def main():
    if sys.argv[1] == "asktell":
        return asktell()
    name, budget, initial = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    f, space = FUNCS[name]
    for seed in map(int, sys.argv[4:]):
        spent = [0.0]

        def obj(x):
            t = time.perf_counter()
            v = f(x)
            spent[0] += time.perf_counter() - t
            return v

        t0 = time.perf_counter()
        r = gp_minimize(obj, space, acq_func="EI", n_calls=budget, n_initial_points=initial,
                        random_state=seed)
        secs = time.perf_counter() - t0 - spent[0]
        best = np.minimum.accumulate(r.func_vals)
        print(f"skopt_bo {name} seed {seed} seconds {secs:.4f} best "
              + ",".join(f"{v:.6g}" for v in best), flush=True)


if __name__ == "__main__":
    main()
