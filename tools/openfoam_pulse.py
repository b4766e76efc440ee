#!/usr/bin/python3
"""The pulse solved in time against OpenFOAM's pimpleFoam (docs/pulsation.md#against-openfoam).

The slot channel of tools/openfoam_slot.py (H = 2 mm, W = 0.5 mm, D = 1 mm,
developed inflow of mean U_c = 1 m/s) with a sinusoidal slot flow,
U_s(t) = 0.67 U_c (1 + A sin(2 pi f t)), at Re = U_c H / nu:

1. OpenFOAM: the steady flow at the mean (simpleFoam, as openfoam_slot.py),
   then pimpleFoam from it (backward differences in time, central in
   space, PIMPLE iterated to convergence each step) with the slot's bottom
   profile scaled in time (timeVaryingMappedFixedValue), for `--periods`
   periods; the last period's fields, resampled on a rectilinear grid
   (openfoam_slot.py's FoamField), are written as a time series of CSV
   fields (`series/`).
2. fibreflow: the same flow solved in time (`[flow.pulse]` with reynolds
   > 0) on the same grid spacings, probed at the same points and times
   (`fibreflow probe`); the quasi-steady Stokes superposition beside it to
   show the size of the unsteadiness; and the OpenFOAM series imported
   (`[flow] files`) and probed, which checks the import route.
3. Compared with OpenFOAM at the sample points over the period: u and v
   (largest and RMS difference, in U_c), and the pulse's oscillating part
   alone (each field minus its own period mean at each point).

    openfoam_pulse.py [--fibreflow BIN] [--work DIR] [--reynolds 100]
                      [--frequency 100] [--amplitude 0.5] [--periods 5]
                      [--level 1] [--table MD]
"""
import argparse
import math
import os
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import openfoam_slot as base  # noqa: E402

STEPS = 256     # pimpleFoam steps a period
SAMPLES = 32    # fields kept a period (every 8th step)


def vector_field(values):
    return f"{len(values)}\n(\n" + "\n".join(f"({a:.14g} {b:.14g} {c:.14g})" for a, b, c in
                                             values) + "\n)\n"


