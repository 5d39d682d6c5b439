#!/usr/bin/env python3
"""scikit-optimize reference for the BO engine (issue 5), driven by `bench_bo` in
benches/speed.rs: skopt's ask/tell Optimizer with a GP and EI, which is what gp_minimize(...,
acq_func="EI") builds (Matern-5/2 GP with noise, normalize_y, acquisition by 10 000 points
then L-BFGS-B from the 5 best), for an objective evaluated on the Rust side.

Usage: python3 benches/bo_skopt.py BUDGET INITIAL SEED LO,HI [LO,HI ...]

Protocol on stdin/stdout:
1. stdin: `told K`, then K lines `x_1,...,x_d,y`: observations told before any ask (a
   design shared with pam's optimiser; K = 0 lets skopt draw its own INITIAL random points);
2. then BUDGET - K times: one line on stdout, the point to evaluate (comma-separated), and
   its value as one line on stdin;
3. at the end, `seconds <s>` on stdout: the time spent in ask and tell (the optimiser's own
   work, the objective excluded).
"""
import sys
import time

from skopt import Optimizer


def main():
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    budget, initial, seed = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    space = [tuple(map(float, b.split(","))) for b in sys.argv[4:]]
    opt = Optimizer(space, base_estimator="GP", acq_func="EI", n_initial_points=initial,
                    random_state=seed)
    head = sys.stdin.readline().split()
    if len(head) != 2 or head[0] != "told":
        sys.exit("bo_skopt.py: expected `told K` first")
    told = int(head[1])
    secs = 0.0
    for _ in range(told):
        v = [float(t) for t in sys.stdin.readline().split(",")]
        t = time.perf_counter()
        opt.tell(v[:-1], v[-1])
        secs += time.perf_counter() - t
    for _ in range(budget - told):
        t = time.perf_counter()
        x = opt.ask()
        secs += time.perf_counter() - t
        print(",".join(repr(float(v)) for v in x), flush=True)
        y = float(sys.stdin.readline())
        t = time.perf_counter()
        opt.tell(x, y)
        secs += time.perf_counter() - t
    print(f"seconds {secs:.4f}", flush=True)


if __name__ == "__main__":
    main()
