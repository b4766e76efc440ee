#!/usr/bin/python3
"""Thesis Figures 7.1.3-1 to 7.1.3-5 and the deflection table from the runs
of examples/thesis (made by tools/reproduce_thesis.sh).

    thesis_figures.py RUNS_DIR OUTPUT_DIR
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fibreflow_plot as fp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

F_MAX = 9.6e-3  # N/m, k_n U* (docs/model.md 7.1)
EI = 1.0e-11    # N m^2


def beam_deflection(length):
    """Exact static midpoint deflection of the free straight beam (docs/model.md 7.1)."""
    return 7.0 * F_MAX * length**4 / (1920.0 * EI)


def one_mode_deflection(length):
    return 2.0 * (8.0 - 2.0 * math.pi) * F_MAX * length**4 / (math.pi**6 * EI)


def deflection_mm(run):
    series = fp.read_series(run)
    return [t * 1e3 for t in series["time_s"]], [-v * 1e3 for v in series["midpoint_deflection_m"]]


def figure(name, title, runs, labels, output_dir, analytic=None):
    fig, axes = plt.subplots(figsize=(6.4, 4.6))
    markers = ["o", "s", "^", "v", "D", "x"]
    for index, (run, label) in enumerate(zip(runs, labels)):
        t, d = deflection_mm(run)
        axes.plot(t, d, marker=markers[index % len(markers)], markevery=15, label=label)
    if analytic is not None:
        axes.axhline(analytic * 1e3, color="k", linestyle="--",
                     label=f"analytic straight fibre, {analytic * 1e3:.4f} mm")
    axes.set_xlabel("time (ms)")
    axes.set_ylabel("midpoint deflection, toward the centre of curvature (mm)")
    axes.set_title(title, fontsize="medium")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize="small")
    fig.tight_layout()
    path = os.path.join(output_dir, name)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print(f"wrote {path}")


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 1
    runs_dir, output_dir = argv[1], argv[2]
    os.makedirs(output_dir, exist_ok=True)
    run = lambda stem: os.path.join(runs_dir, stem)  # noqa: E731
    try:
        # 7.1.3-1: shape over time, r = 85.9 mm, alpha0 = 2 deg, m = 3.
        fig, axes = plt.subplots(figsize=(5.0, 6.0))
        fp.plot_shapes(run("fig713_r85.9mm_a2deg_m3"), axes)
        axes.set_title("Fig. 7.1.3-1: r = 85.9 mm, 2 deg, m = 3, t = 0 to 3 ms", fontsize="medium")
        fig.tight_layout()
        fig.savefig(os.path.join(output_dir, "fig7.1.3-1_shapes.png"), dpi=130)
        plt.close(fig)
        print(f"wrote {os.path.join(output_dir, 'fig7.1.3-1_shapes.png')}")

        figure("fig7.1.3-2_radii.png", "Fig. 7.1.3-2: L = 3 mm, different radii of curvature",
               [run(s) for s in ("fig713_r85.9mm_a2deg_m3", "fig713_r343.8mm_a0.5deg_m3",
                                 "fig713_r22m_a0.0078125deg_m3", "fig713_straight_L3mm_m3")],
               ["r = 85.9 mm, 2 deg", "r = 343.8 mm, 0.5 deg", "r = 22 m, 0.0078125 deg",
                "straight fibre"], output_dir, analytic=beam_deflection(3e-3))
        figure("fig7.1.3-3_angle.png", "Fig. 7.1.3-3: alpha0 = 0.0078125 deg, different radii",
               [run(s) for s in ("fig713_r11m_a0.0078125deg_m3", "fig713_r22m_a0.0078125deg_m3",
                                 "fig713_r44m_a0.0078125deg_m3")],
               ["r = 11 m (L = 1.5 mm)", "r = 22 m (L = 3 mm)", "r = 44 m (L = 6 mm)"], output_dir)
        figure("fig7.1.3-4_r22m.png", "Fig. 7.1.3-4: r = 22 m, different angles",
               [run(s) for s in ("fig713_r22m_a0.03125deg_m3", "fig713_r22m_a0.0078125deg_m3",
                                 "fig713_r22m_a0.005208deg_m3", "fig713_r22m_a0.00390625deg_m3")],
               ["0.03125 deg (L = 12 mm)", "7.8125e-3 deg (L = 3 mm)", "5.208e-3 deg (L = 2 mm)",
                "3.90625e-3 deg (L = 1.5 mm)"], output_dir)
        figure("fig7.1.3-5_modes.png", "Fig. 7.1.3-5: r = 343.8 mm, 0.5 deg, m = 0 to 4",
               [run(f"fig713_r343.8mm_a0.5deg_m{m}") for m in range(5)],
               [f"m = {m}" for m in range(5)], output_dir, analytic=beam_deflection(3e-3))

        # Table: computed deflection at 3 ms against the static analytic value
        # of the straight beam of the same length (steady only where the run
        # has settled: the change over its last 10 % is shown).
        stems = sorted(d for d in os.listdir(runs_dir) if d.startswith("fig713_"))
        lines = ["| case | L (mm) | m | computed at 3 ms (mm) | settled (change over last 0.3 ms) "
                 "| beam theory 7FL^4/1920EI (mm) | computed / beam theory | one-mode closed form (mm) |",
                 "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for stem in stems:
            summary = fp.read_summary(run(stem))
            length = summary["inputs"]["fibre"]["length"]
            modes = summary["inputs"]["fibre"]["modes"]
            _, d = deflection_mm(run(stem))
            tail = d[int(0.9 * (len(d) - 1))]
            change = abs(d[-1] - tail) / abs(d[-1]) if d[-1] != 0 else 0.0
            beam = beam_deflection(length) * 1e3
            lines.append(f"| {stem} | {length * 1e3:.4f} | {modes} | {d[-1] + 0.0:.5f} | {change:.1e} | "
                         f"{beam:.5f} | {d[-1] / beam + 0.0:.5f} | {one_mode_deflection(length) * 1e3:.5f} |")
        table = "\n".join(lines) + "\n"
        path = os.path.join(output_dir, "deflection_table.md")
        with open(path, "w") as handle:
            handle.write("# Midpoint deflection: computed against analytic\n\n" + table)
        print(table)
        print(f"wrote {path}")
    except fp.OutputError as error:
        print(f"thesis_figures: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
