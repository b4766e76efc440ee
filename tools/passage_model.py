#!/usr/bin/python3
"""The concentration-profile model of slot passage (docs/passage.md), written
independently of fibreflow: fibres follow their centre's streamline, and the
concentration that arrives is the feed's, depleted at the walls by the
orientations a rigid fibre cannot take there.

The feed is fibreflow's own (docs/population.md): starting heights of the
reference point (the midpoint of the arc) drawn with the channel's flux
u(h) over a band [a, b], orientations uniform over a full turn, a placement
that would cut a wall redrawn. The accepted placements have the density
u(h) c(h), where c(h) is the fraction of orientations at which the fibre,
its radius included, clears both channel walls. A fibre enters when its
midpoint starts below the dividing streamline H_EL, the height under which
the inflow carries the slot's flux. The passage ratio is normalised as the
command does:

    P = (fraction entering) / (Q_slot / Q_band),
    Q_slot = U_s W,  Q_band = int_a^b u dh.

The inflow is the developed channel profile u = 6 U_c y (H - y) / H^2 (the
slot-channel flow's default inflow, developed again 5 channel heights
upstream of the slot where the fibres start). For a tracer (L -> 0) P = 1;
for L > 0 the wall depletes the slow layer that feeds the slot, and P < 1.

    tools/passage_model.py --length 0.25e-3 [--arc-deg 0] [--diameter 3e-5]
        [--channel-height 2e-3] [--slot-width 0.5e-3] [--ratio 0.67]
        [--band 0 2e-3] [--json]
"""
import argparse
import json
import math
import sys

import numpy as np


def fibre_points(length, arc_deg, n=129):
    """The rest shape's centreline, its midpoint at the origin, its chord
    along x (orientation 0), as (x, y) arrays."""
    s = np.linspace(-0.5 * length, 0.5 * length, n)
    alpha = math.radians(arc_deg)
    if alpha < 1e-9:
        return s, np.zeros_like(s)
    radius = length / alpha
    angle = s / radius
    # The arc's midpoint at the origin, bulging toward -y at orientation 0.
    return radius * np.sin(angle), radius * (1.0 - np.cos(angle))


def orientation_fraction(heights, length, arc_deg, diameter, channel_height, n_theta=2048):
    """c(h): the fraction of orientations over a full turn at which the
    fibre with its midpoint at height h clears both walls by d/2."""
    x, y = fibre_points(length, arc_deg)
    theta = (np.arange(n_theta) + 0.5) * 2.0 * math.pi / n_theta
    # Heights of every point relative to the midpoint, per orientation.
    dy = np.outer(np.sin(theta), x) + np.outer(np.cos(theta), y)
    low, high = dy.min(axis=1), dy.max(axis=1)
    r = 0.5 * diameter
    h = np.asarray(heights)[:, None]
    ok = (h + low[None, :] > r) & (h + high[None, :] < channel_height - r)
    return ok.mean(axis=1)


def passage_ratio(length, arc_deg=0.0, diameter=3e-5, channel_height=2e-3, slot_width=0.5e-3,
                  ratio=0.67, band=None, points=4001):
    H = channel_height
    a, b = band if band is not None else (0.0, H)
    q_slot = ratio * slot_width  # per unit U_c
    u = lambda y: 6.0 * y * (H - y) / H**2
    # H_EL: int_0^H_EL u = q_slot.
    eta = 0.5
    for _ in range(200):
        f = 3 * eta**2 - 2 * eta**3 - q_slot / H
        eta -= f / (6 * eta - 6 * eta**2)
    h_el = eta * H
    h = np.linspace(a, b, points)
    weight = u(h) * (orientation_fraction(h, length, arc_deg, diameter, H) if length > 0 else 1.0)
    fed = np.trapz(weight, h)
    below = h <= h_el
    entering = np.trapz(np.where(below, weight, 0.0), h)
    q_band = np.trapz(u(h), h)
    fraction = entering / fed
    return {
        "length_m": length,
        "arc_angle_deg": arc_deg,
        "slot_width_m": slot_width,
        "slot_velocity_ratio": ratio,
        "exit_layer_height_m": h_el,
        "band_m": [a, b],
        "fraction_entering": fraction,
        "flux_ratio": q_slot / q_band,
        "passage_ratio": fraction / (q_slot / q_band),
    }


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--length", type=float, required=True, help="fibre length (m)")
    p.add_argument("--arc-deg", type=float, default=0.0)
    p.add_argument("--diameter", type=float, default=3e-5)
    p.add_argument("--channel-height", type=float, default=2e-3)
    p.add_argument("--slot-width", type=float, default=0.5e-3)
    p.add_argument("--ratio", type=float, default=0.67, help="U_s / U_c")
    p.add_argument("--band", type=float, nargs=2, default=None, metavar=("LOW", "HIGH"))
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    if not (args.length >= 0 and args.diameter > 0 and args.channel_height > 0
            and args.slot_width > 0 and args.ratio > 0):
        sys.exit("passage_model: lengths, widths and the ratio must be positive")
    if args.ratio * args.slot_width >= args.channel_height:
        sys.exit("passage_model: the slot cannot take more than the channel carries")
    r = passage_ratio(args.length, args.arc_deg, args.diameter, args.channel_height,
                      args.slot_width, args.ratio, args.band)
    if args.json:
        print(json.dumps(r))
    else:
        print(f"H_EL = {r['exit_layer_height_m'] * 1e3:.4f} mm, fraction entering "
              f"{r['fraction_entering']:.4f}, flux ratio {r['flux_ratio']:.4f}, "
              f"P = {r['passage_ratio']:.4f}")


if __name__ == "__main__":
    main()
