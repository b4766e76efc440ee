#!/usr/bin/env bash
# Thesis section 7.2: H_fcrit of the nylon and kraft fibres, straight and
# 30 deg arcs (examples/slot), trajectory runs at and above H_fcrit, the
# flow figure and the table against the thesis.
#   tools/reproduce_slot.sh [FIBREFLOW_BINARY] [OUTPUT_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
binary=${1:-$here/build/release/apps/fibreflow}
out=${2:-$here/out/slot}
[ -x "$binary" ] || { echo "reproduce_slot: no fibreflow binary at $binary (build first)" >&2; exit 2; }
mkdir -p "$out/hfcrit" "$out/hfcrit_lowest" "$out/runs"
for name in nylon_straight nylon_arc30 kraft_straight kraft_arc30; do
  case_file="$here/examples/slot/$name.toml"
  # The default low end: the lowest height at which the fibre fits. H_f of
  # the midpoint (the default reference) and of the lowest point.
  "$binary" hfcrit "$case_file" --high 1.2e-3 --tolerance 1e-6 -o "$out/hfcrit/$name"
  "$binary" hfcrit "$case_file" --high 1.2e-3 --tolerance 1e-6 --reference lowest \
    -o "$out/hfcrit_lowest/$name"
  critical=$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['critical_height_m'])" \
             "$out/hfcrit/$name/hfcrit.json")
  above=$(/usr/bin/python3 -c "import sys; print(float(sys.argv[1]) + 0.1e-3)" "$critical")
  "$binary" run "$case_file" --start-height "$critical" -o "$out/runs/${name}_at_hfcrit" --force -q
  "$binary" run "$case_file" --start-height "$above" -o "$out/runs/${name}_above" --force -q
done
/usr/bin/python3 "$here/tools/slot_figures.py" "$here/examples/slot/slot_flow.flow.vtk" "$out"
echo "reproduce_slot: table and figures in $out"
