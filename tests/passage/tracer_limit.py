#!/usr/bin/python3
"""The tracer limit of slot passage (docs/passage.md#the-tracer-limit).

Rigid straight fibres no longer than the slot is wide (L/W <= 1) follow
their centre's streamline: fed as fibreflow feeds them (flux-weighted
heights, uniform orientations, placements clear of the walls), their
passage ratio must be the concentration-profile model's
(tools/passage_model.py, written without fibreflow) within the population's
own 95 % interval, at several slot widths and velocity ratios. Under the
continued rule each fibre must also decide as its streamline does: every
fibre whose centre starts more than half its length from the dividing
streamline enters when it starts below it and passes when above.

Under the first-contact rule fibres that start just inside the dividing
streamline touch the corner or the wall beyond first and are counted as not
entering (the thesis's convention); the test checks that this is the whole
difference between the two rules.

    tracer_limit.py FIBREFLOW WORK_DIR
"""
import csv
import json
import os
import shutil
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", "tools"))
import passage_model  # noqa: E402

binary, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)

CASE = """[fibre]
length = {L}
diameter = 3.0e-5
bending_stiffness = 3.29e-10
modes = 0
[flow]
type = "slot-channel"
slot_width = {W}
slot_velocity_ratio = {ratio}
mean_velocity = 1.0
cache_file = "{cache}"
[initial]
midpoint = [-10.25e-3, 0.3e-3]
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

failures = []
COUNT = 600  # fibres per population: a 95 % interval of about +-0.15 on P


def population(name, L, W, ratio, rule, count, seed, band):
    case = os.path.join(work, name + ".toml")
    with open(case, "w") as f:
        f.write(CASE.format(L=L, W=W, ratio=ratio, rule=rule, count=count, seed=seed,
                            band=band, cache=name.split("-")[0] + ".flow.vtk"))
    out = os.path.join(work, name)
    subprocess.run([binary, "population", case, "-o", out, "--quiet"], check=True)
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(out, "fibres.csv")) as f:
        rows = list(csv.DictReader(f))
    return summary, rows


# (L, W, U_s/U_c): L/W = 0.5, 1 and 0.25, three slot widths, three ratios.
cases = [(0.25e-3, 0.5e-3, 0.67), (0.35e-3, 0.35e-3, 1.2), (0.2e-3, 0.8e-3, 0.3)]
for k, (L, W, ratio) in enumerate(cases):
    model = passage_model.passage_ratio(L, 0.0, 3.0e-5, 2.0e-3, W, ratio, None)
    h_el = model["exit_layer_height_m"]
    band = min(2.0e-3, 2.0 * h_el + L)  # holds every start that can enter
    model = passage_model.passage_ratio(L, 0.0, 3.0e-5, 2.0e-3, W, ratio, (0.0, band))
    summary, rows = population(f"case{k}-continued", L, W, ratio, "continued", COUNT, 11 + k, band)
    p = summary["passage_ratio"]
    low, high = p["ci95"]
    print(f"L/W = {L / W:.2f}, U_s/U_c = {ratio}: P = {p['value']:.3f} [{low:.3f}, {high:.3f}], "
          f"concentration-profile model {model['passage_ratio']:.3f}; "
          f"flux ratio {summary['flux_ratio']:.4f} (model {model['flux_ratio']:.4f})")
    if not (low <= model["passage_ratio"] <= high):
        failures.append(f"case {k}: model P {model['passage_ratio']:.3f} outside [{low:.3f}, {high:.3f}]")
    # The command's normalisation against the model's: the computed field's
    # fluxes within 1 % of the developed profile's.
    if abs(summary["flux_ratio"] / model["flux_ratio"] - 1.0) > 0.01:
        failures.append(f"case {k}: flux ratio {summary['flux_ratio']} against {model['flux_ratio']}")
    wrong = [r for r in rows
             if abs(float(r["start_height_m"]) - h_el) > 0.5 * L
             and (r["outcome"] == "enters") != (float(r["start_height_m"]) < h_el)]
    if wrong:
        failures.append(f"case {k}: {len(wrong)} fibres decided against their streamline, e.g. "
                        f"{wrong[0]['index']} from {wrong[0]['start_height_m']} m: {wrong[0]['outcome']}")

# The first-contact rule on the first case: the same fibres (same seed), and
# every difference is a fibre counted as not entering under first contact
# (it touched the corner or the wall beyond first), starting within half its
# length of the dividing streamline.
L, W, ratio = cases[0]
h_el = passage_model.passage_ratio(L, 0.0, 3.0e-5, 2.0e-3, W, ratio, None)["exit_layer_height_m"]
band = min(2.0e-3, 2.0 * h_el + L)
with open(os.path.join(work, "case0-continued", "fibres.csv")) as f:
    continued = list(csv.DictReader(f))
_, first = population("case0-first", L, W, ratio, "first-contact", COUNT, 11, band)
for a, b in zip(continued, first):
    if a["outcome"] != b["outcome"]:
        h = float(b["start_height_m"])
        # Only fibres near the dividing streamline, and never a fibre that
        # enters under first contact but not under the continued rule.
        if not (b["outcome"] in ("corner", "passes") and abs(h - h_el) <= 0.5 * L):
            failures.append(f"fibre {a['index']} from {h} m: continued {a['outcome']}, "
                            f"first-contact {b['outcome']}")
print(f"first-contact against continued: "
      f"{sum(a['outcome'] != b['outcome'] for a, b in zip(continued, first))} of {len(first)} differ")

if failures:
    print("FAILED:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("tracer limit: all checks passed")
