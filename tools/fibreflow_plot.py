#!/usr/bin/python3
"""Figures from fibreflow output folders (docs/outputs.md).

    fibreflow_plot.py shapes RUN_DIR [-o FIG.png]
    fibreflow_plot.py series RUN_DIR [RUN_DIR ...] [--column NAME] [-o FIG.png]

Reads time_series.csv and shapes.csv with the standard library only, so the
module can also be imported by other figure scripts (thesis_figures.py).
"""
import argparse
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


class OutputError(Exception):
    pass


def read_csv(path):
    """Columns of a CSV file as {name: [float, ...]}."""
    try:
        with open(path, newline="") as handle:
            rows = list(csv.reader(handle))
    except OSError as error:
        raise OutputError(f"{path}: cannot read: {error.strerror}") from error
    if not rows:
        raise OutputError(f"{path}: empty file")
    header, body = rows[0], rows[1:]
    if not body:
        raise OutputError(f"{path}: no rows after the header (nothing to draw)")
    columns = {name: [] for name in header}
    for number, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise OutputError(f"{path}:{number}: {len(row)} fields, header has {len(header)}")
        for name, value in zip(header, row):
            columns[name].append(float(value))
    return columns


def read_summary(run_dir):
    path = os.path.join(run_dir, "summary.json")
    try:
        with open(path) as handle:
            return json.load(handle)
    except (OSError, ValueError) as error:
        raise OutputError(f"{path}: cannot read summary: {error}") from error


def read_series(run_dir):
    return read_csv(os.path.join(run_dir, "time_series.csv"))


def read_shapes(run_dir):
    """{time: (x list, y list)} from shapes.csv."""
    columns = read_csv(os.path.join(run_dir, "shapes.csv"))
    shapes = {}
    for t, x, y in zip(columns["time_s"], columns["x_m"], columns["y_m"]):
        shapes.setdefault(t, ([], []))
        shapes[t][0].append(x)
        shapes[t][1].append(y)
    return shapes


def run_status(run_dir):
    """The run's status, said on standard error and returned for the
    title when the run did not complete (a figure of part of a run must not
    look like the whole of it)."""
    try:
        summary = read_summary(run_dir)
    except OutputError:
        return ""
    status = summary.get("status", "")
    if status == "completed":
        return ""
    reason = summary.get("failure", {}).get("reason", "")
    print(f"fibreflow_plot: warning: {run_dir}: the run is {status!r}"
          + (f" ({reason})" if reason else "") + ": the figure shows what it wrote",
          file=sys.stderr)
    return status


def plot_shapes(run_dir, axes, scale=1e3, label_times=True):
    shapes = read_shapes(run_dir)
    status = run_status(run_dir)
    if status:
        axes.set_title(f"run {status}: up to t = {max(shapes) * 1e3:g} ms", fontsize="small")
    colours = plt.cm.viridis([i / max(1, len(shapes) - 1) for i in range(len(shapes))])
    for colour, (t, (x, y)) in zip(colours, sorted(shapes.items())):
        label = f"t = {t * 1e3:g} ms" if label_times else None
        axes.plot([v * scale for v in x], [v * scale for v in y], color=colour, label=label)
    axes.set_xlabel("X (mm)")
    axes.set_ylabel("Y (mm)")
    axes.set_aspect("equal", adjustable="datalim")
    axes.grid(True, alpha=0.3)
    if label_times:
        axes.legend(fontsize="small")


def plot_series(run_dirs, column, axes, labels=None, scale=1.0, time_scale=1e3, **style):
    for index, run_dir in enumerate(run_dirs):
        series = read_series(run_dir)
        if column not in series:
            raise OutputError(f"{run_dir}: no column {column} (have {', '.join(series)})")
        label = labels[index] if labels else read_summary(run_dir)["inputs"]["case"]["name"]
        status = run_status(run_dir)
        if status:
            label += f" ({status})"
        axes.plot([t * time_scale for t in series["time_s"]],
                  [v * scale for v in series[column]], label=label, **style)
    axes.set_xlabel("time (ms)" if time_scale == 1e3 else "time (s)")
    axes.grid(True, alpha=0.3)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    shapes = sub.add_parser("shapes", help="fibre shapes at the written times")
    shapes.add_argument("run_dir")
    shapes.add_argument("-o", "--output", default=None)
    series = sub.add_parser("series", help="one time-series column against time")
    series.add_argument("run_dirs", nargs="+")
    series.add_argument("--column", default="midpoint_deflection_m")
    series.add_argument("-o", "--output", default=None)
    args = parser.parse_args(argv)
    try:
        figure, axes = plt.subplots(figsize=(6, 4.5))
        if args.command == "shapes":
            plot_shapes(args.run_dir, axes)
            output = args.output or os.path.join(args.run_dir, "shapes.png")
        else:
            plot_series(args.run_dirs, args.column, axes)
            axes.set_ylabel(args.column)
            axes.legend(fontsize="small")
            output = args.output or os.path.join(args.run_dirs[0], f"{args.column}.png")
        figure.tight_layout()
        figure.savefig(output, dpi=130)
        print(f"wrote {output}")
    except OutputError as error:
        print(f"fibreflow_plot: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
