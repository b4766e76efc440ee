#!/usr/bin/python3
"""Tables and figures of the rotor's pulse (docs/pulsation.md), from the
outputs of tools/reproduce_pulse.sh.

    pulse_figures.py OUTPUT_DIR

Writes OUTPUT_DIR/pulse_shapes.png (U_s(t) / U_s of the two pulses, from
the formulas of docs/pulsation.md), trajectories_pulse.png (the kraft fibre
steady and in the foil pulse), hfcrit_phase.png and hfcrit_phase.md
(H_fcrit against the sinusoid's phase), passage_pulse.md and
passage_pulse.png (the example pulp's passage ratio steady and in two
pulses, overall and against length; and against the sinusoid's frequency).
"""
import csv
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fibreflow_plot as fp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

PHASES = [0, 45, 90, 135, 180, 225, 270, 315]


def foil(t, period=0.02, width=0.004, peak=3.0, beta=0.6, phase_deg=180.0):
    """U_s(t) / U_s of the foil pulse (docs/pulsation.md)."""
    w = width / period
    height = (peak - 1.0) / (1.0 - 0.25 * w * (1.0 - beta))
    base = peak - height
    p = (t - phase_deg / 360.0 * period) / period
    p -= math.floor(p)
    if p >= w:
        return base
    tau = p / w
    if tau < 0.5:
        return base + height * math.sin(2 * math.pi * tau) ** 2
    return base - beta * height * math.sin(2 * math.pi * (tau - 0.5)) ** 2


def sinusoid(t, period=0.02, amplitude=0.8):
    return 1.0 + amplitude * math.sin(2 * math.pi * t / period)


def load(path):
    with open(path) as handle:
        return json.load(handle)