def write_pulse_case(steady_case, case, period, amplitude, periods):
    """The pimpleFoam case: steady_case's mesh, its converged fields as the
    start, and the slot's bottom profile at every step's time."""
    if os.path.exists(case):
        shutil.rmtree(case)
    os.makedirs(os.path.join(case, "0"))
    shutil.copytree(os.path.join(steady_case, "constant"), os.path.join(case, "constant"))
    shutil.copytree(os.path.join(steady_case, "system"), os.path.join(case, "system"))
    last = base.latest_time(steady_case)
    for name in ("U", "p"):
        shutil.copy(os.path.join(steady_case, last, name), os.path.join(case, "0", name))
    mesh = base.read_mesh(case)
    start, n = mesh["patches"]["slotBottom"]
    faces = slice(start, start + n)
    centres = mesh["face_centre"][faces]
    # The steady case's prescribed bottom velocities (scaled to the exact flux).
    x = centres[:, 0]
    dx = mesh["face_hi"][faces, 0] - mesh["face_lo"][faces, 0]
    v = 1.5 * (1.0 - (2.0 * x / base.W) ** 2)
    v *= -base.RATIO * base.U_C * base.W / np.sum(v * dx)
    data = os.path.join(case, "constant", "boundaryData", "slotBottom")
    os.makedirs(data)
    with open(os.path.join(data, "points"), "w") as out:
        out.write(vector_field(centres))
    dt = period / STEPS
    for k in range(periods * STEPS + 1):
        t = k * dt
        folder = os.path.join(data, f"{t:.10g}")
        os.makedirs(folder)
        factor = 1.0 + amplitude * math.sin(2.0 * math.pi * t / period)
        with open(os.path.join(folder, "U"), "w") as out:
            out.write(vector_field([(0.0, vy * factor, 0.0) for vy in v]))
    # 0/U: the bottom mapped in time; the rest as the steady run had it.
    text = open(os.path.join(case, "0", "U")).read()
    head, rest = text.split("slotBottom", 1)
    depth, end = 0, None
    for i, ch in enumerate(rest):
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
            if depth == 0:
                end = i
                break
    rest = rest[end + 1:]
    with open(os.path.join(case, "0", "U"), "w") as out:
        out.write(head + "slotBottom\n    {\n        type timeVaryingMappedFixedValue;\n"
                  "        mapMethod nearest;\n        offset (0 0 0);\n"
                  "        setAverage false;\n    }" + rest)
    write_every = STEPS // SAMPLES
    with open(os.path.join(case, "system", "controlDict"), "w") as out:
        out.write(f"""{base.header("dictionary", "controlDict")}
application pimpleFoam;
startFrom startTime;
startTime 0;
stopAt endTime;
endTime {periods * period:.10g};
deltaT {dt:.10g};
writeControl timeStep;
writeInterval {write_every};
purgeWrite 0;
writeFormat ascii;
writePrecision 14;
writeCompression off;
timeFormat general;
timePrecision 10;
runTimeModifiable false;
""")
    with open(os.path.join(case, "system", "fvSchemes"), "w") as out:
        out.write(f"""{base.header("dictionary", "fvSchemes")}
ddtSchemes {{ default backward; }}
gradSchemes {{ default Gauss linear; }}
divSchemes
{{
    default none;
    div(phi,U) Gauss linear;
    div((nuEff*dev2(T(grad(U))))) Gauss linear;
}}
laplacianSchemes {{ default Gauss linear corrected; }}
interpolationSchemes {{ default linear; }}
snGradSchemes {{ default corrected; }}
""")
    with open(os.path.join(case, "system", "fvSolution"), "w") as out:
        out.write(f"""{base.header("dictionary", "fvSolution")}
solvers
{{
    "(p|pFinal)" {{ solver GAMG; smoother GaussSeidel; tolerance 1e-10; relTol 0; maxIter 200; }}
    "(U|UFinal)" {{ solver smoothSolver; smoother symGaussSeidel; tolerance 1e-12; relTol 0; }}
}}
PIMPLE
{{
    nOuterCorrectors 50;
    nCorrectors 2;
    nNonOrthogonalCorrectors 0;
    consistent yes;
    residualControl
    {{
        U {{ tolerance 1e-7; relTol 0; }}
        p {{ tolerance 1e-5; relTol 0; }}
    }}
}}
relaxationFactors {{ equations {{ U 0.9; UFinal 1; }} fields {{ p 1; pFinal 1; }} }}
""")
    return mesh


def time_folders(case):
    out = []
    for name in os.listdir(case):
        try:
            out.append((float(name), name))
        except ValueError:
            pass
    return sorted(out)


def write_series(case, mesh, layout, period, periods, amplitude, folder):
    """The last period's fields as CSV (write_sample's grid and format),
    and the difference between the last two periods' fields."""
    os.makedirs(folder, exist_ok=True)
    times = time_folders(case)
    by_time = {round(t / period * SAMPLES): name for t, name in times}
    files, change, values = [], 0.0, []
    # The series' grid: 0.025 mm over the slot and 1 mm either side.
    grid_x = np.linspace(-1.5e-3, 1.5e-3, 121)
    grid_y = np.linspace(-0.5e-3, base.H, 101)
    for k in range(SAMPLES):
        index = (periods - 1) * SAMPLES + k
        t = index * period / SAMPLES
        factor = 1.0 + amplitude * math.sin(2.0 * math.pi * t / period)
        fields = []
        for i in (index, index - SAMPLES):
            U = base.read_internal(os.path.join(case, by_time[i], "U"), 3)
            phi = base.read_internal(os.path.join(case, by_time[i], "phi"), 1)
            fields.append(base.FoamField(base.extract(mesh, layout, U, phi),
                                         ratio=base.RATIO * factor))
        name = f"pulse_{k:02d}.csv"
        base.write_sample(fields[0], os.path.join(folder, name), grid_x, grid_y)
        xs, ys = sample_points()
        a, b = fields[0](xs, ys), fields[1](xs, ys)
        change = max(change, float(np.max(np.abs(np.array(a) - np.array(b)))))
        values.append(a)
        files.append(name)
    u = np.array([a[0] for a in values])
    v = np.array([a[1] for a in values])
    return files, change, (u, v)


