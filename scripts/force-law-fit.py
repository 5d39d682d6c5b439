#!/usr/bin/env python3
"""How well pam's muscle force law can take the second simulator's (results/README.md).

Fits pam's static law (src/plant/sim.rs, `static_force`: Chou-Hannaford with the Tondu-Lopez
correction, less the rubber's resistance and the optional threshold) to sim2's static force
surface (sim2/main.rs: F = A p (1 - k / k_max(p)), k_max(p) = k_inf (1 - exp(-p / p_k))) by
least squares over the wrist's operating region (0.3-3 bar, rest contraction +-0.03), with
different sets of pam's parameters free, and prints the RMS and largest force error.

Needs numpy and scipy (`python3 -m pip install numpy scipy`); not part of the tests.
Run: python3 scripts/force-law-fit.py
"""
import numpy as np
from scipy.optimize import least_squares

BAR = 1e5
AREA = np.pi * 0.01**2  # pam's muscle_radius 10 mm
K0 = 0.05  # sim2's pretension is about 0.04-0.06


def sim2(p, k, A=2.3e-3, kinf=0.22, pk=1.2):
    """sim2's static force of one muscle (a seed-8 wrist muscle's figures, rounded)."""
    kmax = kinf * (1 - np.exp(-p / pk))
    return np.maximum(A * p * BAR * (1 - k / kmax), 0)


def pam(p, k, eps=1.41, rubber=250.0, threshold=0.0, braid_deg=27.5, gain=1.0):
    """pam's static force at rest contraction K0 (mckibben scale 1, no stretch: k >= 0)."""
    a0 = np.radians(braid_deg)
    a, b = 3 / np.tan(a0) ** 2, 1 / np.sin(a0) ** 2
    law = gain * p * BAR * AREA * (a * (1 - eps * k) ** 2 - b)
    return np.maximum(law - rubber * (k - K0) - threshold, 0)


P, K = np.meshgrid(np.linspace(0.3, 3, 28), np.linspace(K0 - 0.03, K0 + 0.03, 13))
P, K = P.ravel(), K.ravel()
Y = sim2(P, K)

FITS = [
    # name, free parameters, start, lower, upper
    ("epsilon, rubber (pam's defaults free)", ["eps", "rubber"], [1.41, 250], [1, 0], [3, 1e5]),
    ("+ braid angle, gain", ["eps", "rubber", "braid_deg", "gain"],
     [1.41, 250, 27.5, 1], [1, 0, 5, 0.2], [3, 1e5, 54, 5]),
    ("+ threshold", ["eps", "rubber", "threshold"], [1.41, 250, 0], [1, 0, 0], [3, 1e5, 1000]),
    ("+ threshold, braid angle", ["eps", "rubber", "threshold", "braid_deg"],
     [1.41, 250, 0, 27.5], [1, 0, 0, 5], [3, 1e5, 1000, 54]),
    ("+ threshold, gain", ["eps", "rubber", "threshold", "gain"],
     [1.41, 250, 0, 1], [1, 0, 0, 0.2], [3, 1e5, 1000, 5]),
]

print(f"sim2's force over the region: mean {Y.mean():.1f} N")
for name, keys, x0, lo, hi in FITS:
    r = least_squares(lambda x: pam(P, K, **dict(zip(keys, x))) - Y, x0, bounds=(lo, hi))
    fitted = ", ".join(f"{k} {v:.4g}" for k, v in zip(keys, r.x))
    rms = np.sqrt(np.mean(r.fun**2))
    print(f"{name:40s} RMS {rms:5.1f} N, largest {np.abs(r.fun).max():5.1f} N  ({fitted})")