def main():
    out = sys.argv[1]
    runs = os.path.join(out, "runs")
    # The pulse shapes over one period, and their means (1 by construction).
    times = [0.02 * k / 2000 for k in range(2001)]
    figure, axes = plt.subplots(figsize=(6, 3.2))
    axes.plot([t * 1e3 for t in times], [foil(t) for t in times], label="foil pulse")
    axes.plot([t * 1e3 for t in times], [sinusoid(t) for t in times], label="sinusoid")
    axes.axhline(0.0, color="grey", lw=0.5)
    axes.axhline(1.0, color="grey", lw=0.5, ls=":")
    axes.set_xlabel("t (ms)")
    axes.set_ylabel("U_s(t) / U_s")
    axes.legend()
    figure.tight_layout()
    figure.savefig(os.path.join(out, "pulse_shapes.png"), dpi=120)
    plt.close(figure)
    for name, shape in (("foil", foil), ("sinusoid", sinusoid)):
        mean = sum(shape(0.02 * (k + 0.5) / 4096) for k in range(4096)) / 4096
        if abs(mean - 1.0) > 1e-6:
            raise SystemExit(f"pulse_figures: the {name} pulse's mean is {mean}, not 1")
    # Trajectories: the centroid, steady and in the foil pulse.
    figure, axes = plt.subplots(figsize=(7, 3.2))
    for name, label in (("steady", "steady"), ("foil", "foil pulse")):
        series = fp.read_series(os.path.join(runs, name))
        summary = fp.read_summary(os.path.join(runs, name))
        outcome = summary.get("contact", {}).get("outcome", "none")
        line, = axes.plot([x * 1e3 for x in series["centroid_x_m"]],
                          [y * 1e3 for y in series["centroid_y_m"]], label=f"{label}: {outcome}")
        # The fibre itself at its last written shape (the contact's moment).
        shapes = fp.read_shapes(os.path.join(runs, name))
        x, y = shapes[max(shapes)]
        axes.plot([v * 1e3 for v in x], [v * 1e3 for v in y], color=line.get_color(), lw=2.5,
                  alpha=0.6)
    draw_slot(axes, -3, 3)
    axes.set_xlim(-3, 3)
    axes.set_ylim(-1, 1)
    axes.set_aspect("equal")
    axes.set_xlabel("x (mm)")
    axes.set_ylabel("y (mm): centroid paths, fibres at contact")
    axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(os.path.join(out, "trajectories_pulse.png"), dpi=120)
    plt.close(figure)
    # H_fcrit against the phase.
    steady = load(os.path.join(runs, "hfcrit_steady", "hfcrit.json"))["critical_height_m"]
    phases, values = [], []
    for p in PHASES:  # a phase from which no scanned height entered has no hfcrit.json
        path = os.path.join(runs, f"hfcrit_{p}", "hfcrit.json")
        if os.path.exists(path):
            phases.append(p)
            values.append(load(path)["critical_height_m"])
    with open(os.path.join(out, "hfcrit_phase.md"), "w") as handle:
        handle.write("| pulse | H_fcrit (um) |\n| --- | --- |\n")
        handle.write(f"| steady | {steady * 1e6:.1f} |\n")
        for p, v in zip(phases, values):
            handle.write(f"| sinusoid, phase {p} deg | {v * 1e6:.1f} |\n")
        if values:
            handle.write(f"| mean over the {len(values)} phases | "
                         f"{sum(values) / len(values) * 1e6:.1f} |\n")
    figure, axes = plt.subplots(figsize=(5, 3.2))
    axes.plot(phases, [v * 1e6 for v in values], "o-", label="sinusoid, T = 5 ms, a = 0.8")
    axes.axhline(steady * 1e6, color="grey", ls="--", label="steady")
    axes.set_xlabel("pulse phase at the fibre's start (deg)")
    axes.set_ylabel("H_fcrit (um)")
    axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(os.path.join(out, "hfcrit_phase.png"), dpi=120)
    plt.close(figure)
    # The pulp's passage ratio: overall, against length, against frequency.
    flows = [("steady", "steady"), ("foil", "foil pulse, 50 Hz"),
             ("sinusoid_weak", "sinusoid, 50 Hz, amplitude 0.4"),
             ("sinusoid", "sinusoid, 50 Hz, amplitude 0.8")]
    frequencies = [10, 25, 50, 100, 250]
    def passage(flow):
        return load(os.path.join(out, "populations", flow, "summary.json"))["passage_ratio"]
    with open(os.path.join(out, "passage_pulse.md"), "w") as handle:
        handle.write("| flow | fed | entered | P | 95 % interval |\n| --- | --- | --- | --- | --- |\n")
        for flow, label in flows + [(f"f{f}", f"sinusoid, {f} Hz") for f in frequencies if f != 50]:
            p = passage(flow)
            handle.write(f"| {label} | {p['fed']} | {p['entered']} | {p['value']:.3f} | "
                         f"[{p['ci95'][0]:.3f}, {p['ci95'][1]:.3f}] |\n")
    figure, (by_length, by_frequency) = plt.subplots(1, 2, figsize=(10, 3.6))
    for k, (flow, label) in enumerate(flows):
        with open(os.path.join(out, "populations", flow, "passage.csv"), newline="") as handle:
            rows = [r for r in csv.DictReader(handle) if r["group"] == "length"]
        middle = [0.5 * (float(r["lower"]) + float(r["upper"])) * 1e3 + 0.04 * (k - 1.5)
                  for r in rows]
        value = [float(r["passage_ratio"]) for r in rows]
        low = [v - float(r["passage_ratio_ci95_low"]) for v, r in zip(value, rows)]
        high = [float(r["passage_ratio_ci95_high"]) - v for v, r in zip(value, rows)]
        by_length.errorbar(middle, value, yerr=[low, high], fmt="o-", capsize=2, label=label)
    by_length.set_xlabel("fibre length class (mm)")
    by_length.set_ylabel("passage ratio P (95 %)")
    by_length.legend(fontsize=8)
    ratios = [passage("sinusoid" if f == 50 else f"f{f}") for f in frequencies]
    by_frequency.errorbar(frequencies, [p["value"] for p in ratios],
                          yerr=[[p["value"] - p["ci95"][0] for p in ratios],
                                [p["ci95"][1] - p["value"] for p in ratios]],
                          fmt="o-", capsize=2, label="sinusoid, amplitude 0.8")
    steady_p = passage("steady")
    by_frequency.axhspan(steady_p["ci95"][0], steady_p["ci95"][1], color="grey", alpha=0.2,
                         label="steady (95 %)")
    by_frequency.axhline(steady_p["value"], color="grey")
    by_frequency.set_xscale("log")
    by_frequency.set_xlabel("pulse frequency (Hz), the same mean slot velocity")
    by_frequency.set_ylabel("passage ratio P (95 %)")
    by_frequency.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(os.path.join(out, "passage_pulse.png"), dpi=120)
    plt.close(figure)
    unsteady_table(out)
    stapled_figure(out)


def draw_slot(axes, left, right, w=0.25):
    """The slotted wall in mm: the channel's floor from `left` to `right`
    and the slot's walls (half width w) down to -1 mm."""
    axes.plot([left, -w, -w], [0, 0, -1], color="black")
    axes.plot([w, w, right], [-1, 0, 0], color="black")


