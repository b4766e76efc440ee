#!/usr/bin/python3
"""Run one example case and compare its results with the stored reference.

    run_example.py --fibreflow BIN --examples DIR --references DIR --work DIR
                   CASE COMMAND [--set TABLE KEY VALUE]... [-- ARG...]

CASE is a case file relative to the examples folder (thesis/fig713_....toml),
COMMAND the fibreflow command to run it with (run, hfcrit, population,
sweep), ARGs are passed on to that command. The reference is
REFERENCES/<CASE without .toml>.<COMMAND>.json. Registered in
tests/CMakeLists.txt as the ctest tests examples.* (label "examples").

Steps, all inside WORK (emptied first; it must lie in a cli-work folder):
 1. copy the examples folder to WORK/examples without any slot flow caches
    (*.flow.vtk), so that relative paths in the case (cache_file, tables,
    imported fields) resolve inside the copy, a cache is solved and written
    there, and nothing in the source tree is read stale or written;
 2. `fibreflow check` the case as committed;
 3. apply the --set edits to the copy (TABLE is the TOML table, KEY a key in
    it, VALUE its new value as TOML; each must match exactly one line), e.g.
    to run a population with fewer fibres, and check it again;
 4. run `fibreflow COMMAND CASE -o WORK/out` (run: --quiet; population and
    sweep: --threads 1 --quiet, their results do not depend on the threads);
 5. extract compact results (extract_* below) into WORK/results.json and
    compare them with the reference (compare_results.py, where the
    tolerances are and why).

With --update, or the environment variable FIBREFLOW_UPDATE_REFERENCES=1,
step 5 writes the reference instead: tools/update_example_references.sh
does so for every example at once. Exit status 0 when the results agree
with the reference, 1 when they differ or a command failed, 2 for a usage
error. Python 3 standard library only.
"""

import argparse
import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, str(Path(__file__).resolve().parent))
import compare_results  # noqa: E402

# time_series.csv rows kept: this many, evenly spaced, the first and last
# (the end, or the contact) included.
SAMPLED_ROWS = 5

# Columns left out of the comparison, with the reason.
SKIPPED_COLUMNS = {
    # The integrator's step size is its state, not a result: it may differ by
    # 6 % between machines while the trajectory agrees to 1e-7 L (measured).
    "step_size_s",
    # V = (1/2) sum_i K_i eta_i^2, a function of the amplitudes in the same row.
    "elastic_energy_J",
    # T = (1/2) int lambda |V|^2 ds, a function of the same row's state.
    "kinetic_energy_J",
    # Right-hand sides spent: integrator work, not a result (as step_size_s).
    "rhs_evaluations",
    # A table's row number, the key's row index already.
    "index",
}


class Failure(Exception):
    pass


# ---- reading outputs ---------------------------------------------------------


