#!/usr/bin/python3
"""Figures and table of the screen-slot study (thesis 7.2) from the outputs
of tools/reproduce_slot.sh.

    slot_figures.py FLOW.vtk OUTPUT_DIR
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fibreflow_plot as fp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

THESIS = {  # docs/model.md 8: H_fcrit reported by the thesis (mm)
    "nylon_straight": 0.20, "kraft_straight": 0.29, "nylon_arc30": 0.36, "kraft_arc30": 0.39}
LABELS = {"nylon_straight": "nylon, straight", "nylon_arc30": "nylon, 30 deg arc",
          "kraft_straight": "kraft, straight", "kraft_arc30": "kraft, 30 deg arc"}


def read_field(path):
    """x, y, u, v, solid from fibreflow's VTK RECTILINEAR_GRID (ASCII)."""
    with open(path) as handle:
        tokens = handle.read().split()
    def after(keyword, count, start=0):
        k = tokens.index(keyword, start)
        return k, tokens[k + 1: k + 1 + count]
    k, dims = after("DIMENSIONS", 3)
    nx, ny = int(dims[0]), int(dims[1])
    k = tokens.index("X_COORDINATES")
    x = np.array(tokens[k + 3: k + 3 + nx], float)
    k = tokens.index("Y_COORDINATES")
    y = np.array(tokens[k + 3: k + 3 + ny], float)
    k = tokens.index("VECTORS")
    vec = np.array(tokens[k + 3: k + 3 + 3 * nx * ny], float).reshape(ny, nx, 3)
    k = tokens.index("LOOKUP_TABLE")
    solid = np.array(tokens[k + 2: k + 2 + nx * ny], float).reshape(ny, nx)
    return x, y, vec[:, :, 0], vec[:, :, 1], solid


def resample(x, y, f, xs, ys):
    """Bilinear resampling of node values f[j, i] onto the grid xs x ys."""
    rows = np.array([np.interp(xs, x, f[j]) for j in range(len(y))])
    return np.array([np.interp(ys, y, rows[:, i]) for i in range(len(xs))]).T


def draw_walls(axes, scale=1e3, width=0.5e-3, depth=1.0e-3, height=2.0e-3, left=-4e-3, right=3e-3):
    w = width / 2
    xs = [left, -w, -w, w, w, right]
    ys = [0, 0, -depth, -depth, 0, 0]
    axes.plot([v * scale for v in xs[:3]], [v * scale for v in ys[:3]], "k-", lw=2)
    axes.plot([v * scale for v in xs[3:]], [v * scale for v in ys[3:]], "k-", lw=2)
    axes.plot([left * scale, right * scale], [height * scale] * 2, "k-", lw=2)


def flow_figure(flow_path, out):
    x, y, u, v, solid = read_field(flow_path)
    xs = np.linspace(-3e-3, 3e-3, 301)
    ys = np.linspace(-1e-3, 2e-3, 151)
    U = resample(x, y, u, xs, ys)
    V = resample(x, y, v, xs, ys)
    S = resample(x, y, solid, xs, ys)
    speed = np.hypot(U, V)
    speed[S > 0.5] = np.nan
    U[S > 0.5] = np.nan
    V[S > 0.5] = np.nan
    fig, axes = plt.subplots(figsize=(8, 4.4))
    image = axes.pcolormesh(xs * 1e3, ys * 1e3, speed, shading="auto", cmap="viridis")
    fig.colorbar(image, ax=axes, label="speed (m/s)")
    axes.streamplot(xs * 1e3, ys * 1e3, np.nan_to_num(U), np.nan_to_num(V), color="w", density=1.6,
                    linewidth=0.6, arrowsize=0.7)
    draw_walls(axes, left=-3e-3, right=3e-3)
    axes.set_xlim(-3, 3)
    axes.set_ylim(-1, 2)
    axes.set_aspect("equal")
    axes.set_xlabel("x (mm), slot centreline at 0")
    axes.set_ylabel("y (mm)")
    axes.set_title("Channel and slot flow, U_s/U_c = 0.67 (cf. thesis Fig. 7.2-1)", fontsize="medium")
    fig.tight_layout()
    path = os.path.join(out, "fig7.2-1_flow.png")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print(f"wrote {path}")


