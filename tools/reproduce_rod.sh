#!/usr/bin/env bash
# The rod model beside the modal one (docs/rod-model.md, docs/slot.md):
# H_fcrit of the four thesis slot fibres with both models and both contact
# rules, runs of both models at the modal model's H_fcrit, and the kinked
# kraft fibre (examples/rod) in shear and over the slot, with figures.
#   tools/reproduce_rod.sh [FIBREFLOW_BINARY] [OUTPUT_DIR] [--continued]
# The thesis's first-contact rule takes about two minutes on 2 cores;
# --continued adds the continued-contact rule (much longer: trials whose
# steps collapse on a corner run to their step budget).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
binary=${1:-$here/build/release/apps/fibreflow}
out=${2:-$here/out/rod}
rules="first-contact"
[ "${3:-}" = --continued ] && rules="first-contact continued"
[ -x "$binary" ] || { echo "reproduce_rod: no fibreflow binary at $binary (build first)" >&2; exit 2; }
mkdir -p "$out/cases" "$out/hfcrit" "$out/runs"
json_value() {
  /usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"
}
# The four slot examples as rod cases (64 segments) and, for the continued
# rule, with [contact] rule = "continued"; they share the examples' flow.
for name in nylon_straight nylon_arc30 kraft_straight kraft_arc30; do
  source_case="$here/examples/slot/$name.toml"
  for model in modal rod; do
    for rule in $rules; do
      case_file="$out/cases/${name}_${model}_${rule}.toml"
      sed -e "s#^cache_file = \"slot_flow.flow.vtk\"#cache_file = \"$here/examples/slot/slot_flow.flow.vtk\"#" \
          -e "s#^\[initial\]#[contact]\nrule = \"$rule\"\n\n[initial]#" "$source_case" > "$case_file"
      if [ "$model" = rod ]; then
        sed -i -e 's#^modes = .*#model = "rod"\nsegments = 64#' "$case_file"
      fi
      # Continued-contact trials whose steps collapse are called stalled;
      # the budget is 20 000 steps here (100 000 by default) to bound the time.
      if [ "$rule" = continued ]; then
        sed -i -e 's#^\[integrator\]#[integrator]\nmax_steps = 20000#' "$case_file"
      fi
      "$binary" hfcrit "$case_file" --high 1.2e-3 --tolerance 1e-6 \
        -o "$out/hfcrit/${name}_${model}_${rule}" > "$out/hfcrit/${name}_${model}_${rule}.log" 2>&1 ||
        echo "reproduce_rod: hfcrit ${name} ${model} ${rule} failed (see its log)"
    done
  done
  # Both models from the modal model's critical height (first contact).
  critical=$(json_value "$out/hfcrit/${name}_modal_first-contact/hfcrit.json" critical_height_m)
  for model in modal rod; do
    "$binary" run "$out/cases/${name}_${model}_first-contact.toml" --start-height "$critical" \
      -o "$out/runs/${name}_${model}" --force -q
  done
done
# The kinked fibre.
"$binary" run "$here/examples/rod/kinked_shear.toml" -o "$out/runs/kinked_shear" --force -q
"$binary" hfcrit "$here/examples/rod/kinked_slot.toml" --high 1.5e-3 --tolerance 1e-6 \
  -o "$out/hfcrit/kinked_slot" > "$out/hfcrit/kinked_slot.log"
critical=$(json_value "$out/hfcrit/kinked_slot/hfcrit.json" critical_height_m)
above=$(/usr/bin/python3 -c "import sys; print(float(sys.argv[1]) + 0.1e-3)" "$critical")
"$binary" run "$here/examples/rod/kinked_slot.toml" --start-height "$critical" \
  -o "$out/runs/kinked_slot_at_hfcrit" --force -q
"$binary" run "$here/examples/rod/kinked_slot.toml" --start-height "$above" \
  -o "$out/runs/kinked_slot_above" --force -q
/usr/bin/python3 "$here/tools/rod_figures.py" "$here/examples/slot/slot_flow.flow.vtk" "$out"
echo "reproduce_rod: table and figures in $out"
