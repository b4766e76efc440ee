#!/usr/bin/python3
"""The built-in slot flow against OpenFOAM (docs/flow-solver.md#against-openfoam).

Builds an OpenFOAM case (blockMesh, simpleFoam, laminar) of the channel and
slot of fibreflow's default SlotChannelSpec (src/slot_flow.cpp): channel
H = 2 mm from x = -15 mm to 10 mm, slot W = 0.5 mm wide and D = 1 mm deep
centred at x = 0, developed (parabolic) inflow of mean U_c = 1 m/s, the
slot's bottom drawing U_s = 0.67 U_c with a parabolic profile, the channel's
end traction-free (p = 0, zero normal gradient of u). Runs it at each
Reynolds number (Re = U_c H / nu) and mesh level asked for, runs fibreflow's
own solver on the same flows (a case file with a `cache_file` writes its
field), and compares: u(y) at x = -2W, 0, 2W, v across the slot entrance
y = 0, the slot flux, the exit layer H_EL and the dividing streamline's
height at x = -2W.

    openfoam_slot.py [--fibreflow BIN] [--work DIR] [--reynolds 0.01 100]
                     [--levels 1 2] [--builtin-levels 1 2]
                     [--figure PNG] [--table MD] [--sample-dir DIR]

Mesh level L has the spacing 0.0125 mm / 2^(L-1) at the slot and walls,
growing by 1.25 per cell to 8 times that (level 1: the built-in default's
spacings). OpenFOAM comes from Debian's `openfoam` package (v1912); its
binaries need only WM_PROJECT_DIR (default /usr/share/openfoam). Finished
runs are kept in the work folder and reused (--rerun repeats them).
"""
import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# SlotChannelSpec's defaults (include/fibreflow/flow/slot_flow.hpp), SI.
H, W, D = 2.0e-3, 0.5e-3, 1.0e-3
L_UP, L_DOWN = 15.0e-3, 10.0e-3
U_C, RATIO = 1.0, 0.67
FINE, COARSE, GROWTH = 0.0125e-3, 0.1e-3, 1.25
DZ = 1.0e-4  # the OpenFOAM mesh's thickness (one cell, empty front and back)
STATIONS = (-2 * W, 0.0, 2 * W)
# SIMPLEC's stopping rule (initial residuals, OpenFOAM's normalisation) and
# the momentum equation's under-relaxation.
RESIDUAL_P, RESIDUAL_U, RELAX_U = 1e-8, 1e-9, 0.9


def level_spacing(level):
    fine = FINE / 2 ** (level - 1)
    return fine, 8.0 * fine


# ---------------------------------------------------------------- the mesh --

def edge_sections(length, fine, coarse, growth, at_start, at_end):
    """blockMesh multi-grading of one block edge: (length, cells, expansion)
    sections with cells of `fine` at the refined ends growing by about
    `growth` per cell up to `coarse`."""
    ends = int(at_start) + int(at_end)
    if ends == 0:
        return [(length, max(1, round(length / coarse)), 1.0)]
    n_g = max(1, round(math.log(coarse / fine) / math.log(growth)))
    r = (coarse / fine) ** (1.0 / n_g)
    l_g = fine * (r ** n_g - 1.0) / (r - 1.0)
    rest = length - ends * l_g
    if rest >= 0.5 * coarse:
        graded = (l_g, n_g, r ** (n_g - 1))
        out = [graded] if at_start else []
        out.append((rest, max(1, round(rest / coarse)), 1.0))
        if at_end:
            out.append((l_g, n_g, 1.0 / r ** (n_g - 1)))
        return out
    # Too short for the full run: graded runs from the refined ends meet.
    part = length / ends
    n = max(1, round(math.log(1.0 + part * (growth - 1.0) / fine) / math.log(growth)))
    out = [(part, n, growth ** (n - 1))] if at_start else []
    if at_end:
        out.append((part, n, 1.0 / growth ** (n - 1)))
    return out


def grading_text(sections):
    if len(sections) == 1:
        return f"{sections[0][2]:.10g}"
    return "(" + " ".join(f"({l:.10g} {n} {e:.10g})" for l, n, e in sections) + ")"


def cells(sections):
    return sum(n for _, n, _ in sections)


def mesh_layout(fine, coarse, growth=GROWTH):
    x_up = edge_sections(L_UP - W / 2, fine, coarse, growth, False, True)
    x_slot = [(W, max(4, round(W / fine)), 1.0)]
    x_down = edge_sections(L_DOWN - W / 2, fine, coarse, growth, True, False)
    y_slot = edge_sections(D, fine, coarse, growth, False, True)
    y_chan = edge_sections(H, fine, coarse, growth, True, True)
    return dict(x_up=x_up, x_slot=x_slot, x_down=x_down, y_slot=y_slot, y_chan=y_chan)