def plain(value):
    """A value as JSON can store it and the comparison expects it."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)  # "nan", "inf": compared as strings
    return value


def cell(text):
    if re.fullmatch(r"-?\d+", text):
        return int(text)
    try:
        return plain(float(text))
    except ValueError:
        return text


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise Failure(f"{path.name} is empty")
    return rows[0], [[cell(text) for text in row] for row in rows[1:]]


def read_json(path):
    with open(path) as f:
        return json.load(f)


def flatten(prefix, value, values):
    """values[prefix] = value, with dicts as prefix.key and lists as prefix[i]."""
    if isinstance(value, dict):
        for key, item in value.items():
            flatten(f"{prefix}.{key}", item, values)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            flatten(f"{prefix}[{i}]", item, values)
    else:
        values[prefix] = plain(value)


def pick(prefix, document, paths, values):
    """Flattens the fields at the dotted paths of document that it has."""
    for path in paths:
        item = document
        for part in path.split("."):
            if not isinstance(item, dict) or part not in item:
                break
            item = item[part]
        else:
            flatten(f"{prefix}{path}", item, values)


def table_rows(name, header, rows, indices, values):
    for i in indices:
        for column, value in zip(header, rows[i]):
            if column not in SKIPPED_COLUMNS:
                values[f"{name}[{i}].{column}"] = value


def sampled(count):
    if count == 0:
        return []
    return sorted({round(k * (count - 1) / (SAMPLED_ROWS - 1)) for k in range(SAMPLED_ROWS)})


# ---- what is kept of each command's outputs ----------------------------------


def extract_run(out, values):
    summary = read_json(out / "summary.json")
    pick("summary.json:", summary,
         ["status", "time_series_rows", "shapes_written", "largest_deflection.over_length",
          "contact.rule", "contact.outcome", "contact.wall", "contact.time_s",
          "contact.wall_point_m", "contact.fibre_point_m"], values)
    # The time of the largest deflection is left out: on a plateau (a steady
    # deflection) rounding picks one of many rows.
    header, rows = read_csv(out / "time_series.csv")
    values["time_series.csv:columns"] = ",".join(header)
    values["time_series.csv:rows"] = len(rows)
    table_rows("time_series.csv", header, rows, sampled(len(rows)), values)


def extract_hfcrit(out, values):
    result = read_json(out / "hfcrit.json")
    pick("hfcrit.json:", result,
         ["status", "rule", "height_reference", "orientation_deg", "low_m", "high_m",
          "tolerance_m", "scan_points", "critical_height_m", "lowest_passing_height_m"], values)
    trials = result.get("trials", [])
    values["hfcrit.json:trials"] = len(trials)
    # The scan's outcomes (its heights are fixed); the bisection's trials after
    # it are summed up by the critical height.
    for i, trial in enumerate(trials[:result.get("scan_points", 0)]):
        values[f"hfcrit.json:trials[{i}].outcome"] = trial["outcome"]


def extract_population(out, values):
    summary = read_json(out / "summary.json")
    pick("summary.json:", summary,
         ["status", "items", "outcomes", "slot_flux_m2_s", "band_flux_m2_s", "flux_ratio",
          "passage_ratio.value", "passage_ratio.ci95"], values)
    header, rows = read_csv(out / "fibres.csv")
    values["fibres.csv:rows"] = len(rows)
    table_rows("fibres.csv", header, rows, range(len(rows)), values)
    # The whole population and its classes of length (the fractionation curve).
    header, rows = read_csv(out / "passage.csv")
    kept = [i for i, row in enumerate(rows) if row[0] in ("all", "length")]
    table_rows("passage.csv", header, rows, kept, values)


def extract_sweep(out, values):
    summary = read_json(out / "summary.json")
    pick("summary.json:", summary, ["status", "mode", "items"], values)
    header, rows = read_csv(out / "sweep.csv")
    values["sweep.csv:columns"] = ",".join(header)
    values["sweep.csv:rows"] = len(rows)
    table_rows("sweep.csv", header, rows, range(len(rows)), values)


COMMANDS = {
    # command: (options added, extractor)
    "run": (["--quiet"], extract_run),
    "hfcrit": ([], extract_hfcrit),
    "population": (["--threads", "1", "--quiet"], extract_population),
    "sweep": (["--threads", "1", "--quiet"], extract_sweep),
}


def scales_of(checked, out):
    """What the tolerances are scaled by (compare_results.py)."""
    scales = {
        "fibre_length_m": checked["fibre"]["length"],
        "relative_tolerance": checked["integrator"]["relative_tolerance"],
        "absolute_tolerance": checked["integrator"]["absolute_tolerance"],
    }
    # With fibre inertia the velocities are integrated in units of L / tau_n
    # (docs/inertia.md#numerics).
    if (out / "summary.json").exists():
        inertia = read_json(out / "summary.json").get("inertia", {})
        if inertia.get("included"):
            scales["velocity_scale_m_s"] = (
                checked["fibre"]["length"] / inertia["normal_relaxation_time_s"])
    if (out / "hfcrit.json").exists():
        scales["bisection_tolerance_m"] = read_json(out / "hfcrit.json")["tolerance_m"]
    elif (out / "summary.json").exists():
        sweep = read_json(out / "summary.json").get("inputs", {}).get("sweep", {})
        if sweep.get("mode") == "hfcrit":
            scales["bisection_tolerance_m"] = sweep["tolerance"]
    return scales


# ---- running -----------------------------------------------------------------


def run(command, cwd):
    start = time.monotonic()
    done = subprocess.run([str(c) for c in command], cwd=cwd, capture_output=True, text=True)
    shown = " ".join(os.path.relpath(c, cwd) if isinstance(c, Path) else c for c in command[1:])
    print(f"$ fibreflow {shown}   ({time.monotonic() - start:.2f} s, exit {done.returncode})")
    if done.returncode != 0:
        sys.stdout.write(done.stdout + done.stderr)
        raise Failure(f"fibreflow {command[1]} exited with status {done.returncode}")
    return done.stdout


def edit(case, table, key, value):
    """Sets KEY = VALUE in [TABLE] of the case file: one line, which must be there once."""
    lines = case.read_text().splitlines(keepends=True)
    current, hits = None, []
    for i, line in enumerate(lines):
        header = re.fullmatch(r"\s*\[\[?([^\[\]]+)\]\]?\s*(#.*)?", line.rstrip("\n"))
        if header:
            current = header.group(1).strip()
        elif current == table and re.match(rf"\s*{re.escape(key)}\s*=", line):
            hits.append(i)
    if len(hits) != 1:
        raise Failure(f"--set {table} {key}: {len(hits)} lines set it in [{table}] of {case.name}")
    lines[hits[0]] = f"{key} = {value}  # set by tests/examples/run_example.py\n"
    case.write_text("".join(lines))


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fibreflow", required=True, type=Path)
    parser.add_argument("--examples", required=True, type=Path)
    parser.add_argument("--references", required=True, type=Path)
    parser.add_argument("--work", required=True, type=Path)
    parser.add_argument("--update", action="store_true",
                        default=os.environ.get("FIBREFLOW_UPDATE_REFERENCES") == "1")
    parser.add_argument("--set", nargs=3, action="append", default=[],
                        metavar=("TABLE", "KEY", "VALUE"))
    parser.add_argument("case")
    parser.add_argument("command", choices=sorted(COMMANDS))
    parser.add_argument("args", nargs="*", help="passed on to fibreflow, after --")
    options = parser.parse_args(argv)

    work = options.work.resolve()
    if "/cli-work/" not in f"{work}/":
        print(f"run_example.py: refusing work folder {work}", file=sys.stderr)
        return 2
    name = f"{Path(options.case).with_suffix('')}.{options.command}"
    reference_path = options.references / f"{name}.json"
    try:
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        tree = work / "examples"
        shutil.copytree(options.examples, tree,
                        ignore=shutil.ignore_patterns("*.flow.vtk", "*.flow.vtk.tmp*", "*.out"))
        case = tree / options.case
        if not case.is_file():
            raise Failure(f"no example {options.case} in {options.examples}")
        fibreflow = options.fibreflow.resolve()

        values = {}
        checked = json.loads(run([fibreflow, "check", case], work))
        pick("check:", checked,
             ["case.name", "fibre.model", "fibre.length", "integrator.method",
              "integrator.relative_tolerance", "integrator.absolute_tolerance", "flow.type",
              "population.count", "sweep_points"], values)
        for table, key, value in options.set:
            edit(case, table, key, value)
        if options.set:
            checked = json.loads(run([fibreflow, "check", case], work))
        extra, extract = COMMANDS[options.command]
        out = work / "out"
        run([fibreflow, options.command, case, "-o", out, *extra, *options.args], work)
        # The test's own command, so that a changed command with a stale reference shows.
        values["test:command"] = " ".join(
            [options.command, options.case] +
            [f"--set {t} {k} {v}" for t, k, v in options.set] + options.args)
        extract(out, values)
        results = {"example": options.case, "command": options.command,
                   "scales": scales_of(checked, out), "values": values}
    except (Failure, OSError, KeyError, ValueError) as error:
        print(f"run_example.py: {name}: {error}", file=sys.stderr)
        return 1

    text = json.dumps(results, indent=1) + "\n"
    (work / "results.json").write_text(text)
    if options.update:
        reference_path.parent.mkdir(parents=True, exist_ok=True)
        temporary = reference_path.with_name(f"{reference_path.name}.tmp-{os.getpid()}")
        temporary.write_text(text)
        temporary.replace(reference_path)  # never half-written for a reader
        print(f"wrote {len(values)} values to {reference_path}")
        return 0
    if not reference_path.is_file():
        print(f"run_example.py: no reference {reference_path}: write it with "
              "tools/update_example_references.sh", file=sys.stderr)
        return 1
    reference = read_json(reference_path)
    print(f"comparing with {reference_path.name} (results in {work / 'results.json'})")
    try:
        failures = compare_results.compare(reference, results)
    except KeyError as error:
        print(f"run_example.py: {name}: {error}", file=sys.stderr)
        return 1
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