def stapled_figure(out):
    """The kraft fibre from 0.4 mm under the continued rule: in steady flow
    it passes; in the foil pulse it is held across the downstream edge and
    released by the backflush (outcome cleared). Left: its shapes while
    held and after; right: U_s(t) / U_s with the hold marked."""
    runs = os.path.join(out, "runs")
    summary = fp.read_summary(os.path.join(runs, "stapled_foil"))
    contact = summary.get("contact", {})
    steady = fp.read_summary(os.path.join(runs, "stapled_steady")).get("contact", {})
    shapes = fp.read_shapes(os.path.join(runs, "stapled_foil"))
    figure, (space, pulse) = plt.subplots(1, 2, figsize=(11, 3.6),
                                          gridspec_kw={"width_ratios": [1.6, 1]})
    times = sorted(shapes)
    # Over the slot: from the first suction lobe to two periods on.
    near = [t for t in times if 0.010 <= t <= 0.040]
    cmap = plt.get_cmap("viridis")
    for k, t in enumerate(near[::4]):
        x, y = shapes[t]
        space.plot([v * 1e3 for v in x], [v * 1e3 for v in y],
                   color=cmap(k / max(1, len(near[::4]) - 1)), lw=1.2)
    draw_slot(space, -4, 6)
    space.set_xlim(-2.5, 4.5)
    space.set_ylim(-0.2, 0.45)
    space.set_xlabel("x (mm)")
    space.set_ylabel("y (mm), stretched 5 times")
    space.set_title(f"foil pulse: {contact.get('outcome')} at {contact.get('time_s', 0) * 1e3:.1f} ms "
                    f"(steady: {steady.get('outcome')}); shapes 10-40 ms every 2 ms, dark to light",
                    fontsize=8)
    t = [0.1 * k / 2000 for k in range(2001)]
    pulse.plot([v * 1e3 for v in t], [foil(v) for v in t], color="C0")
    pulse.axhline(0.0, color="grey", lw=0.5)
    pulse.axvspan(10, 40, color="grey", alpha=0.15, label="the shapes drawn")
    pulse.legend(fontsize=8)
    pulse.set_xlim(0, contact.get("time_s", 0.1) * 1e3 + 5)
    pulse.set_xlabel("t (ms)")
    pulse.set_ylabel("U_s(t) / U_s")
    pulse.set_title(f"{contact.get('backflush_releases', 0)} release(s) by a backflush after "
                    f"{contact.get('released_hold_time_s', 0) * 1e3:.1f} ms held", fontsize=8)
    figure.tight_layout()
    figure.savefig(os.path.join(out, "stapled_cleared.png"), dpi=120)
    plt.close(figure)
    with open(os.path.join(out, "stapled_cleared.md"), "w") as handle:
        handle.write("| flow | outcome | decided at (ms) | backflush releases | held (ms) |\n"
                     "| --- | --- | --- | --- | --- |\n")
        for name, c in (("steady", steady), ("foil pulse", contact)):
            handle.write(f"| {name} | {c.get('outcome')} | {c.get('time_s', 0) * 1e3:.2f} | "
                         f"{c.get('backflush_releases', '-')} | "
                         f"{c.get('released_hold_time_s', 0) * 1e3:.1f} |\n")


def unsteady_table(out):
    """Quasi-steady against unsteady: the fibre in the foil pulse in three flows."""
    modes = [("superposition", "Stokes superposition (quasi-steady, Re = 0)"),
             ("unsteady_stokes", "unsteady Stokes, Re = 100"),
             ("navier_stokes", "Navier-Stokes, Re = 100")]
    with open(os.path.join(out, "unsteady_pulse.md"), "w") as handle:
        handle.write("| flow | H_EL steady (mm) | H_EL period mean (mm) | H_EL largest (mm) | "
                     "outcome | decided at (ms) |\n| --- | --- | --- | --- | --- | --- |\n")
        for mode, label in modes:
            path = os.path.join(out, "runs", f"unsteady_{mode}", "summary.json")
            if not os.path.exists(path):
                continue
            s = load(path)
            layer, contact = s["exit_layer"], s["contact"]
            handle.write(f"| {label} | {layer['steady_m'] * 1e3:.4f} | "
                         f"{layer['period_mean_m'] * 1e3:.4f} | {layer['largest_m'] * 1e3:.4f} | "
                         f"{contact['outcome']} | {contact['time_s'] * 1e3:.3f} |\n")


if __name__ == "__main__":
    main()