def block_mesh_dict(layout):
    X = (-L_UP, -W / 2, W / 2, L_DOWN)
    vertices, index = [], {}
    for z in (0.0, DZ):
        for name, (x, y) in [
                ("a", (X[0], 0)), ("b", (X[1], 0)), ("c", (X[2], 0)), ("d", (X[3], 0)),
                ("e", (X[0], H)), ("f", (X[1], H)), ("g", (X[2], H)), ("h", (X[3], H)),
                ("s", (X[1], -D)), ("t", (X[2], -D))]:
            index[name + ("0" if z == 0 else "1")] = len(vertices)
            vertices.append((x, y, z))

    def hexa(sw, se, ne, nw):
        return [index[p + "0"] for p in (sw, se, ne, nw)] + [index[p + "1"] for p in (sw, se, ne, nw)]

    def face(*corners):
        return "(" + " ".join(str(index[c]) for c in corners) + ")"

    g = {k: grading_text(v) for k, v in layout.items()}
    n = {k: cells(v) for k, v in layout.items()}
    blocks = [  # order fixes the cell numbering: A, B, C, S
        (hexa("a", "b", "f", "e"), n["x_up"], n["y_chan"], g["x_up"], g["y_chan"]),
        (hexa("b", "c", "g", "f"), n["x_slot"], n["y_chan"], g["x_slot"], g["y_chan"]),
        (hexa("c", "d", "h", "g"), n["x_down"], n["y_chan"], g["x_down"], g["y_chan"]),
        (hexa("s", "t", "c", "b"), n["x_slot"], n["y_slot"], g["x_slot"], g["y_slot"]),
    ]
    block_text = "\n".join(
        f"    hex ({' '.join(map(str, h))}) ({nx} {ny} 1) simpleGrading ({gx} {gy} 1)"
        for h, nx, ny, gx, gy in blocks)
    walls = [face("a0", "b0", "b1", "a1"), face("c0", "d0", "d1", "c1"),        # slotted wall
             face("e0", "e1", "f1", "f0"), face("f0", "f1", "g1", "g0"),        # upper wall
             face("g0", "g1", "h1", "h0"),
             face("s0", "b0", "b1", "s1"), face("t0", "t1", "c1", "c0")]        # slot's sides
    empty = []
    for h, *_ in blocks:
        empty.append("(" + " ".join(map(str, [h[0], h[3], h[2], h[1]])) + ")")
        empty.append("(" + " ".join(map(str, h[4:])) + ")")
    points = "\n".join(f"    ({x:.10g} {y:.10g} {z:.10g})" for x, y, z in vertices)
    return f"""{header("dictionary", "blockMeshDict")}
scale 1;
vertices
(
{points}
);
blocks
(
{block_text}
);
edges ();
boundary
(
    inlet {{ type patch; faces ({face("a0", "e0", "e1", "a1")}); }}
    outlet {{ type patch; faces ({face("d0", "d1", "h1", "h0")}); }}
    slotBottom {{ type patch; faces ({face("s0", "s1", "t1", "t0")}); }}
    walls {{ type wall; faces ({" ".join(walls)}); }}
    frontAndBack {{ type empty; faces ({" ".join(empty)}); }}
);
mergePatchPairs ();
"""


def header(cls, obj, location=None):
    where = f'\n    location    "{location}";' if location else ""
    return f"""FoamFile
{{
    version     2.0;
    format      ascii;
    class       {cls};{where}
    object      {obj};
}}"""


# ---------------------------------------------------- reading OpenFOAM files --

