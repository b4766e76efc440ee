#!/usr/bin/python3
"""Compare the C++ fibreflow engine with the NumPy/SciPy peer (fibre_scipy.py).

For each case file, both implementations integrate the same fibre, flow and
initial state to the case's end time at the case's tolerances:

* C++: `fibreflow run` with each of its methods (cash-karp54, dopri5,
  rosenbrock4, rodas4, ros4, cvode-bdf) for the answers. Time: for the two cases
  of cases/, the fastest repetition of the in-process benchmark
  (bench/bench_slot.cpp, BM_Peer*Trajectory: the same case warm, contact
  watch included, no file writing), symmetric with the peer's best of
  repeated solve_ivp calls in one process, each repetition timing a window
  of about one SciPy call (--bench-window). The two sides are timed in
  --peer-repeats alternating rounds, each keeping its fastest, because the
  machine's speed drifts between the two halves of a run. The one-shot runs' time
  (statistics.integration_wall_time_s, the fastest of --repeats runs,
  output writing excluded) is listed as "cold".
* peer: solve_ivp with RK45, LSODA, BDF and Radau; time = the fastest of
  --peer-repeats runs of solve_ivp alone (no file reading or set-up), one
  per round.

Two pairings are tabled: "explicit" (Cash-Karp 5(4) against RK45, the like
for like) and "best" (the fastest C++ method against the fastest SciPy one,
each among the methods whose answer is within the agreement bound of the
tight reference).

Agreement. Differences are measured on the scaled state both integrators
control, y = q / (L, L, 1, L, ..., L), in units of the per-step error weight
w_i = atol + rtol max(|y_i C++|, |y_i peer|): d = max_i |dy_i| / w_i. Each
integrator keeps its local error per step within one weight (Boost.Odeint in
the max norm, SciPy in the RMS norm, up to sqrt(n) looser); global errors of
these dissipative runs stay within a few weights, so two correct solutions
agree within d <= 10 (--agreement). A tight-tolerance run of both codes
(rodas4 and Radau at rtol 1e-10, atol 1e-13) separates the model from
the integration: measured in the weights of the working tolerances, the two
tight solutions must agree within d <= 0.1 (the models are the same to far
below what the working tolerances resolve), and every method's error against
the tight C++ solution (q_ref) is listed.

Exits 1 if any pairing, or the tight-tolerance check, disagrees.
"""

import argparse
import json
import pathlib
import subprocess
import sys
import tomllib

import numpy as np

import fibre_scipy

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
DEFAULT_CASES = [HERE / "cases" / "shear_curled_m3.toml", HERE / "cases" / "slot_trajectory.toml",
                 HERE / "cases" / "shear_long_m4.toml"]
CPP_METHODS = ("cash-karp54", "dopri5", "rosenbrock4", "rodas4", "ros4", "cvode-bdf")
BENCHMARKS = {"shear_curled_m3": "BM_PeerShearTrajectory", "slot_trajectory": "BM_PeerSlotTrajectory",
              "shear_long_m4": "BM_PeerLongShearTrajectory"}
PEER_METHODS = ("RK45", "LSODA", "BDF", "Radau")
TIGHT = {"rtol": 1e-10, "atol": 1e-13}
CPP_TIGHT_METHOD, PEER_TIGHT_METHOD = "rodas4", "Radau"
MODEL_AGREEMENT = 0.1  # tight-run difference, in weights of the working tolerances


