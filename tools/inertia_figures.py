#!/usr/bin/python3
"""Tables and figures of fibre inertia over the screen slot, from the outputs
of tools/reproduce_inertia.sh.

    inertia_figures.py FLOW.vtk OUTPUT_DIR

Writes OUTPUT_DIR/hfcrit_stokes.csv (and .md: H_fcrit against channel
velocity and fibre density with both Stokes numbers), passage_stokes.md
(passage ratio against length with and without mass), hfcrit_stokes.png,
passage_stokes.png and trajectories_inertia.png.
"""
import csv
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fibreflow_plot as fp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import slot_figures as sf  # noqa: E402

NAMES = ["nylon_straight", "nylon_arc30", "kraft_straight", "kraft_arc30"]
FLUID_DENSITY = 1000.0  # kg/m^3, the cases' [fluid] density (the default)


def read_rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def stokes_numbers(inputs, density, velocity):
    """(St = tau_n U / w, St_d = tau_d U / w) for a slot case's fibre, as the
    run summary's inertia block defines them (docs/inertia.md)."""
    fibre, fluid, flow = inputs["fibre"], inputs["fluid"], inputs["flow"]
    area = math.pi * fibre["diameter"] ** 2 / 4.0
    lam = density * area
    added = fluid.get("added_mass_coefficient", 1.0) * FLUID_DENSITY * area
    k_n = fluid["normal_resistance"]
    flow_time = flow["slot_width"] / velocity
    if lam == 0.0:
        return 0.0, 0.0
    return (lam + added) / k_n / flow_time, (lam - FLUID_DENSITY * area) / k_n / flow_time


def hfcrit_table(out):
    rows = []
    for name in NAMES:
        folder = os.path.join(out, "sweeps", name)
        try:
            summary = json.load(open(os.path.join(folder, "summary.json")))
            points = read_rows(os.path.join(folder, "sweep.csv"))
        except OSError:
            continue
        inputs = summary["inputs"]
        for p in points:
            density, velocity = float(p["fibre.density"]), float(p["flow.mean_velocity"])
            st, st_d = stokes_numbers(inputs, density, velocity)
            h = float(p["critical_height_m"]) if p["critical_height_m"] else None
            rows.append((name, velocity, density, st, st_d, h, p.get("note", "")))
    with open(os.path.join(out, "hfcrit_stokes.csv"), "w") as handle:
        handle.write("fibre,mean_velocity_m_s,density_kg_m3,stokes_number,drift_stokes_number,"
                     "critical_height_mm,note\n")
        for name, u, rho, st, st_d, h, note in rows:
            value = "" if h is None else f"{h * 1e3:.4f}"
            handle.write(f"{name},{u:g},{rho:g},{st:.3f},{st_d:.3f},{value},\"{note}\"\n")
    velocities = sorted({r[1] for r in rows})
    densities = sorted({r[2] for r in rows})
    mm = lambda v: "none" if v is None else f"{v * 1e3:.3f}"  # noqa: E731
    with open(os.path.join(out, "hfcrit_stokes.md"), "w") as handle:
        head = " | ".join(f"{u:g} m/s" for u in velocities)
        handle.write(f"| fibre | density (kg/m^3) | {head} |\n")
        handle.write("| --- | --- |" + " --- |" * len(velocities) + "\n")
        for name in NAMES:
            for rho in densities:
                cells = []
                for u in velocities:
                    match = [r for r in rows if r[0] == name and r[1] == u and r[2] == rho]
                    if not match:
                        cells.append("-")
                        continue
                    _, _, _, st, st_d, h, _ = match[0]
                    cells.append(mm(h) if rho == 0.0 else f"{mm(h)} ({st:.2f} / {st_d:.2f})")
                label = "0 (no mass)" if rho == 0.0 else f"{rho:g}"
                handle.write(f"| {sf.LABELS[name]} | {label} | " + " | ".join(cells) + " |\n")
    return rows


def hfcrit_figure(rows, out):
    """H_fcrit against channel velocity (massless, 1000 and 1500 kg/m^3), and
    its shift from the massless fibre's against the Stokes number."""
    figure, grid = plt.subplots(1, 2, figsize=(11, 4.2))
    colours = dict(zip(NAMES, ["tab:blue", "tab:orange", "tab:green", "tab:red"]))
    styles = {0.0: ("--", "x"), 1000.0: (":", "s"), 1500.0: ("-", "o")}
    for name in NAMES:
        for rho, (style, marker) in styles.items():
            points = sorted((r[1], r[5]) for r in rows
                            if r[0] == name and r[2] == rho and r[5] is not None)
            if points:
                grid[0].plot([p[0] for p in points], [p[1] * 1e3 for p in points], marker=marker,
                             ls=style, color=colours[name],
                             label=f"{sf.LABELS[name]}, {'no mass' if rho == 0 else f'{rho:g} kg/m^3'}")
            if rho == 0.0:
                continue
            shifts = []
            for r in rows:
                if r[0] != name or r[2] != rho or r[5] is None:
                    continue
                base = [b for b in rows if b[0] == name and b[2] == 0.0 and b[1] == r[1]]
                if base and base[0][5] is not None:
                    shifts.append((r[3], (r[5] - base[0][5]) * 1e3))
            shifts.sort()
            if shifts:
                grid[1].plot([p[0] for p in shifts], [p[1] for p in shifts], marker=marker, ls=style,
                             color=colours[name])
    grid[0].set_xscale("log")
    grid[0].set_xlabel("mean channel velocity U (m/s)")
    grid[0].set_ylabel("H_fcrit (mm)")
    grid[0].legend(fontsize="xx-small", ncol=2)
    grid[1].set_xscale("log")
    grid[1].axhline(0.0, color="k", lw=0.8)
    grid[1].set_xlabel("Stokes number tau_n U / w")
    grid[1].set_ylabel("H_fcrit - H_fcrit without mass (mm)")
    for axes in grid:
        axes.grid(alpha=0.3)
    figure.suptitle("H_fcrit with fibre inertia (first-contact rule, Stokes flow, water; dotted "
                    "1000, solid 1500 kg/m^3)", fontsize="medium")
    figure.tight_layout()
    figure.savefig(os.path.join(out, "hfcrit_stokes.png"), dpi=130)
    plt.close(figure)


