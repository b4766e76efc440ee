#!/usr/bin/python3
"""Passage ratio against L/W (docs/passage.md): rigid and flexible straight
fibres over the thesis slot at several slot velocity ratios, under both
rules, beside the concentration-profile model (tools/passage_model.py).

    tools/passage_study.py FIBREFLOW OUT_DIR [--count N] [--ratios 0.3 0.67 1.5]

Writes OUT_DIR/passage_vs_length.csv and OUT_DIR/passage_vs_length.png.
Each point is a population with its own seed, fed with flux-weighted
heights and uniform orientations over [0, 2 H_EL + L] (the whole channel
for fibres of 1 mm and more, which reach the slot from high up).
"""
import argparse
import csv
import json
import os
import subprocess
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import passage_model  # noqa: E402

CASE = """[fibre]
length = {L}
diameter = 3.0e-5
bending_stiffness = {EI}
modes = {modes}
[flow]
type = "slot-channel"
slot_width = {W}
slot_velocity_ratio = {ratio}
mean_velocity = 1.0
cache_file = "{cache}"
[initial]
midpoint = [-10.25e-3, 1.0e-3]
[integrator]
end_time = 0.1
[population]
count = {count}
seed = {seed}
rule = "{rule}"
[population.feed]
band = [0.0, {band}]
heights = "flux"
orientation = "uniform"
"""

W = 0.5e-3
# The kraft fibre's stiffness, tied to length as the example pulp's.
def kraft_stiffness(L):
    return 4.4e-12 * (L / 3.6e-3) ** 2


