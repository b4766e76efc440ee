#!/usr/bin/env bash
# inertia.sh FIBREFLOW DATA WORKDIR
# Fibre inertia from the command line (docs/inertia.md):
#  (1) a heavy pulp's fibres.csv and passage.csv are byte-identical for 1
#      and 2 threads, and a sweep over density gives the same sweep.csv on
#      1 and 2 threads;
#  (2) a run's summary carries the Stokes numbers, its time series the
#      kinetic energy (positive, the fibre thrown at 0.5 m/s across a 1 m/s
#      flow: T = lambda L |V|^2 / 2 at the start, to 1e-9);
#  (3) hfcrit with inertia runs, and the heavy kraft fibre enters from
#      higher than the massless one (it keeps its momentum toward the slot's
#      downstream wall; docs/slot.md#inertia).
set -uo pipefail
fibreflow=$1 data=$2 work=$3
case "$work" in /*/cli-work/*) ;; *) echo "inertia.sh: refusing work folder $work" >&2; exit 90 ;; esac
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 90
fail() { echo "inertia.sh: $*" >&2; exit 1; }
same() {  # FOLDER_A FOLDER_B FILE...
  local a=$1 b=$2; shift 2
  for f in "$@"; do cmp -s "$a/$f" "$b/$f" || fail "$a/$f and $b/$f differ"; done
}
json() { /usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval('d' + sys.argv[2]))" "$@"; }

# ---- (1) threads -----------------------------------------------------------------
cp "$data/population_lengths.csv" .
sed -e 's/^modes = 3/modes = 3\ndensity = 1500.0/' -e 's/^count = 48/count = 6/' \
  "$data/population_small.toml" > heavy.toml
grep -q '^density = 1500.0' heavy.toml || fail "population_small.toml changed: no density inserted"
for t in 1 2; do
  "$fibreflow" population heavy.toml -o "threads_$t" --threads $t -q || fail "population --threads $t failed"
  [ "$(json "threads_$t/summary.json" "['status']")" = completed ] || fail "--threads $t: not completed"
done
same threads_1 threads_2 fibres.csv passage.csv
[ "$(json threads_1/summary.json "['inputs']['fibre']['density']")" = 1500.0 ] || fail "the pulp has no mass"
sed -e 's/^modes = 3/modes = 3\ndensity = 0.0/' "$data/sweep_small.toml" > sweep.toml
grep -q '^\[sweep.values\]' sweep.toml || fail "sweep_small.toml has no [sweep.values]"
# Two fibres (straight and 30 degrees, ends toward the wall), each without
# and with mass.
sed -i -e 's/^\[sweep.values\]/[sweep.values]\nfibre.density = [0.0, 1500.0]/' \
  -e 's/^fibre.arc_angle_deg = .*/fibre.arc_angle_deg = [0.0, 30.0]/' \
  -e 's/^initial.orientation_deg = .*/initial.orientation_deg = [0.0]/' sweep.toml
for t in 1 2; do
  "$fibreflow" sweep sweep.toml -o "sweep_$t" --threads $t -q || fail "sweep --threads $t failed"
done
same sweep_1 sweep_2 sweep.csv
/usr/bin/python3 - sweep_1/sweep.csv <<'PY' || fail "the sweep's massless and heavy points do not differ"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
key = lambda r: (r["fibre.arc_angle_deg"], r["initial.orientation_deg"])
light = {key(r): r for r in rows if float(r["fibre.density"]) == 0.0}
heavy = {key(r): r for r in rows if float(r["fibre.density"]) == 1500.0}
assert len(light) == len(heavy) == 2, (len(light), len(heavy))
assert any(light[k]["decision_time_s"] != heavy[k]["decision_time_s"] for k in light)
PY

# ---- (2) a run's outputs -------------------------------------------------------------
"$fibreflow" run "$data/inertia_thrown.toml" -o thrown -q || fail "the thrown fibre's run failed"
[ "$(json thrown/summary.json "['inertia']['included']")" = True ] || fail "no inertia block"
/usr/bin/python3 - thrown <<'PY' || fail "time series or Stokes number wrong"
import csv, json, math, sys
folder = sys.argv[1]
summary = json.load(open(f"{folder}/summary.json"))
inertia = summary["inertia"]
assert inertia["stokes_number"] > 0 and inertia["drift_stokes_number"] > 0, inertia
rows = list(csv.DictReader(open(f"{folder}/time_series.csv")))
energy = [float(r["kinetic_energy_J"]) for r in rows]
assert all(e > 0 for e in energy), energy
lam, length = inertia["mass_per_length_kg_m"], 1.0e-3
# At the start: centroid velocity (0, 0.5) m/s and 100 rad/s about it.
expected = 0.5 * lam * length * (0.5**2) + 0.5 * lam * length**3 / 12 * 100.0**2
assert math.isclose(energy[0], expected, rel_tol=1e-9), (energy[0], expected)
assert math.isclose(float(rows[0]["centroid_v_m_s"]), 0.5, rel_tol=1e-12)
PY

# ---- (3) hfcrit -------------------------------------------------------------------------
sed -e 's/^modes = 3/modes = 3\ndensity = 1500.0/' "$data/slot_coarse.toml" > heavy_slot.toml
grep -q '^density = 1500.0' heavy_slot.toml || fail "slot_coarse.toml changed: no density inserted"
"$fibreflow" hfcrit "$data/slot_coarse.toml" --scan 6 --tolerance 1e-5 -o massless > massless.log ||
  fail "massless hfcrit failed"
"$fibreflow" hfcrit heavy_slot.toml --scan 6 --tolerance 1e-5 -o heavy > heavy.log || fail "heavy hfcrit failed"
/usr/bin/python3 - <<'PY' || fail "the heavy fibre does not enter from higher"
import json
light = json.load(open("massless/hfcrit.json"))["critical_height_m"]
heavy = json.load(open("heavy/hfcrit.json"))["critical_height_m"]
assert heavy > light + 1e-5, (light, heavy)
PY
echo "inertia.sh: all checks passed"
