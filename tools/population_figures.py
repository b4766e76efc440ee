#!/usr/bin/python3
"""Figures of a population run (docs/population.md): the fractionation curve
(passage ratio P against fibre length), P against curl index and against
bending stiffness, each with its 95 % Wilson interval, and the starting
heights of the fibres that entered the slot and of those that did not.

    population_figures.py RUN_DIR [-o FIGURE_DIR]
"""
import argparse
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

GROUPS = {  # group: (axis label, scale to display units, log axis, file)
    "length": ("fibre length L (mm)", 1e3, False, "passage_length.png"),
    "curl": ("curl index L / l_end-to-end - 1", 1.0, False, "passage_curl.png"),
    "stiffness": ("bending stiffness EI (N m^2)", 1.0, True, "passage_stiffness.png"),
}


def read_csv(path):
    with open(path) as handle:
        return list(csv.DictReader(handle))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir")
    parser.add_argument("-o", "--output", help="figure folder (default: RUN_DIR)")
    args = parser.parse_args()
    out = args.output or args.run_dir
    os.makedirs(out, exist_ok=True)
    summary = json.load(open(os.path.join(args.run_dir, "summary.json")))
    if summary.get("status") != "completed":
        raise SystemExit(f"population_figures: {args.run_dir} is not a completed population "
                         f"(status {summary.get('status')!r})")
    passage = read_csv(os.path.join(args.run_dir, "passage.csv"))
    fibres = read_csv(os.path.join(args.run_dir, "fibres.csv"))
    name = summary["inputs"]["case"]["name"]
    overall = next(r for r in passage if r["group"] == "all")
    written = []
    band = summary["inputs"]["population"]["feed"]["band"]
    for group, (label, scale, log, file) in GROUPS.items():
        # A class none of whose fibres was decided has no passage ratio
        # (blank in passage.csv): not drawn.
        rows = [r for r in passage if r["group"] == group and r["passage_ratio"] != ""]
        if not rows:
            continue
        lower = np.array([float(r["lower"]) for r in rows]) * scale
        upper = np.array([float(r["upper"]) for r in rows]) * scale
        centre = np.sqrt(lower * upper) if log else 0.5 * (lower + upper)
        ratio = np.array([float(r["passage_ratio"]) for r in rows])
        low = np.array([float(r["passage_ratio_ci95_low"]) for r in rows])
        high = np.array([float(r["passage_ratio_ci95_high"]) for r in rows])
        fed = [int(r["fed"]) for r in rows]
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        yerr = np.clip([ratio - low, high - ratio], 0.0, None)  # rounding at P = 0
        ax.errorbar(centre, ratio, yerr=yerr, fmt="o-", capsize=3,
                    label="P, 95 % Wilson interval")
        for x, y, n in zip(centre, ratio, fed):
            ax.annotate(f"{n}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.axhline(float(overall["passage_ratio"]), color="grey", ls="--", lw=1,
                   label=f"all fibres: P = {float(overall['passage_ratio']):.3g}")
        ax.axhline(1.0, color="k", ls=":", lw=0.8, label="P = 1: as the fluid")
        flow = summary["inputs"].get("flow", {})
        if group == "length" and flow.get("type") == "slot-channel":
            # The concentration-profile model (tools/passage_model.py):
            # fibres that follow their centre's streamline, depleted at
            # the walls; straight, at the case's diameter and feed band.
            import passage_model
            fibre = summary["inputs"].get("fibre", {})
            lengths = np.linspace(lower.min(), upper.max(), 40) / scale
            model = [passage_model.passage_ratio(
                L, 0.0, fibre.get("diameter", 3e-5), flow.get("channel_height", 2e-3),
                flow.get("slot_width", 0.5e-3), flow.get("slot_velocity_ratio", 0.67),
                tuple(band))["passage_ratio"] for L in lengths]
            ax.plot(lengths * scale, model, "k-", lw=1,
                    label="concentration-profile model (straight, rigid)")
        if log:
            ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("passage ratio P")
        ax.set_ylim(bottom=0)
        ax.set_title(f"{name}: {summary['inputs']['population']['rule']} rule "
                     f"({len(fibres)} fibres; numbers: fibres per class)", fontsize=9)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(out, file), dpi=130)
        plt.close(fig)
        written.append(file)
    heights = {"entered": [], "did not enter": []}
    for f in fibres:
        accepted = f["outcome"] in ("enters", "re-entered") or (f["outcome"] == "left-domain"
                                                 and f["wall"] == "slot-outlet")
        key = "entered" if accepted else "did not enter"
        heights[key].append(float(f["start_height_m"]) * 1e3)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    band = summary["inputs"]["population"]["feed"]["band"]
    bins = np.linspace(band[0] * 1e3, band[1] * 1e3, 41)
    for key, values in heights.items():
        ax.hist(values, bins=bins, alpha=0.6, label=f"{key} ({len(values)})")
    ax.set_xlabel("starting height of the midpoint above the slotted wall (mm)")
    ax.set_ylabel("fibres")
    ax.set_title(f"{name}: starting heights", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "start_heights.png"), dpi=130)
    plt.close(fig)
    written.append("start_heights.png")
    print(f"population_figures: {', '.join(written)} in {out}")


if __name__ == "__main__":
    main()