def markdown_tables(rows):
    """docs/passage.md's tables: one per velocity ratio, a row per L/W, a
    column per (fibre, rule): P [95 %] / arriving P / captured fraction."""
    out = []
    for ratio in sorted({r["ratio"] for r in rows}):
        sel = [r for r in rows if r["ratio"] == ratio]
        lws = sorted({r["L_over_W"] for r in sel})
        columns = [("rigid", "first-contact"), ("rigid", "continued"),
                   ("flexible", "first-contact"), ("flexible", "continued")]
        out.append(f"U_s/U_c = {ratio}:\n")
        out.append("| L/W | model P | " + " | ".join(f"{k}, {r}" for k, r in columns) + " |")
        out.append("| --- | --- |" + " --- |" * len(columns))
        for lw in lws:
            cells = []
            model = None
            for kind, rule in columns:
                match = [r for r in sel if r["L_over_W"] == lw and r["kind"] == kind
                         and r["rule"] == rule]
                if not match:
                    cells.append("not run")
                    continue
                r = match[0]
                model = r["P_model"]
                cells.append(f"{float(r['P']):.2f} [{float(r['P_low']):.2f}, {float(r['P_high']):.2f}]"
                             f" / {float(r['P_arriving']):.2f} / {float(r['captured_of_arriving']):.2f}")
            out.append(f"| {lw:g} | {float(model):.3f} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("binary", nargs="?")
    p.add_argument("out", nargs="?")
    p.add_argument("--count", type=int, default=200)
    p.add_argument("--ratios", type=float, nargs="+", default=[0.3, 0.67, 1.5])
    p.add_argument("--lw", type=float, nargs="+", default=[0.1, 0.25, 0.5, 1, 2, 4, 8])
    p.add_argument("--tables", metavar="CSV", help="only print the markdown tables of a study")
    a = p.parse_args()
    if a.tables:
        with open(a.tables) as f:
            rows = list(csv.DictReader(f))
        for r in rows:
            r["ratio"] = float(r["ratio"])
            r["L_over_W"] = float(r["L_over_W"])
        print(markdown_tables(rows))
        return
    os.makedirs(a.out, exist_ok=True)
    rows = []
    seed = 2027  # each point its own draws
    for ratio in a.ratios:
        for kind in ("rigid", "flexible"):
            for rule in ("first-contact", "continued"):
                for lw in a.lw:
                    L = lw * W
                    # Short fibres enter only from below H_EL + L/2: a band of
                    # 2 H_EL + L holds every start that can enter (and
                    # changes nothing but the variance); long ones are fed
                    # over the whole channel.
                    h_el = passage_model.passage_ratio(0.0, 0.0, 3e-5, 2e-3, W, ratio)[
                        "exit_layer_height_m"]
                    band = min(2.0e-3, 2.0 * h_el + L)
                    seed += 1
                    name = f"r{ratio}_{kind}_{rule}_{lw}"
                    case = os.path.join(a.out, name + ".toml")
                    with open(case, "w") as f:
                        f.write(CASE.format(L=L, W=W, ratio=ratio, rule=rule, count=a.count,
                                            seed=seed, band=band,
                                            EI=3.29e-10 if kind == "rigid" else kraft_stiffness(L),
                                            modes=0 if kind == "rigid" else 3,
                                            cache=f"slot_{ratio}.flow.vtk"))
                    folder = os.path.join(a.out, name)
                    subprocess.run(["rm", "-rf", folder], check=True)
                    subprocess.run([a.binary, "population", case, "-o", folder, "--quiet"],
                                   check=True)
                    with open(os.path.join(folder, "summary.json")) as f:
                        s = json.load(f)
                    model = passage_model.passage_ratio(L, 0.0, 3.0e-5, 2.0e-3, W, ratio, (0.0, band))
                    o = s["outcomes"]
                    # What arrives at the slot: fibres whose centroid came on
                    # a streamline that enters (arrival_streamline < 1), and
                    # how many of those the slot captured.
                    with open(os.path.join(folder, "fibres.csv")) as f:
                        fibres = list(csv.DictReader(f))
                    arrived = [r for r in fibres if r["arrival_streamline"]
                               and float(r["arrival_streamline"]) < 1.0]
                    captured = sum(r["outcome"] == "enters" for r in arrived)
                    entered_above = sum(r["outcome"] == "enters" for r in fibres
                                        if r not in arrived)
                    lost = {}
                    for r in arrived:
                        if r["outcome"] != "enters":
                            lost[r["outcome"]] = lost.get(r["outcome"], 0) + 1
                    row = {"ratio": ratio, "kind": kind, "rule": rule, "L_over_W": lw,
                           "length_m": L, "fed": s["passage_ratio"]["fed"],
                           "entered": s["passage_ratio"]["entered"],
                           "P": s["passage_ratio"]["value"],
                           "P_low": s["passage_ratio"]["ci95"][0],
                           "P_high": s["passage_ratio"]["ci95"][1],
                           "P_model": model["passage_ratio"],
                           "P_arriving": len(arrived) / len(fibres) / s["flux_ratio"],
                           "captured_of_arriving": captured / len(arrived) if arrived else 0.0,
                           "entered_from_above": entered_above,
                           "arriving_lost": ";".join(f"{k}:{v}" for k, v in sorted(lost.items())),
                           "corner": o.get("corner", 0), "stapled": o.get("stapled", 0),
                           "undecided": sum(o.get(k, 0) for k in
                                            ("out-of-time", "stalled", "failed", "invalid-draw")),
                           "fibres_per_second": s.get("fibres_per_second", 0.0)}
                    rows.append(row)
                    print(f"{name}: P = {row['P']:.3f} [{row['P_low']:.3f}, {row['P_high']:.3f}]"
                          f", model {row['P_model']:.3f}, arriving {row['P_arriving']:.3f}, "
                          f"captured {row['captured_of_arriving']:.2f}, from above "
                          f"{entered_above}, lost {row['arriving_lost']}", flush=True)
                    subprocess.run(["rm", "-rf", folder], check=True)
    with open(os.path.join(a.out, "passage_vs_length.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    with open(os.path.join(a.out, "passage_vs_length.md"), "w") as f:
        f.write(markdown_tables(rows))
    fig, axes = plt.subplots(1, len(a.ratios), figsize=(5 * len(a.ratios), 4), sharey=True)
    if len(a.ratios) == 1:
        axes = [axes]
    for ax, ratio in zip(axes, a.ratios):
        import numpy as np
        lw = np.geomspace(min(a.lw), max(a.lw), 60)
        ax.plot(lw, [passage_model.passage_ratio(x * W, 0.0, 3e-5, 2e-3, W, ratio)["passage_ratio"]
                     for x in lw], "k-", label="concentration-profile model")
        for (kind, rule), style in {("rigid", "first-contact"): "o-", ("rigid", "continued"): "s-",
                                    ("flexible", "first-contact"): "^--",
                                    ("flexible", "continued"): "v--"}.items():
            sel = [r for r in rows if r["ratio"] == ratio and r["kind"] == kind and r["rule"] == rule]
            x = [r["L_over_W"] for r in sel]
            y = [r["P"] for r in sel]
            err = [[max(0.0, r["P"] - r["P_low"]) for r in sel],
                   [max(0.0, r["P_high"] - r["P"]) for r in sel]]
            ax.errorbar(x, y, yerr=err, fmt=style, capsize=2, label=f"{kind}, {rule}")
        ax.set_xscale("log")
        ax.set_xlabel("L / W")
        ax.set_title(f"U_s/U_c = {ratio}")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("passage ratio P")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "passage_vs_length.png"), dpi=120)


if __name__ == "__main__":
    main()
