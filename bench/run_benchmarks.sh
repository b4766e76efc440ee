#!/usr/bin/env bash
# Every benchmark of docs/performance.md in one run, side by side, and a
# table of the ratios. The machine is shared and noisy: compare within a
# run, not across runs.
#
#   bash bench/run_benchmarks.sh [BUILD_DIR]     (default build/release)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build/release}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$root"
[ -x "$build/bench/fibreflow_bench" ] || { echo "run_benchmarks: build first (cmake --workflow --preset release)" >&2; exit 2; }

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
echo
echo "== engine and slot benchmarks (Google Benchmark, CPU time) =="
"$build/bench/fibreflow_bench" --benchmark_format=json --benchmark_out="$work/bench.json" \
  --benchmark_out_format=json >/dev/null
echo
echo "== stiff integrator against Cash-Karp at equal accuracy (nylon in the slot flow) =="
"$build/bench/stiff_comparison" "$root/examples/slot/slot_flow.flow.vtk" 2>"$work/stiff.log" | tee "$work/stiff.md"
echo
echo "== screening trials: work against accuracy (the four thesis fibres, three heights, three methods) =="
"$build/bench/screening_work_precision" "$root/examples/slot" | tee "$work/work_precision.md"
echo
echo "== against the NumPy/SciPy peer (bench/peer) =="
/usr/bin/python3 bench/peer/compare.py --fibreflow "$build/apps/fibreflow" --work "$work/peer" | tee "$work/peer.txt"
echo
/usr/bin/python3 - "$work/bench.json" <<'PY'
import json, sys
runs = {b["name"]: b for b in json.load(open(sys.argv[1]))["benchmarks"]}
def find(name):
    # Benchmarks with a fixed iteration count carry "/iterations:N".
    return runs.get(name) or next(b for key, b in runs.items() if key.startswith(name + "/"))
def cpu_us(name):
    b = find(name)
    scale = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}[b["time_unit"]]
    return b["cpu_time"] * scale
print("| quantity | measured | target | ratio to target |")
print("| --- | --- | --- | --- |")
trajectories = {}
for name, b in runs.items():
    if name.startswith("BM_ValidationTrajectory/"):
        trajectories[b.get("label", name)] = cpu_us(name)
best = min(trajectories, key=trajectories.get)
print(f"| validation trajectory, best ({best}) | {trajectories[best]:.0f} us | 1000 us | {trajectories[best] / 1000:.2f} |")
rhs = cpu_us("BM_RightHandSide/3/32")
print(f"| RHS m = 3, N = 32 | {rhs * 1e3:.0f} ns | 2000 ns | {rhs / 2:.2f} |")
# The node loops run in their x86-64-v3 clone where the CPU has AVX2 + FMA
# (src/fibre_model.cpp): their reference is then the GEMM built for it.
generic = runs["BM_AttainableRate"]["flop_rate"]
v3 = runs.get("BM_AttainableRateV3", {}).get("flop_rate")
peak = v3 or generic
print(f"| attainable rate (96x96 GEMM), generic x86-64 build | {generic / 1e9:.1f} GFLOP/s | | |")
if v3:
    print(f"| attainable rate (96x96 GEMM), x86-64-v3 (AVX2 + FMA), the reference below | "
          f"{v3 / 1e9:.1f} GFLOP/s | | |")
for name, b in runs.items():
    if name.startswith("BM_RightHandSide/"):
        m, n = name.split("/")[1:3]
        print(f"| RHS m = {m}, N = {n}: {b['flops']:.0f} flops | {cpu_us(name) * 1e3:.0f} ns, "
              f"{b['flop_rate'] / 1e9:.2f} GFLOP/s | | {b['flop_rate'] / peak:.0%} of attainable |")
for name, b in runs.items():
    if name.startswith("BM_Jacobian/"):
        m = name.split("/")[1]
        rhs_m = next((cpu_us(k) for k in runs if k.startswith(f"BM_RightHandSide/{m}/")), None)
        extra = f"{cpu_us(name) / rhs_m:.1f} right-hand sides" if rhs_m else ""
        print(f"| analytic Jacobian, m = {m} | {cpu_us(name) * 1e3:.0f} ns | | {extra} |")
for name, b in runs.items():
    if name.startswith("BM_Rod"):
        segments = name.split("/")[1]
        model = "modal m = 3" if segments == "0" else f"rod N = {segments}"
        what = {"BM_RodRightHandSide": "right-hand side", "BM_RodJacobian": "Jacobian",
                "BM_RodSlotTrajectory": "slot trajectory"}[name.split("/")[0]]
        print(f"| {what}, kraft arc, {model} | {cpu_us(name):.1f} us | | |")
for name, b in runs.items():
    if name.startswith("BM_ThesisSlotTrial/"):
        ms = cpu_us(name) / 1e3
        print(f"| thesis slot trial, {b.get('label', '')}, {b['rhs']:.0f} RHS | {ms:.3f} ms | "
              f"0.5 ms | {ms / 0.5:.2f} |")
for name, b in runs.items():
    if name.startswith("BM_ThesisSlotRun/"):
        ms = cpu_us(name) / 1e3
        print(f"| thesis slot run (every wall watched, no outputs), {b.get('label', '')}, "
              f"{b['steps']:.0f} steps | {ms:.3f} ms, contact watch {b['watch_share']:.0%} | "
              f"0.5 ms | {ms / 0.5:.2f} |")
for name, b in runs.items():
    if name.startswith("BM_GriddedLookup/") or name.startswith("BM_GriddedFibreLookup/"):
        print(f"| gridded lookup, {b.get('label', '')} | {cpu_us(name) * 1e3:.0f} ns | | |")
for name, b in runs.items():
    if name.startswith("BM_Peer"):
        print(f"| peer case in-process, {b.get('label', '')}: {b['steps']:.0f} steps, "
              f"{b['rhs']:.0f} RHS, {b['jacobians']:.0f} Jacobians | {cpu_us(name):.0f} us | | |")
solve = cpu_us("BM_SlotFlowSolve/0") / 1e6
print(f"| slot flow solve, Stokes | {solve:.2f} s | 60 s | {solve / 60:.3f} |")
print(f"| slot flow solve, Re = 100 | {cpu_us('BM_SlotFlowSolve/100') / 1e6:.2f} s | 60 s | {cpu_us('BM_SlotFlowSolve/100') / 6e7:.3f} |")
search = cpu_us("BM_CriticalHeightSearch") / 1e6
print(f"| H_fcrit search, flow cached | {search:.2f} s | 1 s | {search:.2f} |")
PY

# Populations on 1 and 2 threads and 2 MPI ranks, side by side.
/usr/bin/python3 "$root/bench/population_scaling.py" --fibreflow "$build/apps/fibreflow"

# Population throughput: the nylon pulp and the example kraft pulp on 2
# threads and 2 ranks (the 100,000-fibres-a-minute target).
/usr/bin/python3 "$root/bench/population_throughput.py" --fibreflow "$build/apps/fibreflow"
