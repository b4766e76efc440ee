#!/usr/bin/python3
"""Table and figures of the rod model beside the modal one, from the outputs
of tools/reproduce_rod.sh.

    rod_figures.py FLOW.vtk OUTPUT_DIR

Writes OUTPUT_DIR/hfcrit_models.csv (and .md), rod_vs_modal_slot.png,
kinked_shear.png and kinked_slot.png.
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fibreflow_plot as fp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import slot_figures as sf  # noqa: E402

NAMES = ["nylon_straight", "nylon_arc30", "kraft_straight", "kraft_arc30"]


def hfcrit(out, name):
    path = os.path.join(out, "hfcrit", name, "hfcrit.json")
    try:
        with open(path) as handle:
            data = json.load(handle)
    except (OSError, ValueError):
        return None, None
    if data.get("status") != "completed":
        return None, max((t.get("max_deflection_over_length", 0.0) for t in data["trials"]), default=None)
    deflection = max((t.get("max_deflection_over_length", 0.0) for t in data["trials"]), default=0.0)
    return data["critical_height_m"], deflection


def table(out):
    rows = []
    for name in NAMES:
        for rule in ["first-contact", "continued"]:
            modal, modal_bend = hfcrit(out, f"{name}_modal_{rule}")
            rod, rod_bend = hfcrit(out, f"{name}_rod_{rule}")
            if modal is None and rod is None and not os.path.isdir(os.path.join(out, "hfcrit", f"{name}_modal_{rule}")):
                continue  # a rule not run (reproduce_rod.sh --continued)
            rows.append((name, rule, modal, rod, modal_bend, rod_bend))
    mm = lambda v: "none" if v is None else f"{v * 1e3:.3f}"  # noqa: E731
    pct = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
    with open(os.path.join(out, "hfcrit_models.csv"), "w") as handle:
        handle.write("fibre,rule,modal_mm,rod_mm,difference_mm,modal_max_deflection_L,rod_max_deflection_L\n")
        for name, rule, modal, rod, mb, rb in rows:
            diff = "" if modal is None or rod is None else f"{(rod - modal) * 1e3:.4f}"
            handle.write(f"{name},{rule},{mm(modal)},{mm(rod)},{diff},{pct(mb)},{pct(rb)}\n")
    with open(os.path.join(out, "hfcrit_models.md"), "w") as handle:
        handle.write("| fibre | rule | modal (mm) | rod (mm) | rod - modal (mm) | largest deflection, modal / rod (L) |\n")
        handle.write("| --- | --- | --- | --- | --- | --- |\n")
        for name, rule, modal, rod, mb, rb in rows:
            diff = "-" if modal is None or rod is None else f"{(rod - modal) * 1e3:+.3f}"
            handle.write(f"| {sf.LABELS[name]} | {rule} | {mm(modal)} | {mm(rod)} | {diff} | {pct(mb)} / {pct(rb)} |\n")


def slot_comparison(out):
    figure, grid = plt.subplots(2, 2, figsize=(12, 5.5), sharex=True, sharey=True)
    for axes, name in zip(grid.flat, NAMES):
        for model, colour, style in [("modal", "tab:blue", "--"), ("rod", "tab:red", "-")]:
            run = os.path.join(out, "runs", f"{name}_{model}")
            if not os.path.isdir(run):
                continue
            shapes = fp.read_shapes(run)
            for index, (t, (x, y)) in enumerate(sorted(shapes.items())):
                axes.plot([v * 1e3 for v in x], [v * 1e3 for v in y], color=colour, lw=1, ls=style,
                          alpha=0.35 + 0.65 * (index + 1) / len(shapes),
                          label=model if index == len(shapes) - 1 else None)
        sf.draw_walls(axes, left=-11.5e-3, right=3e-3)
        axes.set_title(f"{sf.LABELS[name]}, from the modal model's H_fcrit", fontsize="small")
        axes.set_aspect("equal", adjustable="box")
        axes.set_xlim(-4.5, 1.5)
        axes.set_ylim(-0.6, 1.2)
        axes.legend(fontsize="small", loc="upper left")
    for axes in grid[-1]:
        axes.set_xlabel("x (mm)")
    for axes in grid[:, 0]:
        axes.set_ylabel("y (mm)")
    figure.tight_layout()
    figure.savefig(os.path.join(out, "rod_vs_modal_slot.png"), dpi=130)
    plt.close(figure)


def kinked_shear(out):
    run = os.path.join(out, "runs", "kinked_shear")
    if not os.path.isdir(run):
        return
    figure, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    shapes = fp.read_shapes(run)
    times = sorted(shapes)[::5]  # every 25 ms
    colours = plt.cm.viridis([i / max(1, len(times) - 1) for i in range(len(times))])
    for colour, t in zip(colours, times):
        x, y = shapes[t]
        # Each shape about its own middle point, so the turning is seen.
        mx, my = x[len(x) // 2], y[len(y) // 2]
        left.plot([(v - mx) * 1e3 for v in x], [(v - my) * 1e3 for v in y], color=colour, lw=1.5,
                  label=f"{t * 1e3:g} ms")
    left.plot([0], [0], "k.", ms=8)
    left.legend(fontsize="x-small", loc="lower left")
    left.set_aspect("equal")
    left.set_xlabel("x - X (mm)")
    left.set_ylabel("y - Y (mm)")
    left.set_title("kinked kraft fibre in shear about its kink (dot), every 25 ms", fontsize="small")
    left.grid(True, alpha=0.3)
    series = fp.read_series(run)
    right.plot([t * 1e3 for t in series["time_s"]], series["orientation_rad"], label="chord angle (rad)")
    right.plot([t * 1e3 for t in series["time_s"]], [v * 1e3 / 3.0 for v in series["elastic_energy_J"]],
               label="elastic energy (mJ / 3)")
    right.set_xlabel("time (ms)")
    right.legend(fontsize="small")
    right.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(os.path.join(out, "kinked_shear.png"), dpi=130)
    plt.close(figure)


def kinked_slot(out):
    runs = [os.path.join(out, "runs", n) for n in ["kinked_slot_at_hfcrit", "kinked_slot_above"]]
    if not all(os.path.isdir(r) for r in runs):
        return
    sf.trajectory_figure(runs, ["kinked fibre from H_fcrit (enters)", "0.1 mm above H_fcrit"],
                         os.path.join(out, "kinked_slot.png"))


def main(argv):
    if len(argv) != 3:
        raise SystemExit(__doc__)
    out = argv[2]
    table(out)
    slot_comparison(out)
    kinked_shear(out)
    kinked_slot(out)


if __name__ == "__main__":
    main(sys.argv)