def toml_value(value):
    """A Python value as TOML (the subset the case files use)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(item) for item in value) + "]"
    return repr(value)


def write_variant(case_path, method, rtol, atol, folder):
    """A copy of the case with another method and tolerances, in `folder`.

    File references of [flow] are made absolute, so the copy reads the same
    flow field (the slot cache file in particular) as the original.
    """
    with open(case_path, "rb") as file:
        data = tomllib.load(file)
    flow = data["flow"]
    if flow["type"] == "slot-channel":
        cache = flow.get("cache_file", case_path.stem + ".flow.vtk")
        flow["cache_file"] = str((case_path.parent / cache).resolve())
    elif flow["type"] == "gridded":
        flow["file"] = str((case_path.parent / flow["file"]).resolve())
    data["integrator"].update(method=method, relative_tolerance=rtol, absolute_tolerance=atol)
    text = "".join(f"[{table}]\n" + "".join(f"{key} = {toml_value(value)}\n"
                                            for key, value in entries.items()) + "\n"
                   for table, entries in data.items())
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{case_path.stem}.{method}.toml"
    path.write_text(text)
    return path


def run_cpp(fibreflow, case_path, method, rtol, atol, repeats, work):
    """Runs fibreflow `repeats` times; returns (end state q, best wall time, RHS count)."""
    variant = write_variant(case_path, method, rtol, atol, work)
    output = work / f"{case_path.stem}.{method}.out"
    best = None
    for _ in range(repeats):
        subprocess.run([str(fibreflow), "run", str(variant), "-o", str(output), "--force",
                        "--quiet"], check=True)
        summary = json.loads((output / "summary.json").read_text())
        if summary["status"] != "completed":
            raise RuntimeError(f"{variant}: fibreflow run {summary['status']}")
        outcome = summary.get("contact", {}).get("outcome", "out-of-time")
        if outcome != "out-of-time":
            raise RuntimeError(f"{variant}: wall contact ({outcome}) ended the run early; "
                               "the peer has no contact model: shorten end_time")
        statistics = summary["statistics"]
        # The integration alone when the tool reports it (not the set-up
        # and file writing around it).
        seconds = statistics.get("integration_wall_time_s", statistics["wall_time_s"])
        if best is None or seconds < best[1]:
            best = (np.array(summary["last_output"]["q"]), seconds,
                    statistics["rhs_evaluations"])
    return best


def warm_times(bench, case_name, repetitions, window):
    """{method: seconds} from the in-process benchmark of the case, or {} without one.

    Each repetition times a window of about `window` seconds (the mean over
    its iterations); the fastest window counts, as the peer's fastest call."""
    name = BENCHMARKS.get(case_name)
    if name is None or bench is None or not bench.exists():
        return {}
    result = subprocess.run([str(bench), f"--benchmark_filter=^{name}/",
                             f"--benchmark_repetitions={repetitions}",
                             f"--benchmark_min_time={window}", "--benchmark_format=json"],
                            check=True, capture_output=True, text=True)
    times = {}
    for run in json.loads(result.stdout)["benchmarks"]:
        if run.get("run_type") != "iteration":
            continue
        method = run["label"].split()[-1]
        seconds = run["real_time"] * {"us": 1e-6, "ms": 1e-3, "ns": 1e-9, "s": 1.0}[run["time_unit"]]
        times[method] = min(times.get(method, seconds), seconds)
    return times


def difference(q_a, q_b, scale, rtol, atol):
    """max_i |dy_i| / (atol + rtol max |y_i|) on the scaled state y = q / scale."""
    y_a, y_b = q_a / scale, q_b / scale
    weight = atol + rtol * np.maximum(np.abs(y_a), np.abs(y_b))
    return float(np.max(np.abs(y_a - y_b) / weight))


def case_tolerances(case_path):
    """(rtol, atol) of the case file, with the defaults of docs/case-file.md."""
    with open(case_path, "rb") as file:
        integrator = tomllib.load(file)["integrator"]
    return (integrator.get("relative_tolerance", 1e-6),
            integrator.get("absolute_tolerance", 1e-9))


def compare_case(case_path, args):
    """All runs of one case; returns (table rows, listing lines, all agree)."""
    work = args.work / case_path.stem
    rtol, atol = case_tolerances(case_path)
    # C++ first: its first slot-channel run writes the flow cache the peer reads.
    cpp = {method: run_cpp(args.fibreflow, case_path, method, rtol, atol, args.repeats, work)
           for method in CPP_METHODS}
    cold = {method: result[1] for method, result in cpp.items()}
    cpp_tight = run_cpp(args.fibreflow, case_path, CPP_TIGHT_METHOD, TIGHT["rtol"],
                        TIGHT["atol"], 1, work / "tight")
    case = fibre_scipy.load_case(case_path)
    scale = case.model.scale
    # The machine's speed drifts by up to 2x over tens of seconds: the two
    # sides are timed in alternating rounds and each keeps its fastest, so
    # both get the same chances at a quiet moment.
    warm, peer = {}, {}
    for _ in range(args.peer_repeats):
        for method, seconds in warm_times(args.bench, case_path.stem, args.bench_repetitions,
                                          args.bench_window).items():
            warm[method] = min(warm.get(method, seconds), seconds)
        for method in PEER_METHODS:
            result = fibre_scipy.integrate(case, method=method, rtol=rtol, atol=atol)
            if method not in peer or result.wall_time_s < peer[method].wall_time_s:
                peer[method] = result
    if warm:
        cpp = {method: (q, warm[method], rhs) for method, (q, _, rhs) in cpp.items()}
    peer_tight = fibre_scipy.integrate(case, method=PEER_TIGHT_METHOD, **TIGHT)

    reference = cpp_tight[0]
    model_difference = difference(cpp_tight[0], peer_tight.q, scale, rtol, atol)
    model_agree = model_difference <= MODEL_AGREEMENT
    agree = model_agree
    listing = [f"{case.name}: rtol {rtol:g}, atol {atol:g}, t_end {case.end_time:g} s; "
               f"q_ref (C++ {CPP_TIGHT_METHOD}, rtol {TIGHT['rtol']:g}) = "
               + " ".join(f"{value:.10e}" for value in reference),
               f"  tight-tolerance model check: C++ {CPP_TIGHT_METHOD} vs peer "
               f"{PEER_TIGHT_METHOD}: d = {model_difference:.3g} in working weights, "
               f"max |dy| = {np.max(np.abs(cpp_tight[0] - peer_tight.q) / scale):.2g} "
               f"({'agree' if model_agree else 'DISAGREE'}: d <= {MODEL_AGREEMENT:g})"]
    for method, (q, wall, rhs) in cpp.items():
        listing.append(f"  C++  {method:<12} {wall * 1e3:9.2f} ms {rhs:7d} RHS "
                       f"{wall / rhs * 1e6:8.2f} us/RHS  (cold run {cold[method] * 1e3:.2f} ms)  "
                       f"error vs q_ref d = {difference(q, reference, scale, rtol, atol):.3g}")
    for method, result in peer.items():
        wall, rhs = result.wall_time_s, result.rhs_evaluations
        listing.append(f"  peer {method:<12} {wall * 1e3:9.2f} ms {rhs:7d} RHS "
                       f"{wall / rhs * 1e6:8.2f} us/RHS  "
                       f"error vs q_ref d = {difference(result.q, reference, scale, rtol, atol):.3g}")

    # "best": the fastest method of each side whose answer is right, within
    # the agreement bound of the tight reference (a fast method that drifts
    # off, as BDF methods do over long stiff runs at rtol 1e-6, is no answer);
    # the fastest of all when none is.
    def fastest_right(methods, wall, state):
        right = [m for m in methods
                 if difference(state(m), reference, scale, rtol, atol) <= args.agreement]
        return min(right or list(methods), key=wall)
    best_cpp = fastest_right(cpp, lambda m: cpp[m][1], lambda m: cpp[m][0])
    best_peer = fastest_right(peer, lambda m: peer[m].wall_time_s, lambda m: peer[m].q)
    rows = []
    for pairing, cpp_method, peer_method in (("explicit", "cash-karp54", "RK45"),
                                             ("best", best_cpp, best_peer)):
        q, wall, rhs = cpp[cpp_method]
        result = peer[peer_method]
        d = difference(q, result.q, scale, rtol, atol)
        agree = agree and d <= args.agreement
        rows.append([case.name, pairing, cpp_method, f"{wall * 1e3:.3f}",
                     f"{cold[cpp_method] * 1e3:.3f}", str(rhs), peer_method,
                     f"{result.wall_time_s * 1e3:.1f}", str(result.rhs_evaluations),
                     f"{result.wall_time_s / wall:.0f}", f"{d:.3g}",
                     "yes" if d <= args.agreement else "NO"])
    return rows, listing, agree


