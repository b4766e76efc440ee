#!/usr/bin/python3
"""Peer implementation of the fibreflow model in NumPy/SciPy.

A curved flexible fibre in 2-D viscous flow, as specified in
docs/model.md sections 1-6, written
the way a researcher would write it without the C++ engine:

* rest shape: a circular arc of curvature kappa (kappa = 0: straight), body
  frame with the midpoint at the origin and the midpoint tangent along +x;
* generalized coordinates q = (X, Y, phi, eta_1..eta_m), radial deflection
  u(s) = sum_i eta_i sin(i pi (s + L/2) / L), exactly as src/fibre_model.cpp;
* local resistive-force theory (Cox or local slender-body coefficients);
* M(q) qdot = F(q, t) - G q by composite Gauss-Legendre quadrature (same rule
  and node count as the C++ default) and numpy.linalg.solve;
* time integration by scipy.integrate.solve_ivp in the C++ engine's scaled
  state y = q / (L, L, 1, L, ..., L), so that the same rtol/atol mean the
  same thing (apart from the error norm: SciPy uses an RMS norm, Boost.Odeint
  the maximum norm).

Reads the fibreflow TOML case files (docs/case-file.md) for the flows the
peer benchmark needs: "simple-shear", "validation", "slot-channel" (from the
VTK cache file the C++ tool writes) and "gridded" (VTK legacy ASCII). There
is no wall contact: slot runs must end before the fibre reaches a wall.

Usage: fibre_scipy.py CASE.toml [--method RK45] [--rtol R --atol A]
                      [--repeat N] [--json]
"""

import argparse
import json
import math
import pathlib
import sys
import time
import tomllib
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

DEGREE = math.pi / 180.0
METHODS = ("RK45", "DOP853", "LSODA", "BDF", "Radau")

# [flow] keys of a slot-channel case and their names in the signature that
# fibreflow writes as the title (second line) of its VTK cache file.
SLOT_SIGNATURE_KEYS = {
    "channel_height": "H",
    "slot_width": "W",
    "slot_depth": "D",
    "upstream_length": "Lup",
    "downstream_length": "Ldown",
    "mean_velocity": "Uc",
    "slot_velocity_ratio": "ratio",
    "reynolds": "Re",
    "inflow": "inflow",
    "fine_spacing": "fine",
    "coarse_spacing": "coarse",
    "grading": "grading",
}


# ---- flows -------------------------------------------------------------------
# A flow is a callable U(points, t) -> velocities, both arrays of shape (N, 2).


class SimpleShearFlow:
    """U = (G (y - y0), 0)."""

    def __init__(self, shear_rate, reference_height=0.0):
        self.shear_rate = shear_rate
        self.reference_height = reference_height

    def __call__(self, points, t):
        velocity = np.zeros_like(points)
        velocity[:, 0] = self.shear_rate * (points[:, 1] - self.reference_height)
        return velocity


class ValidationFlow:
    """The thesis's static-deflection load: U = (U* (4 |y - yc| / Lref - 1), 0)."""

    def __init__(self, peak_velocity, centre_height, reference_length):
        self.peak_velocity = peak_velocity
        self.centre_height = centre_height
        self.reference_length = reference_length

    def __call__(self, points, t):
        velocity = np.zeros_like(points)
        distance = np.abs(points[:, 1] - self.centre_height)
        velocity[:, 0] = self.peak_velocity * (4.0 * distance / self.reference_length - 1.0)
        return velocity


