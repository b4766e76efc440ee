#!/usr/bin/python3
"""The thesis's H_fcrit table (7.2) against the assumptions its transcript
lost (docs/slot.md#what-reproduces-the-thesiss-table), with fibreflow's sweeps:

  1. a grid of assumption sets for the four thesis fibres: the starting
     height's reference point (midpoint, lowest point), the arcs' ends
     (toward or away from the wall), Reynolds number (0, 10, 100), inflow
     (developed, plug) and fibre diameter (30, 40 um), ranked by their RMS
     difference from the thesis's four values;
  2. one factor at a time from today's defaults (tornado): channel height
     1-4 mm, slot depth 0.5-2 mm, Re 0-100, inflow, diameter 20-40 um,
     contact rule, reference point, ends;
  3. trends: H_fcrit against arc angle 0-90 deg (nylon and kraft, under the
     midpoint and the lowest-point reference), against length 1-4 mm and
     against EI 1e-12 to 1e-9 N m^2 (straight fibres).

    tools/slot_sensitivity.py [--fibreflow BINARY] [--out DIR] [--figures DIR] [--threads N]

Writes DIR/*.csv (each sweep's sweep.csv), DIR/sensitivity.md (the tables)
and the figures slot_sensitivity.png and slot_trends.png.
"""
import argparse
import csv
import itertools
import math
import os
import subprocess

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIBRES = {  # thesis 7.2 (docs/model.md 8): length (m), EI (N m^2), arc radius (m), H_fcrit (mm)
    "nylon_straight": (3.0e-3, 3.29e-10, 0.0, 0.20),
    "kraft_straight": (3.6e-3, 4.4e-12, 0.0, 0.29),
    "nylon_arc30": (3.0e-3, 3.29e-10, 5.730e-3, 0.36),
    "kraft_arc30": (3.6e-3, 4.4e-12, 6.875e-3, 0.39),
}
BASE_FLOW = """[flow]
type = "slot-channel"
slot_width = 0.5e-3
slot_velocity_ratio = 0.67
mean_velocity = 1.0
cache_file = ""
"""


def case_text(name, sweep_values, tolerance=2e-6, fibre=None):
    length, stiffness, radius, _ = FIBRES[name] if fibre is None else fibre
    shape = f"radius_of_curvature = {radius}\n" if radius > 0 else ""
    values = "\n".join(f"{key} = {value}" for key, value in sweep_values.items())
    return (f'[case]\nname = "{name}"\n[fibre]\nlength = {length}\ndiameter = 3.0e-5\n'
            f"bending_stiffness = {stiffness}\n{shape}modes = 3\n{BASE_FLOW}"
            "[initial]\nmidpoint = [-10.25e-3, 0.3e-3]\norientation_deg = 180.0\n"
            "[integrator]\nend_time = 0.1\n"
            f'[sweep]\nmode = "hfcrit"\ntolerance = {tolerance}\nscan = 40\n'
            f"[sweep.values]\n{values}\n")


def toml_list(values):
    return "[" + ", ".join(f'"{v}"' if isinstance(v, str) else repr(v) for v in values) + "]"


def run_sweep(binary, out, label, text, threads):
    folder = os.path.join(out, label)
    path = folder + ".toml"
    with open(path, "w") as handle:
        handle.write(text)
    if not os.path.exists(os.path.join(folder, "sweep.csv")) or not _completed(folder):
        subprocess.run([binary, "sweep", path, "-o", folder, "--resume", "-q", "--threads",
                        str(threads)], check=True)
    with open(os.path.join(folder, "sweep.csv")) as handle:
        return list(csv.DictReader(handle))


def _completed(folder):
    import json
    try:
        return json.load(open(os.path.join(folder, "summary.json")))["status"] == "completed"
    except (OSError, ValueError, KeyError):
        return False