def strip_foam(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    return re.sub(r"FoamFile\s*\{.*?\}", "", text, count=1, flags=re.S)


def read_list(text, start=0):
    """The `N ( ... )` list at or after `start`: its body and where it ends."""
    m = re.compile(r"(\d+)\s*\(").search(text, start)
    depth, k = 0, m.end() - 1
    for k in range(m.end() - 1, len(text)):
        if text[k] == "(":
            depth += 1
        elif text[k] == ")":
            depth -= 1
            if depth == 0:
                break
    return int(m.group(1)), text[m.end():k], k + 1


def numbers(body):
    return np.array(body.replace("(", " ").replace(")", " ").split(), float)


def read_mesh(case):
    poly = os.path.join(case, "constant", "polyMesh")
    text = lambda name: strip_foam(open(os.path.join(poly, name)).read())
    n, body, _ = read_list(text("points"))
    points = numbers(body).reshape(n, 3)
    n, body, _ = read_list(text("faces"))
    faces = np.array(re.findall(r"4\((\d+) (\d+) (\d+) (\d+)\)", body), int)
    assert len(faces) == n, "every face of a blockMesh hex mesh is a quad"
    _, body, _ = read_list(text("owner"))
    owner = numbers(body).astype(int)
    _, body, _ = read_list(text("neighbour"))
    neighbour = numbers(body).astype(int)
    patches = {}
    for name, block in re.findall(r"(\w+)\s*\{([^{}]*)\}", text("boundary")):
        nf = re.search(r"nFaces\s+(\d+);", block)
        sf = re.search(r"startFace\s+(\d+);", block)
        if nf and sf:
            patches[name] = (int(sf.group(1)), int(nf.group(1)))
    centres = points[faces].mean(axis=1)
    lo, hi = points[faces].min(axis=1), points[faces].max(axis=1)
    ncell = owner.max() + 1
    cell = np.zeros((ncell, 3))
    np.add.at(cell, owner, centres)
    np.add.at(cell, neighbour, centres[: len(neighbour)])
    cell /= 6.0  # a hexahedron's centre: the mean of its six face centres
    return dict(points=points, faces=faces, owner=owner, neighbour=neighbour, patches=patches,
                face_centre=centres, face_lo=lo, face_hi=hi, cell=cell)


def read_internal(path, components):
    text = strip_foam(open(path).read())
    k = text.index("internalField")
    rest = text[k + len("internalField"):].lstrip()
    if rest.startswith("uniform"):
        raise ValueError(f"{path}: uniform internal field (the run did not start?)")
    n, body, _ = read_list(text, k)
    return numbers(body).reshape(n, components) if components > 1 else numbers(body)


def latest_time(case):
    times = []
    for name in os.listdir(case):
        try:
            value = float(name)
        except ValueError:
            continue
        if value > 0 and os.path.isdir(os.path.join(case, name)):
            times.append((value, name))
    if not times:
        raise RuntimeError(f"{case}: no solution written")
    return max(times)[1]


# --------------------------------------------------------- the OpenFOAM case --

def write_case(case, reynolds, fine, coarse, iterations):
    layout = mesh_layout(fine, coarse)
    os.makedirs(os.path.join(case, "system"), exist_ok=True)
    os.makedirs(os.path.join(case, "constant"), exist_ok=True)
    os.makedirs(os.path.join(case, "0"), exist_ok=True)
    nu = U_C * H / reynolds

    def put(path, text):
        with open(os.path.join(case, path), "w") as handle:
            handle.write(text)

    put("system/blockMeshDict", block_mesh_dict(layout))
    put("system/controlDict", f"""{header("dictionary", "controlDict")}
application simpleFoam;
startFrom startTime;
startTime 0;
stopAt endTime;
endTime {iterations};
deltaT 1;
writeControl timeStep;
writeInterval {iterations};
purgeWrite 0;
writeFormat ascii;
writePrecision 14;
writeCompression off;
timeFormat general;
timePrecision 8;
runTimeModifiable false;
""")
    # Central differences throughout, as in the built-in solver; the mesh is
    # orthogonal, so no non-orthogonal correction.
    put("system/fvSchemes", f"""{header("dictionary", "fvSchemes")}
ddtSchemes {{ default steadyState; }}
gradSchemes {{ default Gauss linear; }}
divSchemes
{{
    default none;
    div(phi,U) bounded Gauss linear;
    div((nuEff*dev2(T(grad(U))))) Gauss linear;
}}
laplacianSchemes {{ default Gauss linear corrected; }}
interpolationSchemes {{ default linear; }}
snGradSchemes {{ default corrected; }}
""")
    put("system/fvSolution", f"""{header("dictionary", "fvSolution")}
solvers
{{
    p {{ solver GAMG; smoother GaussSeidel; tolerance 1e-13; relTol 0.05; maxIter 200; }}
    U {{ solver smoothSolver; smoother symGaussSeidel; tolerance 1e-14; relTol 0.05; }}
}}
SIMPLE
{{
    nNonOrthogonalCorrectors 0;
    consistent yes;
    residualControl {{ p {RESIDUAL_P:g}; U {RESIDUAL_U:g}; }}
}}
relaxationFactors {{ equations {{ U {RELAX_U:g}; }} fields {{ p 1; }} }}
""")
    put("constant/transportProperties", f"""{header("dictionary", "transportProperties")}
transportModel Newtonian;
nu {nu:.10g};
""")
    put("constant/turbulenceProperties", f"""{header("dictionary", "turbulenceProperties")}
simulationType laminar;
""")
    put("0/p", f"""{header("volScalarField", "p", "0")}
dimensions [0 2 -2 0 0 0 0];
internalField uniform 0;
boundaryField
{{
    inlet {{ type zeroGradient; }}
    outlet {{ type fixedValue; value uniform 0; }}
    slotBottom {{ type zeroGradient; }}
    walls {{ type zeroGradient; }}
    frontAndBack {{ type empty; }}
}}
""")
    return layout


def write_velocity(case, mesh, initial=None):
    """0/U with the inflow and slot profiles at the patch faces, scaled so
    their discrete fluxes are exactly U_c H and U_s W (as the built-in
    solver does); inside, rest or the field `initial` (a coarser level's
    solution: SIMPLE's iterations from rest grow with the mesh in slow,
    nearly Stokes flow)."""
    def patch(name):
        start, n = mesh["patches"][name]
        return slice(start, start + n)
    inlet, bottom = patch("inlet"), patch("slotBottom")
    y = mesh["face_centre"][inlet, 1] / H
    dy = mesh["face_hi"][inlet, 1] - mesh["face_lo"][inlet, 1]
    u = 6.0 * y * (1.0 - y)
    u *= U_C * H / np.sum(u * dy)
    x = mesh["face_centre"][bottom, 0]
    dx = mesh["face_hi"][bottom, 0] - mesh["face_lo"][bottom, 0]
    v = 1.5 * (1.0 - (2.0 * x / W) ** 2)
    v *= -RATIO * U_C * W / np.sum(v * dx)
    vec = lambda a, b: "\n".join(f"({p:.14g} {q:.14g} 0)" for p, q in zip(a, b))
    inside = "uniform (0 0 0)"
    if initial is not None:
        u0, v0 = initial(mesh["cell"][:, 0], mesh["cell"][:, 1])
        inside = f"nonuniform List<vector> {len(u0)}\n(\n{vec(u0, v0)}\n)"
    with open(os.path.join(case, "0", "U"), "w") as handle:
        handle.write(f"""{header("volVectorField", "U", "0")}
dimensions [0 1 -1 0 0 0 0];
internalField {inside};
boundaryField
{{
    inlet {{ type fixedValue; value nonuniform List<vector> {len(u)}
(
{vec(u, np.zeros_like(u))}
);
    }}
    slotBottom {{ type fixedValue; value nonuniform List<vector> {len(v)}
(
{vec(np.zeros_like(v), v)}
);
    }}
    outlet {{ type zeroGradient; }}
    walls {{ type noSlip; }}
    frontAndBack {{ type empty; }}
}}
""")


def foam(case, *command, log):
    if shutil.which(command[0]) is None:
        raise SystemExit(f"openfoam_slot: {command[0]} not found: install OpenFOAM "
                         f"(apt-get install openfoam) and run this again")
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", "/usr/share/openfoam")
    with open(os.path.join(case, log), "w") as out:
        subprocess.run(["nice", "-n", "10", *command, "-case", case], stdout=out,
                       stderr=subprocess.STDOUT, env=env, check=True)


def run_openfoam(work, reynolds, level, rerun=False, initial=None, iterations=20000):
    fine, coarse = level_spacing(level)
    case = os.path.join(work, f"openfoam_re{reynolds:g}_level{level}")
    result = os.path.join(case, "result.npz")
    if os.path.exists(result) and not rerun:
        return dict(np.load(result, allow_pickle=True))
    if os.path.exists(case):
        shutil.rmtree(case, ignore_errors=True)
    start = time.time()
    layout = write_case(case, reynolds, fine, coarse, iterations)
    foam(case, "blockMesh", log="log.blockMesh")
    mesh = read_mesh(case)
    write_velocity(case, mesh, initial)
    mesh_time = time.time() - start
    foam(case, "simpleFoam", log="log.simpleFoam")
    wall = time.time() - start
    log = open(os.path.join(case, "log.simpleFoam")).read()
    steps = re.findall(r"^Time = (\d+)", log, flags=re.M)
    converged = "converged in" in log
    last = latest_time(case)
    U = read_internal(os.path.join(case, last, "U"), 3)
    phi = read_internal(os.path.join(case, last, "phi"), 1)
    data = extract(mesh, layout, U, phi)
    data.update(reynolds=reynolds, level=level, fine=fine, coarse=coarse, wall_time=wall,
                mesh_time=mesh_time, iterations=int(steps[-1]) if steps else 0,
                converged=converged, cells=len(mesh["cell"]), started_from=getattr(initial, "level", 0))
    np.savez(result, **data)
    return data


def extract(mesh, layout, U, phi):
    """Cell-centre fields of the four blocks as structured arrays, and the
    fluxes through the slot entrance's faces."""
    n = {k: cells(v) for k, v in layout.items()}
    sizes = [n["x_up"] * n["y_chan"], n["x_slot"] * n["y_chan"], n["x_down"] * n["y_chan"],
             n["x_slot"] * n["y_slot"]]
    starts = np.concatenate([[0], np.cumsum(sizes)])
    shapes = [(n["y_chan"], n["x_up"]), (n["y_chan"], n["x_slot"]), (n["y_chan"], n["x_down"]),
              (n["y_slot"], n["x_slot"])]
    blocks = []
    for b in range(4):
        part = slice(starts[b], starts[b + 1])
        c = mesh["cell"][part].reshape(*shapes[b], 3)
        # blockMesh numbers a block's cells x fastest: check that it did.
        assert np.allclose(c[:, :, 0], c[:1, :, 0]) and np.allclose(c[:, :, 1], c[:, :1, 1])
        blocks.append((c[0, :, 0], c[:, 0, 1], U[part].reshape(*shapes[b], 3)))
    chan_x = np.concatenate([blocks[b][0] for b in range(3)])
    chan_u = np.concatenate([blocks[b][2][:, :, 0] for b in range(3)], axis=1)
    chan_v = np.concatenate([blocks[b][2][:, :, 1] for b in range(3)], axis=1)
    # Slot entrance: internal faces from the block over the slot (B) into the slot (S).
    nin = len(mesh["neighbour"])
    owner, neighbour = mesh["owner"][:nin], mesh["neighbour"]
    entrance = np.nonzero((owner >= starts[1]) & (owner < starts[2]) & (neighbour >= starts[3]))[0]
    order = np.argsort(mesh["face_centre"][entrance, 0])
    entrance = entrance[order]
    ex = mesh["face_centre"][entrance, 0]
    dx = mesh["face_hi"][entrance, 0] - mesh["face_lo"][entrance, 0]
    flux = phi[entrance] / DZ  # m^2/s per unit depth, downward positive
    inlet_start, inlet_n = mesh["patches"]["inlet"]
    inlet = slice(inlet_start, inlet_start + inlet_n)
    return dict(chan_x=chan_x, chan_y=blocks[0][1], chan_u=chan_u, chan_v=chan_v,
                over_slot=np.arange(n["x_up"], n["x_up"] + n["x_slot"]),
                slot_x=blocks[3][0], slot_y=blocks[3][1], slot_u=blocks[3][2][:, :, 0],
                slot_v=blocks[3][2][:, :, 1], entrance_x=ex, entrance_dx=dx,
                entrance_v=-flux / dx, slot_flux=flux.sum(),
                inlet_y=mesh["face_centre"][inlet, 1],
                inlet_dy=mesh["face_hi"][inlet, 1] - mesh["face_lo"][inlet, 1])


class FoamField:
    """Velocity anywhere in the OpenFOAM solution: linear interpolation
    between cell centres, with the walls' zero velocity and the slot
    entrance's face velocity as the edges' values."""

    def __init__(self, d, ratio=None):
        from scipy.interpolate import RegularGridInterpolator as RGI
        ratio = RATIO if ratio is None else ratio  # U_s / U_c at the slot's bottom
        cx, cy, sx, sy = d["chan_x"], d["chan_y"], d["slot_x"], d["slot_y"]
        # Values on y = 0 over the slot: v from the faces' fluxes, u between
        # the cells above and below, weighted by distance.
        wa, wb = -sy[-1], cy[0]
        u0 = (wa * d["chan_u"][0, d["over_slot"]] + wb * d["slot_u"][-1]) / (wa + wb)
        v0 = np.interp(sx, d["entrance_x"], d["entrance_v"])
        # Channel grid: cell centres, the walls y = 0 and H, the slot's edges
        # x = +-W/2, the inlet and outlet.
        xs = np.concatenate([[-L_UP], cx, [-W / 2, W / 2], [L_DOWN]])
        order = np.argsort(xs)
        xs = xs[order]

        def chan(values, wall_row):
            inner = np.concatenate([values[:, :1], values,
                                    np.array([np.interp(-W / 2, cx, r) for r in values])[:, None],
                                    np.array([np.interp(W / 2, cx, r) for r in values])[:, None],
                                    values[:, -1:]], axis=1)[:, order]
            return np.vstack([wall_row, inner, np.zeros(len(xs))])
        bottom_u, bottom_v = np.zeros(len(xs)), np.zeros(len(xs))
        over = (xs > -W / 2) & (xs < W / 2)
        bottom_u[over] = np.interp(xs[over], sx, u0)
        bottom_v[over] = np.interp(xs[over], sx, v0)
        ys = np.concatenate([[0.0], cy, [H]])
        u = chan(d["chan_u"], bottom_u)
        v = chan(d["chan_v"], bottom_v)
        # The inlet column holds the prescribed profile (as the built-in's nodes do).
        y_rel = ys / H
        profile = 6 * y_rel * (1 - y_rel)
        profile *= U_C * H / np.trapz(profile, ys)
        u[:, 0], v[:, 0] = profile, 0.0
        self.chan = (RGI((ys, xs), u), RGI((ys, xs), v))
        sxs = np.concatenate([[-W / 2], sx, [W / 2]])
        sys_ = np.concatenate([[-D], sy, [0.0]])
        pad = lambda values, top: np.pad(np.vstack([values[:1] * 0, values, top[None, :]]),
                                         ((0, 0), (1, 1)))
        su = pad(d["slot_u"], u0)
        sv = pad(d["slot_v"], v0)
        # The bottom row: the prescribed parabola (u = 0).
        bottom = 1.5 * (1 - (2 * sxs / W) ** 2)
        bottom *= -ratio * U_C * W / np.trapz(bottom, sxs)
        su[0], sv[0] = 0.0, bottom
        self.slot = (RGI((sys_, sxs), su), RGI((sys_, sxs), sv))

    def __call__(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        p = np.stack([y.ravel(), x.ravel()], axis=1)
        u, v = np.zeros(len(p)), np.zeros(len(p))
        in_chan = (p[:, 0] >= 0) & (p[:, 0] <= H) & (p[:, 1] >= -L_UP) & (p[:, 1] <= L_DOWN)
        in_slot = (p[:, 0] < 0) & (p[:, 0] >= -D) & (np.abs(p[:, 1]) <= W / 2)
        for mask, (fu, fv) in ((in_chan, self.chan), (in_slot, self.slot)):
            if mask.any():
                u[mask], v[mask] = fu(p[mask]), fv(p[mask])
        return u.reshape(x.shape), v.reshape(x.shape)


# ------------------------------------------------------ the built-in solver --

def read_vtk(path):
    """x, y, u[j, i], v[j, i] from fibreflow's VTK RECTILINEAR_GRID."""
    with open(path) as handle:
        title = [handle.readline(), handle.readline()][1].strip()
        tokens = handle.read().split()
    k = tokens.index("DIMENSIONS")
    nx, ny = int(tokens[k + 1]), int(tokens[k + 2])
    k = tokens.index("X_COORDINATES")
    x = np.array(tokens[k + 3: k + 3 + nx], float)
    k = tokens.index("Y_COORDINATES")
    y = np.array(tokens[k + 3: k + 3 + ny], float)
    k = tokens.index("VECTORS")
    vec = np.array(tokens[k + 3: k + 3 + 3 * nx * ny], float).reshape(ny, nx, 3)
    return title, x, y, vec[:, :, 0], vec[:, :, 1]


class BuiltinField:
    """fibreflow's nodal field, interpolated bilinearly as GriddedFlowField does."""

    def __init__(self, path):
        from scipy.interpolate import RegularGridInterpolator as RGI
        self.title, self.x, self.y, self.u, self.v = read_vtk(path)
        self.fu = RGI((self.y, self.x), self.u)
        self.fv = RGI((self.y, self.x), self.v)

    def __call__(self, x, y):
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        p = np.stack([y.ravel(), x.ravel()], axis=1)
        return self.fu(p).reshape(x.shape), self.fv(p).reshape(x.shape)


def run_builtin(work, binary, reynolds, level, rerun=False):
    fine, coarse = level_spacing(level)
    folder = os.path.join(work, f"builtin_re{reynolds:g}_level{level}")
    os.makedirs(folder, exist_ok=True)
    field = os.path.join(folder, "slot.flow.vtk")
    timing = os.path.join(folder, "timing.json")
    if os.path.exists(field) and os.path.exists(timing) and not rerun:
        return BuiltinField(field), json.load(open(timing))
    if os.path.exists(field):
        os.remove(field)
    with open(os.path.join(folder, "case.toml"), "w") as handle:
        handle.write(f"""# Written by tools/openfoam_slot.py: only the flow matters.
[case]
name = "openfoam_check"
[fibre]
length = 3.6e-3
diameter = 3.0e-5
bending_stiffness = 4.4e-12
modes = 3
[flow]
type = "slot-channel"
reynolds = {reynolds!r}
fine_spacing = {fine!r}
coarse_spacing = {coarse!r}
cache_file = "slot.flow.vtk"
[initial]
midpoint = [-10.25e-3, 0.3e-3]
[integrator]
end_time = 1.0e-5
""")
    start = time.time()
    subprocess.run([binary, "run", "case.toml", "-o", "out", "--force", "-q"], cwd=folder,
                   check=True, stdout=subprocess.DEVNULL)
    info = dict(wall_time=time.time() - start)
    f = BuiltinField(field)
    info["nodes"] = [len(f.x), len(f.y)]
    json.dump(info, open(timing, "w"))
    return f, info


# ---------------------------------------------------------- the comparison --

SAMPLE_README = """# OpenFOAM samples of the slot flow

OpenFOAM v1912 (simpleFoam, laminar, SIMPLEC, central differences) solutions
of the default slot channel (docs/slot.md: H = 2 mm, W = 0.5 mm, D = 1 mm,
developed inflow of mean U_c = 1 m/s, U_s / U_c = 0.67 through the slot's
bottom, traction-free outlet), resampled on a coarse rectilinear grid
around the slot by `tools/openfoam_slot.py --sample-dir` (bilinear between
OpenFOAM's cell centres, walls' zero velocity and the slot entrance's face
velocities). CSV for `read_csv_field`: columns x, y (m), u, v (m/s), solid
(1 inside the wall); nodes on the walls are at rest. Checked by
tests/test_openfoam_sample.cpp; see docs/flow-solver.md#against-openfoam.

"""

Y_PROFILE = np.linspace(0.0, H, 401)
X_ENTRANCE = np.linspace(-W / 2, W / 2, 201)


def profiles(field):
    out = {}
    for x0 in STATIONS:
        out[f"u{x0:+.4g}"] = field(np.full_like(Y_PROFILE, x0), Y_PROFILE)[0]
    out["v_entrance"] = field(X_ENTRANCE, np.zeros_like(X_ENTRANCE))[1]
    return out


def dividing_height(field, x0, flux):
    """The height at x0 below which the flow carries `flux` (the dividing
    streamline's height there)."""
    y = np.linspace(0.0, H, 4001)
    u = field(np.full_like(y, x0), y)[0]
    q = np.concatenate([[0.0], np.cumsum(0.5 * (u[1:] + u[:-1]) * np.diff(y))])
    return float(np.interp(flux, q, y))


def quantities(field, slot_flux):
    """Point values and derived heights of one solution (SI)."""
    q = {}
    for x0, name in zip(STATIONS, ("-2W", "0", "+2W")):
        for y0, yname in ((H / 2, "H/2"), (0.25e-3, "0.25 mm")):
            q[f"u({name}, {yname}) / U_c"] = float(field(x0, y0)[0]) / U_C
    q["v(0, 0) / U_c"] = float(field(0.0, 0.0)[1]) / U_C
    q["v(0, -0.25 mm) / U_c"] = float(field(0.0, -0.25e-3)[1]) / U_C
    q["v(W/4, 0) / U_c"] = float(field(W / 4, 0.0)[1]) / U_C
    q["slot flux / (U_c W)"] = slot_flux / (U_C * W)
    q["H_EL / H"] = dividing_height(field, -L_UP, slot_flux) / H
    q["dividing height at -2W / H"] = dividing_height(field, -2 * W, slot_flux) / H
    return q


def builtin_slot_flux(field):
    """Flux of the built-in field through y = 0 (trapezoid over its nodes)."""
    j = int(np.argmin(np.abs(field.y)))
    inside = np.abs(field.x) <= W / 2 + 1e-12
    return float(-np.trapz(field.v[j, inside], field.x[inside]))


def foam_trapezoid_flux(d):
    """Flux through y = 0 by the trapezoid rule over the face velocities
    and the corners' zero, as an interpolating reader sees it."""
    x = np.concatenate([[-W / 2], d["entrance_x"], [W / 2]])
    v = np.concatenate([[0.0], d["entrance_v"], [0.0]])
    return float(-np.trapz(v, x))


def write_sample(field, path, xs=None, ys=None):
    """A rectilinear sample around the slot for read_csv_field (by default
    a coarse one): columns x, y, u, v, solid (m, m/s); nodes on walls at
    rest, nodes inside the wall solid."""
    if xs is None:
        xs = np.concatenate([[-1.5e-3, -1.0e-3, -0.5e-3], np.linspace(-W / 2, W / 2, 17),
                             [0.5e-3, 1.0e-3, 1.5e-3]])
    if ys is None:
        ys = np.array([-0.5e-3, -0.25e-3, 0.0, 0.05e-3, 0.1e-3, 0.25e-3, 0.5e-3, 1.0e-3,
                       1.5e-3, H])
    X, Y = np.meshgrid(xs, ys)
    u, v = field(X, Y)
    solid = (Y < 0) & (np.abs(X) > W / 2)
    wall = ((Y == 0) | (Y == H)) & (np.abs(X) >= W / 2) | ((Y < 0) & (np.abs(X) == W / 2))
    u[solid | wall], v[solid | wall] = 0.0, 0.0
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as out:
        out.write("x,y,u,v,solid\n")
        for xv, yv, uv, vv, sv in zip(X.ravel(), Y.ravel(), u.ravel(), v.ravel(), solid.ravel()):
            out.write(f"{xv:.6g},{yv:.6g},{uv:.6g},{vv:.6g},{int(sv)}\n")


def figure(path, builtin, foam_fields, labels):
    """Top: u(y) at the three stations and v(x) across the slot entrance,
    the finest fibreflow grid (lines) and the finest OpenFOAM mesh (circles).
    Bottom: fibreflow - OpenFOAM in % of U_c, for each fibreflow grid."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 4, figsize=(14, 7.5), gridspec_kw=dict(height_ratios=[2, 1]))
    colours = ["tab:blue", "tab:red", "tab:green", "tab:purple"]
    styles = [":", "--", "-"]
    keys = [f"u{x0:+.4g}" for x0 in STATIONS] + ["v_entrance"]
    for k, (re_, grids) in enumerate(builtin.items()):
        c = colours[k]
        pf = profiles(foam_fields[re_][1])
        names = list(grids)
        pb = profiles(grids[names[-1]])
        for a, key in enumerate(keys):
            top, bottom = axes[0, a], axes[1, a]
            if key == "v_entrance":
                top.plot(X_ENTRANCE * 1e3, pb[key], "-", color=c, lw=1.5)
                top.plot(X_ENTRANCE[::8] * 1e3, pf[key][::8], "o", color=c, ms=4, mfc="none")
            else:
                top.plot(pb[key], Y_PROFILE * 1e3, "-", color=c, lw=1.5,
                         label=f"{names[-1]}, {labels[re_]}")
                top.plot(pf[key][::12], Y_PROFILE[::12] * 1e3, "o", color=c, ms=4, mfc="none",
                         label=f"{foam_fields[re_][0]}, {labels[re_]}")
            for g, name in enumerate(names):
                diff = 100 * (profiles(grids[name])[key] - pf[key]) / U_C
                style = styles[g - len(names)]
                if key == "v_entrance":
                    bottom.plot(X_ENTRANCE * 1e3, diff, style, color=c, lw=1.2)
                else:
                    bottom.plot(Y_PROFILE * 1e3, diff, style, color=c, lw=1.2,
                                label=f"{name} - {foam_fields[re_][0]}, {labels[re_]}")
    for a, x0 in enumerate(STATIONS):
        name = {0: "-2W", 1: "0", 2: "+2W"}[a]
        axes[0, a].set_title(f"u at x = {name} ({x0 * 1e3:g} mm)")
        axes[0, a].set_xlabel("u / U_c")
        axes[0, a].set_ylabel("y (mm)")
        axes[1, a].set_xlabel("y (mm)")
        axes[1, a].set_xlim(0, H * 1e3)
    axes[0, 3].set_title("v across the slot entrance (y = 0)")
    axes[0, 3].set_ylabel("v / U_c")
    axes[1, 3].set_xlabel("x (mm)")
    axes[1, 3].set_xlim(axes[0, 3].get_xlim())
    axes[1, 0].set_ylabel("fibreflow - OpenFOAM (% of U_c)")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    axes[1, 0].legend(fontsize=6, loc="lower left")
    for a in axes.ravel():
        a.grid(alpha=0.3)
    for a in axes[1]:
        a.set_ylim(-2, 2)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=80)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fibreflow", default=os.path.join(ROOT, "build", "release", "apps",
                                                        "fibreflow"))
    ap.add_argument("--work", default=os.path.join(ROOT, "build", "openfoam-slot"))
    ap.add_argument("--reynolds", type=float, nargs="+", default=[0.01, 100.0])
    ap.add_argument("--levels", type=int, nargs="+", default=[1, 2],
                    help="OpenFOAM mesh levels (the last is the reference)")
    ap.add_argument("--builtin-levels", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--figure", default=None)
    ap.add_argument("--table", default=None, help="write the Markdown tables here")
    ap.add_argument("--sample-dir", default=None,
                    help="write the finest OpenFOAM fields' CSV samples here")
    ap.add_argument("--rerun", action="store_true", help="repeat finished runs")
    ap.add_argument("--from-rest", action="store_true",
                    help="start each OpenFOAM run from rest, not from the previous level's field")
    args = ap.parse_args(argv)
    bad = [r for r in args.reynolds if not (r > 0.0 and math.isfinite(r))]
    if bad:
        ap.error(f"--reynolds must be positive and finite (OpenFOAM's nu = U_c H / Re; "
                 f"0.01 stands for Stokes flow), got {bad[0]:g}")
    if min(args.levels + args.builtin_levels) < 1:
        ap.error("--levels and --builtin-levels must be >= 1")
    if not os.access(args.fibreflow, os.X_OK):
        raise SystemExit(f"openfoam_slot: {args.fibreflow} is not an executable fibreflow "
                         f"(build it, or give --fibreflow)")
    os.makedirs(args.work, exist_ok=True)
    lines = []
    say = lambda text="": (print(text), lines.append(text))
    ref_builtin, ref_foam, labels, samples = {}, {}, {}, []
    for re_ in args.reynolds:
        labels[re_] = f"Re = {re_:g}"
        foam_runs, initial = {}, None
        for level in args.levels:
            d = run_openfoam(args.work, re_, level, args.rerun,
                             None if args.from_rest else initial)
            d["trapezoid_flux"] = foam_trapezoid_flux(d)
            foam_runs[level] = (FoamField(d), d)
            initial = foam_runs[level][0]
            initial.level = level
            print(f"OpenFOAM Re={re_:g} level {level}: {int(d['cells'])} cells, "
                  f"{int(d['iterations'])} iterations, converged {bool(d['converged'])}, "
                  f"{float(d['wall_time']):.1f} s", file=sys.stderr)
        builtin_runs = {}
        for level in args.builtin_levels:
            builtin_runs[level] = run_builtin(args.work, args.fibreflow, re_, level, args.rerun)
        # The built-in solver's discrete slot flux is U_s W to rounding (its
        # profiles are scaled so, tests/test_slot_flow.cpp); its nodal field's
        # trapezoid flux is a row of its own.
        columns = [(f"fibreflow L{lv}", f, RATIO * U_C * W) for lv, (f, _) in builtin_runs.items()]
        columns += [(f"OpenFOAM L{lv}", f, float(d["slot_flux"])) for lv, (f, d) in
                    foam_runs.items()]
        values = [quantities(f, q) for _, f, q in columns]
        for k, (_, f, _) in enumerate(columns):
            values[k]["slot flux of the nodal field, trapezoid / (U_c W)"] = (
                builtin_slot_flux(f) if k < len(builtin_runs) else
                foam_runs[args.levels[k - len(builtin_runs)]][1]["trapezoid_flux"]) / (U_C * W)
        nb = len(builtin_runs)
        say(f"### Re = {re_:g}")
        say()
        say("| quantity | " + " | ".join(c[0] for c in columns) +
            f" | {columns[nb - 1][0]} - {columns[-1][0]} |")
        say("| --- " * (len(columns) + 2) + "|")
        for key in values[0]:
            row = [v[key] for v in values]
            say(f"| {key} | " + " | ".join(f"{r:.4f}" for r in row) +
                f" | {row[nb - 1] - row[-1]:+.4f} |")
        reference = profiles(columns[-1][1])
        corner = np.abs(X_ENTRANCE) <= W / 2 - FINE
        for key, name in (("u-0.001", "u(y) at -2W"), ("u+0", "u(y) at 0"),
                          ("u+0.001", "u(y) at +2W"), ("v_entrance", "v(x) at y = 0")):
            for part, label in ((slice(None), ""), (corner, ", corner cells out")):
                if key != "v_entrance" and label:
                    continue
                row = [float(np.max(np.abs(profiles(f)[key][part] - reference[key][part]))) / U_C
                       for _, f, _ in columns[:-1]]
                say(f"| largest difference along {name}{label} | " +
                    " | ".join(f"{r:.4f}" for r in row) + " | (reference) | |")
        say()
        say("runs: " + "; ".join(
            f"OpenFOAM L{lv} {int(d['cells'])} cells {int(d['iterations'])} iterations "
            f"{'from L' + str(int(d['started_from'])) + ' ' if d.get('started_from', 0) else ''}"
            f"{float(d['wall_time']):.0f} s" for lv, (_, d) in foam_runs.items()) + "; " +
            "; ".join(f"fibreflow L{lv} {i['nodes'][0]} x {i['nodes'][1]} nodes "
                      f"{i['wall_time']:.1f} s" for lv, (_, i) in builtin_runs.items()))
        say()
        ff = columns[-1][1]
        ref_builtin[re_] = {f"fibreflow L{lv}": f for lv, (f, _) in builtin_runs.items()}
        ref_foam[re_] = (columns[-1][0], ff)
        if args.sample_dir:
            lv, (_, d) = list(foam_runs.items())[-1]
            name = f"slot_re{re_:g}.csv"
            write_sample(ff, os.path.join(args.sample_dir, name))
            samples.append(f"- `{name}`: Re = {re_:g} (nu = {U_C * H / re_:g} m^2/s), mesh level "
                           f"{lv} ({int(d['cells'])} cells, {d['fine'] * 1e3:g} mm at the slot); "
                           f"the full field's flux through the slot entrance "
                           f"{float(d['slot_flux']):.6g} m^2/s.")
    if args.sample_dir:
        with open(os.path.join(args.sample_dir, "README.md"), "w") as out:
            out.write(SAMPLE_README + "\n".join(samples) + "\n")
    if args.figure:
        figure(args.figure, ref_builtin, ref_foam, labels)
    if args.table:
        with open(args.table, "w") as out:
            out.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