def passage(out):
    base = os.path.join(out, "populations")
    try:
        runs = sorted(os.listdir(base))
    except OSError:
        return
    tables = {}
    for run in runs:
        rows = read_rows(os.path.join(base, run, "passage.csv"))
        summary = json.load(open(os.path.join(base, run, "summary.json")))
        tables[run] = ([r for r in rows if r["group"] == "length"],
                       next(r for r in rows if r["group"] == "all"), summary)
    figure, axes = plt.subplots(figsize=(6.8, 4.4))
    for run, (rows, overall, _) in tables.items():
        centre = [0.5e3 * (float(r["lower"]) + float(r["upper"])) for r in rows]
        ratio = [float(r["passage_ratio"]) for r in rows]
        velocity, density = run[1:].split("_rho")
        axes.plot(centre, ratio, marker="o", ls="-" if float(density) > 0 else ":",
                  label=f"U = {float(velocity):g} m/s, {'no mass' if float(density) == 0 else f'{float(density):g} kg/m^3'}"
                        f" (P = {float(overall['passage_ratio']):.3f})")
    axes.set_xlabel("fibre length L (mm)")
    axes.set_ylabel("passage ratio P")
    axes.grid(alpha=0.3)
    axes.legend(fontsize="small")
    axes.set_title("kraft pulp over the slot, with and without the fibres' mass", fontsize="medium")
    figure.tight_layout()
    figure.savefig(os.path.join(out, "passage_stokes.png"), dpi=130)
    plt.close(figure)
    with open(os.path.join(out, "passage_stokes.md"), "w") as handle:
        lengths = None
        for run, (rows, overall, summary) in tables.items():
            if lengths is None:
                lengths = [f"{float(r['lower']) * 1e3:g}-{float(r['upper']) * 1e3:g} mm" for r in rows]
                handle.write("| channel velocity, fibre density | fed | P, all (95 % interval) | "
                             + " | ".join(f"P, {x} (fed)" for x in lengths) + " |\n")
                handle.write("| --- | --- | --- |" + " --- |" * len(lengths) + "\n")
            velocity, density = run[1:].split("_rho")
            label = f"{float(velocity):g} m/s, {'no mass' if float(density) == 0 else f'{float(density):g} kg/m^3'}"
            cells = [f"{float(r['passage_ratio']):.2f} ({r['fed']})" for r in rows]
            interval = (f"{float(overall['passage_ratio_ci95_low']):.3f}-"
                        f"{float(overall['passage_ratio_ci95_high']):.3f}")
            handle.write(f"| {label} | {overall['fed']} | {float(overall['passage_ratio']):.3f} "
                         f"({interval}) | " + " | ".join(cells) + " |\n")


def trajectories(out):
    figure, grid = plt.subplots(1, 2, figsize=(12, 3.6), sharey=True)
    for axes, name in zip(grid, ["kraft_straight", "kraft_arc30"]):
        for kind, colour, style in [("massless", "tab:blue", "--"), ("heavy", "tab:red", "-")]:
            run = os.path.join(out, "runs", f"{name}_{kind}")
            if not os.path.isdir(run):
                continue
            series = fp.read_series(run)
            label = "no mass" if kind == "massless" else "1500 kg/m^3"
            axes.plot([v * 1e3 for v in series["centroid_x_m"]], [v * 1e3 for v in series["centroid_y_m"]],
                      color=colour, ls=style, lw=1.2, label=f"centroid, {label}")
            shapes = sorted(fp.read_shapes(run).items())
            # The shapes every millisecond, faint, and the shape at contact.
            for index, (t, (x, y)) in enumerate(shapes):
                last = index == len(shapes) - 1
                if last or -4.5e-3 < sum(x) / len(x) < 1.5e-3:
                    axes.plot([v * 1e3 for v in x], [v * 1e3 for v in y], color=colour,
                              lw=2.0 if last else 0.7, ls="-" if last else style,
                              alpha=1.0 if last else 0.45,
                              label=f"at contact, t = {t * 1e3:.1f} ms" if last else None)
        sf.draw_walls(axes, left=-11.5e-3, right=3e-3)
        axes.set_xlim(-4.5, 1.5)
        axes.set_ylim(-1.05, 1.0)
        axes.set_aspect("equal", adjustable="box")
        axes.set_title(f"{sf.LABELS[name]} from the massless fibre's H_fcrit, 1 m/s", fontsize="small")
        axes.set_xlabel("x (mm)")
        axes.legend(fontsize="x-small", loc="upper left")
    grid[0].set_ylabel("y (mm)")
    figure.tight_layout()
    figure.savefig(os.path.join(out, "trajectories_inertia.png"), dpi=130)
    plt.close(figure)


def main(argv):
    if len(argv) != 3:
        raise SystemExit(__doc__)
    out = argv[2]
    rows = hfcrit_table(out)
    if rows:
        hfcrit_figure(rows, out)
    passage(out)
    trajectories(out)
    print(f"inertia_figures: tables and figures in {out}")


if __name__ == "__main__":
    main(sys.argv)