def mm(row):
    value = row["critical_height_m"]
    return float(value) * 1e3 if value else math.nan


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fibreflow", default=os.path.join(HERE, "build/release/apps/fibreflow"))
    parser.add_argument("--out", default=os.path.join(HERE, "out/slot-sensitivity"))
    parser.add_argument("--figures", default=os.path.join(HERE, "docs/figures"))
    parser.add_argument("--threads", type=int, default=0)
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    lines = []

    # 1. The grid of assumption sets.
    grid = {"contact.height_reference": ["midpoint", "lowest"],
            "initial.orientation_deg": [180.0, 0.0],
            "flow.reynolds": [0.0, 10.0, 100.0],
            "flow.inflow": ["developed", "plug"],
            "fibre.diameter": [3.0e-5, 4.0e-5]}
    results = {}
    for name in FIBRES:
        rows = run_sweep(args.fibreflow, args.out, f"grid_{name}",
                         case_text(name, {k: toml_list(v) for k, v in grid.items()}), args.threads)
        for row in rows:
            key = tuple(row[k] for k in sorted(grid))
            results.setdefault(key, {})[name] = mm(row)
    ranked = []
    for key, values in results.items():
        diffs = [values[n] - FIBRES[n][3] for n in FIBRES]
        rms = math.sqrt(sum(d * d for d in diffs) / len(diffs)) if all(
            math.isfinite(d) for d in diffs) else math.inf
        ranked.append((rms, key, values))
    ranked.sort(key=lambda item: item[0])
    names = sorted(grid)
    lines.append("### Assumption sets nearest to the thesis (H_fcrit in mm)\n")
    lines.append("| " + " | ".join(n.split(".")[1] for n in names) + " | " +
                 " | ".join(FIBRES) + " | RMS difference |")
    lines.append("|" + " --- |" * (len(names) + len(FIBRES) + 1))
    lines.append("| thesis | " + " | " * (len(names) - 1) + " | ".join(
        f"{FIBRES[n][3]:.2f}" for n in FIBRES) + " | |")
    for rms, key, values in ranked[:8] + [r for r in ranked if r[1] == ("midpoint", "3e-05", "developed", "0", "180")]:
        lines.append("| " + " | ".join(key) + " | " +
                     " | ".join(f"{values[n]:.3f}" for n in FIBRES) + f" | {rms:.3f} |")
    lines.append("")

    # 2. One factor at a time from today's defaults.
    factors = {"flow.channel_height": [1.0e-3, 2.0e-3, 3.0e-3, 4.0e-3],
               "flow.slot_depth": [0.5e-3, 1.0e-3, 2.0e-3],
               "flow.reynolds": [0.0, 1.0, 10.0, 100.0],
               "flow.inflow": ["developed", "plug"],
               "fibre.diameter": [2.0e-5, 3.0e-5, 4.0e-5],
               "contact.rule": ["first-contact", "continued"],
               "contact.height_reference": ["midpoint", "lowest", "centroid", "leading-end"],
               "initial.orientation_deg": [180.0, 0.0]}
    tornado = {}
    lines.append("### One factor at a time (H_fcrit in mm; defaults: H = 2 mm, D = 1 mm, Stokes, "
                 "developed, d = 30 um, first contact, midpoint, ends toward the wall)\n")
    lines.append("| factor | values | " + " | ".join(FIBRES) + " |")
    lines.append("| --- | --- |" + " --- |" * len(FIBRES))
    for factor, values in factors.items():
        per_fibre = {}
        for name in FIBRES:
            rows = run_sweep(args.fibreflow, args.out, f"factor_{factor.replace('.', '_')}_{name}",
                             case_text(name, {factor: toml_list(values)}), args.threads)
            per_fibre[name] = [(row[factor], mm(row), row["note"]) for row in rows]
        tornado[factor] = per_fibre
        printed = ", ".join(str(v) for v in values)
        cells = []
        for name in FIBRES:
            cells.append(" / ".join(f"{h:.3f}" if math.isfinite(h) else "none"
                                    for _, h, _ in per_fibre[name]))
        lines.append(f"| {factor} | {printed} | " + " | ".join(cells) + " |")
    lines.append("")

    # 3. Trends.
    trends = {}
    angles = [0.0, 10.0, 20.0, 30.0, 45.0, 60.0, 75.0, 90.0]
    for name in ("nylon_straight", "kraft_straight"):
        for reference in ("midpoint", "lowest"):
            rows = run_sweep(args.fibreflow, args.out, f"trend_angle_{name}_{reference}",
                             case_text(name, {"fibre.arc_angle_deg": toml_list(angles),
                                              "contact.height_reference": toml_list([reference])}),
                             args.threads)
            trends[(name, reference)] = [(float(r["fibre.arc_angle_deg"]), mm(r)) for r in rows]
    rows = run_sweep(args.fibreflow, args.out, "trend_length_stiffness",
                     case_text("kraft_straight", {
                         "fibre.length": toml_list([1.0e-3, 1.5e-3, 2.0e-3, 3.0e-3, 4.0e-3]),
                         "fibre.bending_stiffness": toml_list([1e-12, 1e-11, 1e-10, 1e-9])}),
                     args.threads)
    lines.append("### Trends\n")
    lines.append("| arc angle (deg) | " + " | ".join(
        f"{n.split('_')[0]}, {ref}" for (n, ref) in trends) + " |")
    lines.append("| --- |" + " --- |" * len(trends))
    for k, angle in enumerate(angles):
        lines.append(f"| {angle:g} | " + " | ".join(
            f"{v[k][1]:.3f}" for v in trends.values()) + " |")
    lines.append("")
    lengths = sorted({float(r["fibre.length"]) for r in rows})
    stiffnesses = sorted({float(r["fibre.bending_stiffness"]) for r in rows})
    lines.append("| L (mm) | " + " | ".join(f"EI = {s:g}" for s in stiffnesses) + " |")
    lines.append("| --- |" + " --- |" * len(stiffnesses))
    for length in lengths:
        lines.append(f"| {length * 1e3:g} | " + " | ".join(
            f"{mm(r):.3f}" for s in stiffnesses for r in rows
            if float(r['fibre.length']) == length and float(r['fibre.bending_stiffness']) == s) + " |")
    with open(os.path.join(args.out, "sensitivity.md"), "w") as handle:
        handle.write("\n".join(lines) + "\n")

    # Figures: small multiples of the tornado, and the trends.
    fig, axes = plt.subplots(1, 4, figsize=(15, 5.2), sharey=True)
    for ax, name in zip(axes, FIBRES):
        labels, lows, highs, base = [], [], [], None
        for factor, per_fibre in tornado.items():
            hs = [h for _, h, _ in per_fibre[name] if math.isfinite(h)]
            if not hs:
                continue
            labels.append(factor.split(".")[1])
            lows.append(min(hs))
            highs.append(max(hs))
        base = next(h for v, h, _ in tornado["flow.inflow"][name] if v == "developed")
        y = range(len(labels))
        ax.barh(list(y), [h - l for l, h in zip(lows, highs)], left=lows, color="tab:blue",
                alpha=0.6)
        ax.axvline(base, color="k", lw=1, label=f"defaults {base:.3f} mm")
        ax.axvline(FIBRES[name][3], color="tab:red", ls="--", lw=1.5,
                   label=f"thesis {FIBRES[name][3]:.2f} mm")
        ax.set_yticks(list(y))
        ax.set_yticklabels(labels)
        ax.set_xlabel("H_fcrit (mm): range over the factor's values")
        ax.set_title(name.replace("_", ", "))
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle("H_fcrit, one factor at a time from the defaults "
                 "(reference point: midpoint unless varied)", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(args.figures, "slot_sensitivity.png"), dpi=120)
    plt.close(fig)
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.5))
    for (name, reference), values in trends.items():
        left.plot([a for a, _ in values], [h for _, h in values], "o-",
                  label=f"{name.split('_')[0]}, {reference} point")
    left.set_xlabel("arc angle (deg)")
    left.set_ylabel("H_fcrit (mm)")
    left.set_title("curvature raises H_fcrit (ends toward the wall)")
    left.legend(fontsize=8)
    for s in stiffnesses:
        pts = sorted((float(r["fibre.length"]) * 1e3, mm(r)) for r in rows
                     if float(r["fibre.bending_stiffness"]) == s)
        right.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=f"EI = {s:g} N m^2")
    right.set_xlabel("fibre length (mm)")
    right.set_ylabel("H_fcrit (mm)")
    right.set_title("straight fibres: shorter or more flexible enter from higher")
    right.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(args.figures, "slot_trends.png"), dpi=120)
    plt.close(fig)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