def print_table(header, rows):
    """A plain-text table with columns padded to their widest cell."""
    widths = [max(len(row[column]) for row in [header] + rows) for column in range(len(header))]
    for row in [header, ["-" * width for width in widths]] + rows:
        print("  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("cases", nargs="*", type=pathlib.Path, default=DEFAULT_CASES,
                        help="case files (default: the three cases in cases/)")
    parser.add_argument("--fibreflow", type=pathlib.Path,
                        default=ROOT / "build" / "release" / "apps" / "fibreflow",
                        help="the C++ tool (default: build/release/apps/fibreflow)")
    parser.add_argument("--bench", type=pathlib.Path,
                        default=ROOT / "build" / "release" / "bench" / "fibreflow_bench",
                        help="the benchmark binary whose BM_Peer*Trajectory give the C++ times "
                             "(default: build/release/bench/fibreflow_bench; without it the "
                             "one-shot run times are used)")
    parser.add_argument("--bench-repetitions", type=int, default=5,
                        help="benchmark repetitions per round (fastest)")
    parser.add_argument("--bench-window", type=float, default=0.05,
                        help="seconds timed by one benchmark repetition: about one SciPy "
                             "integration, so both sides' fastest are over like windows")
    parser.add_argument("--repeats", type=int, default=10, help="C++ runs per method (fastest)")
    parser.add_argument("--peer-repeats", type=int, default=5,
                        help="rounds of timing, alternating the two sides: peer integrations "
                             "per method and C++ benchmark runs (each side's fastest)")
    parser.add_argument("--agreement", type=float, default=10.0,
                        help="largest difference d, in error weights, that still agrees")
    parser.add_argument("--work", type=pathlib.Path, default=HERE / "runs",
                        help="folder for the case variants and C++ outputs")
    args = parser.parse_args(argv)

    header = ["case", "pairing", "C++ method", "C++ ms", "cold ms", "C++ RHS", "SciPy method",
              "SciPy ms",
              "SciPy RHS", "ratio", "max diff d", "agree"]
    rows, agree = [], True
    for case_path in args.cases:
        case_rows, listing, case_agree = compare_case(case_path.resolve(), args)
        print("\n".join(listing) + "\n")
        rows += case_rows
        agree = agree and case_agree
    print_table(header, rows)
    print(f"\nd = max_i |dy_i| / (atol + rtol |y_i|) on the scaled state y = q / (L, L, 1, L...); "
          f"agree: d <= {args.agreement:g}. ratio = SciPy time / C++ time (C++ ms: warm, "
          f"in-process; cold ms: one fibreflow run, output writing excluded).")
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())