def sample_points():
    """The comparison's points: over and in the slot, where the pulse acts."""
    xs = np.linspace(-0.9 * base.W, 0.9 * base.W, 19)
    ys = np.array([-0.5e-3, -0.25e-3, -0.05e-3, 0.05e-3, 0.1e-3, 0.25e-3, 0.5e-3, 1.0e-3])
    X, Y = np.meshgrid(xs, ys)
    keep = (Y >= 0) | (np.abs(X) < 0.5 * base.W)
    return X[keep], Y[keep]


def case_text(flow_keys, midpoint_height, end_time):
    return f"""[case]
name = "pulse_check"
[fibre]
length = 1.0e-3
diameter = 3.0e-5
bending_stiffness = 4.4e-12
modes = 3
[flow]
{flow_keys}
[initial]
midpoint = [-2.0e-3, {midpoint_height:.6g}]
[integrator]
end_time = {end_time:.6g}
[output]
interval = 1e-4
"""


def slot_keys(reynolds, frequency, amplitude, level):
    fine, coarse = base.level_spacing(level)
    return f"""type = "slot-channel"
slot_velocity_ratio = {base.RATIO}
reynolds = {reynolds:g}
fine_spacing = {fine:.6g}
coarse_spacing = {coarse:.6g}
cache_file = ""
[flow.pulse]
kind = "sinusoid"
period = {1.0 / frequency:.10g}
amplitude = {amplitude:g}
"""


