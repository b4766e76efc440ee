#!/usr/bin/env python3
"""Static elastica in the validation flow, solved independently of fibreflow.

A straight fibre along y, its middle at the origin, in U = (U*(4|y|/L - 1), 0)
(the thesis's validation flow, docs/validation.md), at several multiples of
the thesis's load F_max = k_n U* = 9.6e-3 N/m. By symmetry about y = 0 only
the upper half s in [0, L/2] is solved, in the frame moving with the fibre's
steady velocity V (along x):

    x' = cos(theta), y' = sin(theta), theta' = M / EI,
    N' = -f,  M' = -(t x N),  f = K(theta) (U(y) - V e_x),
    K = k_n n n^T + k_t t t^T  (local resistive-force theory),

N the force of the outer part on the inner, M the bending moment;
boundary conditions theta(0) = pi/2, x(0) = y(0) = 0, N_x(0) = 0 (the two
halves' drags cancel), N(L/2) = 0, M(L/2) = 0, with V the unknown
parameter. SciPy's solve_bvp, continued in the load from 0.1.

Writes tests/data/elastica_validation_flow.csv: rest arc angle (deg; 0 is
straight), load factor, the free end's position relative to the middle (x,
y in m) and V (m/s). A curved fibre is a circular arc symmetric about its
middle, theta0' = kappa0 (theta' = kappa0 + M/EI), its centre of curvature
on the -x side (it bulges toward +x at its middle, against the flow there).
"""
import csv
import math
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_bvp

L = 3.0e-3
EI = 1.0e-11
D = 3.0e-5
MU = 1.0e-3
F_MAX = 9.6e-3
EPS = 1.0 / math.log(2.0 * L / D)  # Cox coefficients
KN = 4.0 * math.pi * MU * EPS
KT = 2.0 * math.pi * MU * EPS
U_STAR = F_MAX / KN


# Solved in units of L (lengths), F_max (force per length), F_max L (force),
# F_max L^2 (moment) and U* (velocity): bending stiffness B = EI / (F_max L^3).
B = EI / (F_MAX * L**3)
RATIO = KT / KN


def rhs(load, kappa0=0.0):
    """kappa0: rest curvature in 1/L (a circular arc, symmetric about s = 0)."""
    def f(s, z, p):
        x, y, th, nx, ny, m = z
        v = p[0]
        ux = load * (4.0 * np.abs(y) - 1.0) - v
        tx, ty = np.cos(th), np.sin(th)
        nxv, nyv = -ty, tx
        un = nxv * ux
        ut = tx * ux
        fx = un * nxv + RATIO * ut * tx
        fy = un * nyv + RATIO * ut * ty
        return np.vstack([tx, ty, kappa0 + m / B, -fx, -fy, -(tx * ny - ty * nx)])

    return f


def bc(za, zb, p):
    return np.array([za[0], za[1], za[2] - math.pi / 2, za[3], zb[3], zb[4], zb[5]])


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "tests/data/elastica_validation_flow.csv"
    rows = []
    for arc_deg, loads, wanted in [(0.0, np.concatenate([np.linspace(0.1, 1.0, 10), np.linspace(1.5, 10.0, 18),
                                                          np.linspace(11.0, 50.0, 40)]), {1.0, 10.0, 50.0}),
                                   (30.0, np.linspace(0.1, 1.0, 10), {1.0})]:
        kappa0 = math.radians(arc_deg)  # in 1/L: kappa0 L = arc angle
        s = np.linspace(0.0, 0.5, 201)
        z = np.zeros((6, s.size))
        z[2] = math.pi / 2 + kappa0 * s  # the rest shape as the first guess
        z[1] = s
        if kappa0:
            z[0] = -(1.0 - np.cos(kappa0 * s)) / kappa0
            z[1] = np.sin(kappa0 * s) / kappa0
        p = [0.0]
        for load in loads:
            sol = solve_bvp(rhs(load, kappa0), bc, s, z, p, tol=1e-9, max_nodes=100000)
            if not sol.success:
                raise SystemExit(f"solve_bvp failed at load {load}: {sol.message}")
            s, z, p = sol.x, sol.y, sol.p
            for w in wanted:
                if abs(load - w) < 1e-9:
                    rows.append((arc_deg, w, z[0, -1] * L, z[1, -1] * L, p[0] * U_STAR,
                                 sol.rms_residuals.max()))
    rows.sort()
    with open(out, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["arc_angle_deg", "load_factor", "end_x_m", "end_y_m", "velocity_m_s",
                         "max_rms_residual"])
        for row in rows:
            writer.writerow([f"{row[0]:g}", f"{row[1]:g}"] + [f"{v:.12e}" for v in row[2:]])
    for row in rows:
        print(f"arc {row[0]:g} deg, load {row[1]:g}: end ({row[2]:.6e}, {row[3]:.6e}) m, V = {row[4]:.6e} m/s")


if __name__ == "__main__":
    main()
