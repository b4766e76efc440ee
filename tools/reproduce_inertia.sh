#!/usr/bin/env bash
# Fibre inertia over the screen slot (docs/inertia.md, docs/slot.md):
# H_fcrit of the four thesis fibres against channel velocity (0.1 to 5 m/s)
# and fibre density (0: inertialess, 1000 and 1500 kg/m^3 in water), the
# kraft pulp's passage ratio against length with and without the fibres'
# mass, and trajectories of heavy and massless fibres from the same height,
# with figures and tables.
#   tools/reproduce_inertia.sh [FIBREFLOW_BINARY] [OUTPUT_DIR] [--count N]
# About half a minute on 2 cores with the example pulp's 2000 fibres per
# population (--count N: fewer, for a quicker look).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
binary=${1:-$here/build/release/apps/fibreflow}
out=${2:-$here/out/inertia}
count=2000
[ "${3:-}" = --count ] && count=${4:?--count needs a number}
[ -x "$binary" ] || { echo "reproduce_inertia: no fibreflow binary at $binary (build first)" >&2; exit 2; }
mkdir -p "$out/cases"
rm -rf "$out/sweeps" "$out/populations" "$out/runs"
mkdir -p "$out/sweeps" "$out/populations" "$out/runs"
# Each slot example with a sweep over velocity and density. Every velocity
# is its own Stokes flow (solved once per sweep, no cache file). A fibre
# carried at 0.1 m/s takes longer than 0.1 s to the slot: the runs may last
# 1 s (each ends when the fibre touches a wall or leaves the channel). The
# scan is finer than hfcrit's default: the heights that enter can form a
# window narrower than 0.1 mm.
for name in nylon_straight nylon_arc30 kraft_straight kraft_arc30; do
  case_file="$out/cases/${name}_stokes.toml"
  sed -e 's#^cache_file = .*#cache_file = ""#' -e 's#^end_time = .*#end_time = 1.0#' \
      -e "s#^name = \"$name\"#name = \"${name}_stokes\"#" \
      -e 's#^modes = 3#modes = 3\ndensity = 0.0#' "$here/examples/slot/$name.toml" > "$case_file"
  cat >> "$case_file" <<'CASE'

[sweep]
mode = "hfcrit"
high = 1.2e-3
tolerance = 1.0e-6
scan = 24

[sweep.values]
flow.mean_velocity = [0.1, 0.3, 1.0, 2.0, 5.0]
fibre.density = [0.0, 1000.0, 1500.0]
CASE
  "$binary" sweep "$case_file" -o "$out/sweeps/$name" -q
done
# The kraft pulp at 1 and 3 m/s, without and with the fibres' mass.
for velocity in 1.0 3.0; do
  for density in 0.0 1500.0; do
    case_file="$out/cases/kraft_pulp_${velocity}_${density}.toml"
    sed -e 's#^cache_file = .*#cache_file = ""#' \
        -e "s#^mean_velocity = .*#mean_velocity = $velocity#" -e 's#^end_time = .*#end_time = 1.0#' \
        -e "s#^count = .*#count = $count#" \
        -e "s#^modes = 3#modes = 3\ndensity = $density#" \
        "$here/examples/population/kraft_pulp.toml" > "$case_file"
    "$binary" population "$case_file" -o "$out/populations/U${velocity}_rho${density}" -q
  done
done
# Trajectories from the inertialess H_fcrit, with and without mass (1 m/s).
for name in kraft_straight kraft_arc30; do
  massless="$out/cases/${name}_massless.toml"
  heavy="$out/cases/${name}_heavy.toml"
  sed -e "s#^cache_file = \"slot_flow.flow.vtk\"#cache_file = \"$here/examples/slot/slot_flow.flow.vtk\"#" \
      "$here/examples/slot/$name.toml" > "$massless"
  sed -e 's#^modes = 3#modes = 3\ndensity = 1500.0#' "$massless" > "$heavy"
  "$binary" hfcrit "$massless" --high 1.2e-3 --tolerance 1e-6 -o "$out/runs/${name}_hfcrit" \
    > "$out/runs/${name}_hfcrit.log"
  critical=$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['critical_height_m'])" \
             "$out/runs/${name}_hfcrit/hfcrit.json")
  "$binary" run "$massless" --start-height "$critical" -o "$out/runs/${name}_massless" -q
  "$binary" run "$heavy" --start-height "$critical" -o "$out/runs/${name}_heavy" -q
done
/usr/bin/python3 "$here/tools/inertia_figures.py" "$here/examples/slot/slot_flow.flow.vtk" "$out"
echo "reproduce_inertia: tables and figures in $out"