def probe(binary, case_file, xs, ys, times, work):
    points = os.path.join(work, "probe_points.csv")
    with open(points, "w") as out:
        out.write("x,y,t\n")
        for t in times:
            for x, y in zip(xs, ys):
                out.write(f"{x:.10g},{y:.10g},{t:.12g}\n")
    result = os.path.join(work, "probe_" + os.path.basename(case_file) + ".csv")
    subprocess.run([binary, "probe", case_file, "--points", points, "-o", result, "--force"], check=True,
                   stdout=subprocess.DEVNULL)
    table = np.genfromtxt(result, delimiter=",", names=True)
    shape = (len(times), len(xs))
    return table["u"].reshape(shape), table["v"].reshape(shape)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fibreflow", default=os.path.join(base.ROOT, "build", "release", "apps",
                                                         "fibreflow"))
    ap.add_argument("--work", default=os.path.join(base.ROOT, "build", "openfoam-pulse"))
    ap.add_argument("--reynolds", type=float, default=100.0)
    ap.add_argument("--frequency", type=float, default=100.0, help="Hz")
    ap.add_argument("--amplitude", type=float, default=0.5)
    ap.add_argument("--periods", type=int, default=5)
    ap.add_argument("--level", type=int, default=1, help="mesh level of both (openfoam_slot.py)")
    ap.add_argument("--table", default=None)
    ap.add_argument("--rerun", action="store_true")
    args = ap.parse_args(argv)
    if not (args.reynolds > 0 and args.frequency > 0 and args.periods >= 2):
        ap.error("--reynolds and --frequency must be positive, --periods at least 2")
    os.makedirs(args.work, exist_ok=True)
    period = 1.0 / args.frequency
    lines = []
    say = lambda text="": (print(text), lines.append(text))

    # 1. OpenFOAM.
    start = time.time()
    steady = base.run_openfoam(args.work, args.reynolds, args.level, args.rerun)
    steady_case = os.path.join(args.work, f"openfoam_re{args.reynolds:g}_level{args.level}")
    case = os.path.join(args.work, f"pimple_re{args.reynolds:g}_f{args.frequency:g}"
                                   f"_a{args.amplitude:g}_level{args.level}")
    done = os.path.join(case, "finished")
    fine, coarse = base.level_spacing(args.level)
    layout = base.mesh_layout(fine, coarse)
    if args.rerun or not os.path.exists(done):
        write_pulse_case(steady_case, case, period, args.amplitude, args.periods)
        base.foam(case, "pimpleFoam", log="log.pimpleFoam")
        open(done, "w").write("")
    mesh = base.read_mesh(case)
    foam_time = time.time() - start
    series = os.path.join(args.work, "series")
    files, change, foam_values = write_series(case, mesh, layout, period, args.periods, args.amplitude, series)
    print(f"OpenFOAM: {int(steady['cells'])} cells, {args.periods} periods of {STEPS} steps, "
          f"{foam_time:.0f} s; last two periods differ by {change:.2e} m/s", file=sys.stderr)

    # 2. fibreflow: the solved pulse, the superposition, the imported series.
    cases = {}
    keys = {
        "fibreflow, solved in time": slot_keys(args.reynolds, args.frequency, args.amplitude,
                                                args.level),
        "quasi-steady superposition (Re = 0)": slot_keys(0.0, args.frequency, args.amplitude,
                                                         args.level),
        "OpenFOAM series, imported": "type = \"gridded\"\nfiles = [" +
        ", ".join(f'"series/{f}"' for f in files) + f"]\nperiod = {period:.10g}\n"
        "[walls]\nsegments = [\n"
        "  { start = [-1.5e-3, 0.0], end = [-0.25e-3, 0.0], role = \"channel-upstream\" },\n"
        "  { start = [-0.25e-3, 0.0], end = [-0.25e-3, -0.5e-3], role = \"slot-upstream\" },\n"
        "  { start = [0.25e-3, -0.5e-3], end = [0.25e-3, 0.0], role = \"slot-downstream\" },\n"
        "  { start = [0.25e-3, 0.0], end = [1.5e-3, 0.0], role = \"channel-downstream\" },\n"
        "  { start = [-1.5e-3, 2.0e-3], end = [1.5e-3, 2.0e-3], role = \"channel-upper\" },\n"
        "]",
    }
    for label, flow_keys in keys.items():
        path = os.path.join(args.work, f"case_{len(cases)}.toml")
        with open(path, "w") as out:
            out.write(case_text(flow_keys, 0.5e-3, 4 * period))
        cases[label] = path
    xs, ys = sample_points()
    times = [(args.periods - 1) * period + k * period / SAMPLES for k in range(SAMPLES)]
    fields = {label: probe(args.fibreflow, path, xs, ys, times, args.work)
              for label, path in cases.items()}
    reference = foam_values

    def stats(a, b):
        du = np.hypot(a[0] - b[0], a[1] - b[1]) / base.U_C
        return float(np.max(du)), float(np.sqrt(np.mean(du ** 2)))

    def oscillation(f):
        return tuple(c - c.mean(axis=0, keepdims=True) for c in f)

    say(f"Sinusoidal slot flow U_s = {base.RATIO} U_c (1 + {args.amplitude:g} sin(2 pi f t)), "
        f"f = {args.frequency:g} Hz, Re = {args.reynolds:g} (slot Womersley number "
        f"omega W^2 / nu = {2 * math.pi * args.frequency * base.W ** 2 / (base.U_C * base.H / args.reynolds):.2g}), "
        f"mesh level {args.level} ({fine * 1e3:g} mm at the slot); {len(xs)} points over and in "
        f"the slot at {SAMPLES} phases of the last of {args.periods} periods (OpenFOAM's last two "
        f"periods differ by {change / base.U_C:.1e} U_c).")
    say()
    amplitude = np.hypot(*oscillation(reference))
    say("| against OpenFOAM (pimpleFoam) | largest difference / U_c | RMS / U_c | "
        "oscillating part: largest / U_c | oscillating part: RMS over its RMS |")
    say("| --- | --- | --- | --- | --- |")
    for label, f in fields.items():
        big, rms = stats(f, reference)
        osc = np.hypot(*(a - b for a, b in zip(oscillation(f), oscillation(reference))))
        say(f"| {label} | {big:.4f} | {rms:.4f} | {float(np.max(osc)) / base.U_C:.4f} | "
            f"{float(np.sqrt(np.mean(osc ** 2)) / np.sqrt(np.mean(amplitude ** 2))):.4f} |")
    say()
    say(f"OpenFOAM's oscillating part: largest {float(np.max(amplitude)) / base.U_C:.4f} U_c, "
        f"RMS {float(np.sqrt(np.mean(amplitude ** 2))) / base.U_C:.4f} U_c.")
    if args.table:
        with open(args.table, "w") as out:
            out.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