class GriddedFlow:
    """Velocity on the nodes of a rectilinear grid, interpolated bilinearly.

    As src/gridded_flow.cpp: solid nodes carry zero velocity, a point is
    placed in the cell [x_i, x_{i+1}) (the last cell is closed), and points
    outside the grid see zero velocity. (The C++ class also interpolates a
    finite-difference gradient, but the equations of motion never use it.)
    """

    def __init__(self, x, y, u, v, solid):
        self.x = x  # (nx,) increasing
        self.y = y  # (ny,) increasing
        self.u = np.where(solid, 0.0, u)  # (ny, nx): row j is y[j]
        self.v = np.where(solid, 0.0, v)

    @classmethod
    def from_vtk(cls, path, vector_name="", mask_name="solid"):
        """Reads a VTK legacy ASCII RECTILINEAR_GRID with point data."""
        with open(path) as file:
            lines = file.read().splitlines()
        if len(lines) < 4 or not lines[0].startswith("# vtk DataFile"):
            raise ValueError(f"{path}: not a VTK legacy file")
        tokens = " ".join(lines[2:]).split()  # line 2 is a free title
        position = 0

        def take(count=1):
            nonlocal position
            chunk = tokens[position:position + count]
            if len(chunk) < count:
                raise ValueError(f"{path}: file ends early")
            position += count
            return chunk

        def expect(keyword):
            word = take()[0]
            if word.upper() != keyword:
                raise ValueError(f"{path}: expected {keyword}, found '{word}'")

        expect("ASCII")
        expect("DATASET")
        expect("RECTILINEAR_GRID")
        expect("DIMENSIONS")
        nx, ny, nz = (int(word) for word in take(3))
        if nz != 1:
            raise ValueError(f"{path}: only 2-D grids (z dimension 1) are supported")
        axes = []
        for keyword, count in (("X_COORDINATES", nx), ("Y_COORDINATES", ny), ("Z_COORDINATES", 1)):
            expect(keyword)
            take(2)  # count and type
            axes.append(np.array(take(count), dtype=float))
        expect("POINT_DATA")
        if int(take()[0]) != nx * ny:
            raise ValueError(f"{path}: POINT_DATA does not match DIMENSIONS")
        velocity = None
        solid = np.zeros((ny, nx), dtype=bool)
        while position < len(tokens):
            section = take()[0].upper()
            if section == "VECTORS":
                name, _ = take(2)
                values = np.array(take(3 * nx * ny), dtype=float).reshape(ny, nx, 3)
                if velocity is None and vector_name in ("", name):
                    velocity = values
            elif section == "SCALARS":
                name, _, word = take(3)
                components = 1
                if word.upper() != "LOOKUP_TABLE":
                    components = int(word)
                    expect("LOOKUP_TABLE")
                take()  # table name
                values = np.array(take(components * nx * ny), dtype=float)
                if name == mask_name:
                    solid = values.reshape(ny, nx, components)[:, :, 0] != 0.0
            else:
                raise ValueError(f"{path}: unsupported data section '{section}'")
        if velocity is None:
            raise ValueError(f"{path}: no velocity VECTORS found")
        return cls(axes[0], axes[1], velocity[:, :, 0], velocity[:, :, 1], solid)

    def __call__(self, points, t):
        px, py = points[:, 0], points[:, 1]
        inside = (px >= self.x[0]) & (px <= self.x[-1]) & (py >= self.y[0]) & (py <= self.y[-1])
        # Searching the interior nodes gives the cell index clamped to [0, n - 2].
        i = np.searchsorted(self.x[1:-1], px, side="right")
        j = np.searchsorted(self.y[1:-1], py, side="right")
        s = (px - self.x[i]) / (self.x[i + 1] - self.x[i])
        r = (py - self.y[j]) / (self.y[j + 1] - self.y[j])
        weights = ((1 - s) * (1 - r), s * (1 - r), (1 - s) * r, s * r)
        velocity = np.empty_like(points)
        for component, field in enumerate((self.u, self.v)):
            corners = (field[j, i], field[j, i + 1], field[j + 1, i], field[j + 1, i + 1])
            velocity[:, component] = sum(w * f for w, f in zip(weights, corners))
        velocity[~inside] = 0.0
        return velocity


# ---- the fibre -----------------------------------------------------------------