def trajectory_figure(run_dirs, titles, path):
    fig, all_axes = plt.subplots(len(run_dirs), 1, figsize=(9, 2.6 * len(run_dirs)))
    for axes, run_dir, title in zip(np.atleast_1d(all_axes), run_dirs, titles):
        shapes = fp.read_shapes(run_dir)
        summary = fp.read_summary(run_dir)
        colours = plt.cm.plasma(np.linspace(0, 0.9, len(shapes)))
        for colour, (t, (xs, ys)) in zip(colours, sorted(shapes.items())):
            axes.plot(np.array(xs) * 1e3, np.array(ys) * 1e3, color=colour, lw=1)
        end = summary.get("end_state")
        draw_walls(axes, left=-11.5e-3, right=3e-3)
        axes.set_xlim(-11.5, 3)
        axes.set_ylim(-0.8, 1.2)
        axes.set_aspect("equal")
        outcome = summary.get("contact", {}).get("outcome", "?")
        initial = summary["inputs"]["initial"]
        h = initial.get("start_height_override", initial["placement"][1])
        reference = initial.get("start_height_reference", "midpoint")
        axes.set_title(f"{title}: H_f = {h * 1e3:.3f} mm ({reference}) -> {outcome}",
                       fontsize="medium")
        axes.set_xlabel("x (mm)")
        axes.set_ylabel("y (mm)")
        del end
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print(f"wrote {path}")


def read_search(path):
    """hfcrit.json of a search that completed, or an error naming the file."""
    with open(path) as handle:
        result = json.load(handle)
    if result.get("status") != "completed" or "critical_height_m" not in result:
        reason = result.get("failure", {}).get("reason", "")
        raise fp.OutputError(f"{path}: the search is {result.get('status')!r}"
                             + (f" ({reason})" if reason else "") + ", not completed")
    return result


def read_run(run_dir):
    """summary.json of a run that completed, or an error naming it."""
    summary = fp.read_summary(run_dir)
    if summary.get("status") != "completed":
        raise fp.OutputError(f"{run_dir}: the run is {summary.get('status')!r}, not completed")
    return summary


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 1
    flow_path, out = argv[1], argv[2]
    try:
        # Every input checked before anything is written: no partial figures.
        names = ("nylon_straight", "nylon_arc30", "kraft_straight", "kraft_arc30")
        searches = {name: read_search(os.path.join(out, "hfcrit", name, "hfcrit.json"))
                    for name in names}
        summaries = {name: read_run(os.path.join(out, "runs", f"{name}_at_hfcrit"))
                     for name in names}
        for name in ("kraft_arc30", "nylon_arc30"):
            read_run(os.path.join(out, "runs", f"{name}_above"))
        flow_figure(flow_path, out)
        rows = ["| fibre | shape | L (mm) | EI (N m^2) | thesis H_fcrit (mm) | fibreflow H_fcrit, midpoint (mm) | "
                "fibreflow H_fcrit, lowest point (mm) | trials |",
                "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        ours = {}
        for name in names:
            result = searches[name]
            fibre = summaries[name]["inputs"]["fibre"]
            ours[name] = result["critical_height_m"] * 1e3
            fibre_name, shape = LABELS[name].split(", ")
            lowest_path = os.path.join(out, "hfcrit_lowest", name, "hfcrit.json")
            lowest = (f"{read_search(lowest_path)['critical_height_m'] * 1e3:.4f}"
                      if os.path.exists(lowest_path) else "-")
            rows.append(f"| {fibre_name} | {shape} | {fibre['length'] * 1e3:.1f} | {fibre['bending_stiffness']:.3g} | "
                        f"{THESIS[name]:.2f} | {ours[name]:.4f} | {lowest} | {len(result['trials'])} |")
        rows.append("")
        for fibre in ("nylon", "kraft"):
            thesis_gain = THESIS[f"{fibre}_arc30"] / THESIS[f"{fibre}_straight"] - 1
            our_gain = ours[f"{fibre}_arc30"] / ours[f"{fibre}_straight"] - 1
            rows.append(f"{fibre}: curled above straight by {100 * our_gain:.0f} % here, "
                        f"{100 * thesis_gain:.0f} % in the thesis.  ")
        table = "\n".join(rows) + "\n"
        with open(os.path.join(out, "hfcrit_table.md"), "w") as handle:
            handle.write("# Critical starting height H_fcrit: thesis and fibreflow\n\n" + table)
        print(table)
        trajectory_figure([os.path.join(out, "runs", "kraft_arc30_at_hfcrit"),
                           os.path.join(out, "runs", "kraft_arc30_above")],
                          ["kraft, 30 deg arc", "kraft, 30 deg arc"],
                          os.path.join(out, "fig7.2.1-2_kraft_arc.png"))
        trajectory_figure([os.path.join(out, "runs", "nylon_arc30_at_hfcrit"),
                           os.path.join(out, "runs", "nylon_arc30_above")],
                          ["nylon, 30 deg arc", "nylon, 30 deg arc"],
                          os.path.join(out, "fig7.2.1-3_nylon_arc.png"))
    except (OSError, KeyError, ValueError, fp.OutputError) as error:
        print(f"slot_figures: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