def composite_gauss_legendre(points, panels, a, b):
    """Nodes and weights of `panels` equal Gauss-Legendre panels on [a, b]."""
    x, w = np.polynomial.legendre.leggauss(points // panels)
    edges = np.linspace(a, b, panels + 1)
    half = 0.5 * np.diff(edges)[:, None]
    centre = 0.5 * (edges[:-1] + edges[1:])[:, None]
    return (centre + half * x).ravel(), (half * w).ravel()


class FibreModel:
    """Quadrature tables of the rest shape and the inertialess dynamics."""

    def __init__(self, length, curvature, bending_stiffness, modes, normal_resistance,
                 tangential_resistance, points, panels):
        self.length = length
        self.modes = modes
        self.kn = normal_resistance
        self.kt = tangential_resistance
        s, w = composite_gauss_legendre(points, panels, -0.5 * length, 0.5 * length)
        angle = curvature * s
        if curvature == 0.0:
            self.rest_position = np.column_stack((s, np.zeros_like(s)))
        else:  # 1 - cos a = 2 sin^2(a/2), free of cancellation
            self.rest_position = np.column_stack(
                (np.sin(angle), 2.0 * np.sin(0.5 * angle) ** 2)) / curvature
        self.rest_tangent = np.column_stack((np.cos(angle), np.sin(angle)))
        self.rest_normal = np.column_stack((np.sin(angle), -np.cos(angle)))
        wavenumbers = np.arange(1, modes + 1) * math.pi / length
        self.basis = np.sin(np.outer(wavenumbers, s + 0.5 * length))  # (m, N)
        self.modal_stiffness = (bending_stiffness * 0.5 * length
                                * (wavenumbers ** 2 - curvature ** 2) ** 2)
        self.normal_weights = normal_resistance * w
        self.tangential_weights = tangential_resistance * w
        self.scale = np.full(3 + modes, length)
        self.scale[2] = 1.0

    def velocity(self, q, t, flow):
        """qdot = M(q)^-1 (F(q, t) - G q), docs/model.md section 5."""
        c, s = math.cos(q[2]), math.sin(q[2])
        rotation = np.array([[c, -s], [s, c]])
        deflection = q[3:] @ self.basis
        body = self.rest_position + deflection[:, None] * self.rest_normal
        points = q[:2] + body @ rotation.T
        normal = self.rest_normal @ rotation.T
        tangent = self.rest_tangent @ rotation.T
        # Rows a_j = J_j.n and b_j = J_j.t at every node; for the rotation
        # J_phi.n = perp(p).nu with p the body-frame position (rotations
        # preserve dot products and commute with perp).
        perp = np.column_stack((-body[:, 1], body[:, 0]))
        a = np.vstack((normal.T, np.sum(perp * self.rest_normal, axis=1), self.basis))
        b = np.vstack((tangent.T, np.sum(perp * self.rest_tangent, axis=1),
                       np.zeros_like(self.basis)))
        flow_velocity = flow(points, t)
        normal_velocity = np.sum(flow_velocity * normal, axis=1)
        tangential_velocity = np.sum(flow_velocity * tangent, axis=1)
        resistance = (a * self.normal_weights) @ a.T + (b * self.tangential_weights) @ b.T
        force = a @ (self.normal_weights * normal_velocity) \
            + b @ (self.tangential_weights * tangential_velocity)
        force[3:] -= self.modal_stiffness * q[3:]
        return np.linalg.solve(resistance, force)


# ---- case files ------------------------------------------------------------------


@dataclass
class Case:
    """What one integration needs: model, flow, initial state and settings."""

    name: str
    model: FibreModel
    flow: object
    q0: np.ndarray
    start_time: float
    end_time: float
    method: str  # the C++ method named in the case file
    rtol: float
    atol: float


def resistance_coefficients(fluid, length, diameter):
    """(k_n, k_t) from [fluid], default Cox (docs/model.md section 3)."""
    viscosity = fluid.get("viscosity", 1.0e-3)
    choice = fluid.get("resistance", "cox")
    if choice == "given":
        return fluid["normal_resistance"], fluid["tangential_resistance"]
    log_aspect = math.log(2.0 * length / diameter)
    if choice == "cox":
        return 4.0 * math.pi * viscosity / log_aspect, 2.0 * math.pi * viscosity / log_aspect
    if choice == "local-sbt":
        return (4.0 * math.pi * viscosity / (log_aspect + 0.5),
                2.0 * math.pi * viscosity / (log_aspect - 0.5))
    raise ValueError(f"unknown resistance '{choice}'")


def slot_cache_flow(spec, folder, stem):
    """The slot-channel field from the VTK cache that fibreflow wrote.

    Refuses a cache whose signature (its title line) contradicts the
    [flow] keys given in the case: fibreflow would have re-solved it.
    """
    path = folder / spec.get("cache_file", stem + ".flow.vtk")
    if not path.exists():
        raise FileNotFoundError(f"{path}: no slot flow cache; run fibreflow on the case first")
    with open(path) as file:
        file.readline()
        signature = dict(item.split("=", 1) for item in file.readline().split() if "=" in item)
    for key, short in SLOT_SIGNATURE_KEYS.items():
        if key in spec:
            cached = signature.get(short)
            given = spec[key]
            same = cached == given if isinstance(given, str) else (
                cached is not None and math.isclose(float(cached), given, rel_tol=1e-5))
            if not same:
                raise ValueError(f"{path}: cached {short}={cached} but the case has {key} = {given}")
    return GriddedFlow.from_vtk(path)


def make_flow(spec, folder, stem, length, normal_resistance):
    """The flow of a [flow] table."""
    if spec.get("rotation_deg", 0.0) != 0.0 or any(spec.get("translation", [0.0, 0.0])):
        raise NotImplementedError("moved flows (rotation_deg, translation) are not supported")
    kind = spec["type"]
    if kind == "simple-shear":
        return SimpleShearFlow(spec["shear_rate"], spec.get("reference_height", 0.0))
    if kind == "validation":
        peak = spec["peak_velocity"] if "peak_velocity" in spec \
            else spec["peak_normal_load"] / normal_resistance
        return ValidationFlow(peak, spec.get("centre_height", 0.0),
                              spec.get("reference_length", length))
    if kind == "slot-channel":
        return slot_cache_flow(spec, folder, stem)
    if kind == "gridded":
        if spec.get("format", "vtk") != "vtk" or spec.get("length_unit", 1.0) != 1.0 \
                or spec.get("velocity_unit", 1.0) != 1.0:
            raise NotImplementedError("gridded flows: SI VTK files only")
        return GriddedFlow.from_vtk(folder / spec["file"], spec.get("vector", ""),
                                    spec.get("mask", "solid"))
    raise NotImplementedError(f"flow type '{kind}' is not supported by the peer")


def initial_state(initial, length, curvature, modes):
    """q0 from [initial]: midpoint form or the thesis's centre-of-curvature form."""
    if "centre_of_curvature" in initial:
        radius = 1.0 / curvature
        centre = initial["centre_of_curvature"]
        middle = initial["theta_deg"] * DEGREE + 0.5 * curvature * length
        placement = [centre[0] + radius * math.cos(middle), centre[1] + radius * math.sin(middle),
                     middle + 0.5 * math.pi]
    else:
        midpoint = initial.get("midpoint", [0.0, 0.0])
        placement = [midpoint[0], midpoint[1], initial.get("orientation_deg", 0.0) * DEGREE]
    amplitudes = initial.get("modal_amplitudes", [0.0] * modes)
    if len(amplitudes) != modes:
        raise ValueError(f"[initial] modal_amplitudes: expected {modes} amplitudes")
    return np.array(placement + list(amplitudes), dtype=float)


def load_case(path):
    """Reads a fibreflow case file (docs/case-file.md) into a Case."""
    path = pathlib.Path(path)
    with open(path, "rb") as file:
        data = tomllib.load(file)
    fibre = data["fibre"]
    length, diameter = fibre["length"], fibre["diameter"]
    if "radius_of_curvature" in fibre:
        curvature = 1.0 / fibre["radius_of_curvature"]
    else:
        curvature = fibre.get("arc_angle_deg", 0.0) * DEGREE / length
    modes = fibre.get("modes", 3)
    kn, kt = resistance_coefficients(data.get("fluid", {}), length, diameter)
    model = FibreModel(length, curvature, fibre["bending_stiffness"], modes, kn, kt,
                       fibre.get("quadrature_points", max(32, 4 * modes + 16)),
                       fibre.get("quadrature_panels", 2))
    integrator = data["integrator"]
    return Case(
        name=data.get("case", {}).get("name", path.stem),
        model=model,
        flow=make_flow(data["flow"], path.parent, path.stem, length, kn),
        q0=initial_state(data.get("initial", {}), length, curvature, modes),
        start_time=integrator.get("start_time", 0.0),
        end_time=integrator["end_time"],
        method=integrator.get("method", "rosenbrock4"),
        rtol=integrator.get("relative_tolerance", 1e-6),
        atol=integrator.get("absolute_tolerance", 1e-9),
    )


# ---- integration ---------------------------------------------------------------------


@dataclass
class Result:
    """Final state and cost of one integration."""

    q: np.ndarray
    wall_time_s: float
    rhs_evaluations: int  # all calls, including those of finite-difference Jacobians
    steps: int
    status: str


def integrate(case, method="RK45", rtol=None, atol=None):
    """Integrates the case with solve_ivp in the scaled state y = q / scale.

    The wall time covers solve_ivp only (no file reading or set-up).
    """
    rtol = case.rtol if rtol is None else rtol
    atol = case.atol if atol is None else atol
    model, flow, scale = case.model, case.flow, case.model.scale
    calls = 0

    def rhs(t, y):
        nonlocal calls
        calls += 1
        return model.velocity(y * scale, t, flow) / scale

    started = time.perf_counter()
    solution = solve_ivp(rhs, (case.start_time, case.end_time), case.q0 / scale, method=method,
                         rtol=rtol, atol=atol)
    wall_time = time.perf_counter() - started
    if not solution.success:
        raise RuntimeError(f"solve_ivp ({method}) failed: {solution.message}")
    return Result(q=solution.y[:, -1] * scale, wall_time_s=wall_time, rhs_evaluations=calls,
                  steps=solution.t.size - 1, status=solution.message)


def best_of(case, repeats, **settings):
    """The fastest of `repeats` identical integrations (they agree bit for bit)."""
    return min((integrate(case, **settings) for _ in range(repeats)),
               key=lambda result: result.wall_time_s)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("case", help="fibreflow case file (TOML)")
    parser.add_argument("--method", default="RK45", choices=METHODS, help="solve_ivp method")
    parser.add_argument("--rtol", type=float, help="relative tolerance (default: the case's)")
    parser.add_argument("--atol", type=float,
                        help="absolute tolerance on the scaled state (default: the case's)")
    parser.add_argument("--repeat", type=int, default=1, help="report the fastest of N runs")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)

    case = load_case(args.case)
    result = best_of(case, max(args.repeat, 1), method=args.method, rtol=args.rtol,
                     atol=args.atol)
    report = {
        "case": case.name,
        "method": args.method,
        "relative_tolerance": case.rtol if args.rtol is None else args.rtol,
        "absolute_tolerance": case.atol if args.atol is None else args.atol,
        "end_time_s": case.end_time,
        "q": result.q.tolist(),
        "wall_time_s": result.wall_time_s,
        "rhs_evaluations": result.rhs_evaluations,
        "steps": result.steps,
    }
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        print()
    else:
        print(f"{case.name}: {args.method}, rtol {report['relative_tolerance']:g}, "
              f"atol {report['absolute_tolerance']:g}, t = {case.end_time:g} s")
        print("q =", " ".join(f"{value:.12e}" for value in result.q))
        print(f"wall time {result.wall_time_s:.4f} s, {result.rhs_evaluations} RHS evaluations, "
              f"{result.steps} steps")


if __name__ == "__main__":
    main()
