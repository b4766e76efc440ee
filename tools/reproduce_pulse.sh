#!/usr/bin/env bash
# The rotor's pulse (docs/pulsation.md): the kraft straight fibre of
# examples/slot over the slot in steady flow and in a foil pulse, its
# H_fcrit against the phase of a sinusoidal pulse, and the example pulp's
# passage ratio steady and in two pulses (against length, and against the
# pulse's frequency), with figures and tables.
#   tools/reproduce_pulse.sh [FIBREFLOW_BINARY] [OUTPUT_DIR] [--count N]
# About 70 s on 2 cores with 2000 fibres per population.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
binary=${1:-$here/build/release/apps/fibreflow}
out=${2:-$here/out/pulse}
count=2000
[ "${3:-}" = --count ] && count=${4:?--count needs a number}
[ -x "$binary" ] || { echo "reproduce_pulse: no fibreflow binary at $binary (build first)" >&2; exit 2; }
rm -rf "$out/cases" "$out/runs" "$out/populations"
mkdir -p "$out/cases" "$out/runs" "$out/populations"
cache="$here/examples/slot/slot_flow.flow.vtk"
# before_initial CASE PULSE_FILE: CASE with PULSE_FILE's lines put before [initial].
before_initial() {
  awk -v pulse="$2" '/^\[initial\]/ { while ((getline line < pulse) > 0) print line; close(pulse) }
    { print }' "$1"
}
cat > "$out/cases/foil_pulse.txt" <<'PULSE'
[flow.pulse]
kind = "foil"
period = 0.02
pulse_width = 0.004
peak_suction = 3.0
backflush_fraction = 0.6
phase_deg = 180.0

PULSE
cat > "$out/cases/sinusoid_pulse.txt" <<'PULSE'
[flow.pulse]
kind = "sinusoid"
period = 0.02
amplitude = 0.8

PULSE
# The fibre, steady and in the foil pulse (examples/pulse).
sed -e "s#^cache_file = .*#cache_file = \"$cache\"#" "$here/examples/slot/kraft_straight.toml" \
  > "$out/cases/steady.toml"
sed -e "s#^cache_file = .*#cache_file = \"$cache\"#" "$here/examples/pulse/kraft_straight_foil.toml" \
  > "$out/cases/foil.toml"
"$binary" run "$out/cases/steady.toml" -o "$out/runs/steady" -q
"$binary" run "$out/cases/foil.toml" -o "$out/runs/foil" -q
# Stapled by the suction, cleared by the backflush: the same fibre from
# 0.4 mm under the continued rule, its shape every 0.5 ms (shapes.pvd plays
# it in ParaView), and the same start in steady flow.
for flow in steady foil; do
  sed -e 's#^shape_interval = .*#shape_interval = 5.0e-4#' "$out/cases/$flow.toml" |
    awk '{ print } END { print "\n[contact]\nrule = \"continued\"" }' > "$out/cases/stapled_$flow.toml"
  "$binary" run "$out/cases/stapled_$flow.toml" --start-height 0.4e-3 -o "$out/runs/stapled_$flow" -q
done
# H_fcrit against the phase of a sinusoid (period 5 ms, amplitude 0.8).
for phase in 0 45 90 135 180 225 270 315; do
  case_file="$out/cases/sinusoid_$phase.toml"
  printf '[flow.pulse]\nkind = "sinusoid"\nperiod = 0.005\namplitude = 0.8\nphase_deg = %s\n\n' \
    "$phase" > "$out/cases/phase_$phase.txt"
  before_initial "$out/cases/steady.toml" "$out/cases/phase_$phase.txt" > "$case_file"
  # hfcrit scans 48 heights in a pulse (the heights that enter can form
  # several windows). A phase from which no scanned height enters is left out.
  "$binary" hfcrit "$case_file" -o "$out/runs/hfcrit_$phase" > "$out/runs/hfcrit_$phase.log" 2>&1 ||
    echo "reproduce_pulse: phase $phase deg: $(tail -1 "$out/runs/hfcrit_$phase.log")" >&2
done
"$binary" hfcrit "$out/cases/steady.toml" --scan 48 -o "$out/runs/hfcrit_steady" > /dev/null
# The example pulp: steady, the foil pulse, sinusoids of period 20 ms.
sed -e "s#^cache_file = .*#cache_file = \"$cache\"#" -e "s#^count = .*#count = $count#" \
  "$here/examples/population/kraft_pulp.toml" > "$out/cases/pulp_steady.toml"
before_initial "$out/cases/pulp_steady.toml" "$out/cases/foil_pulse.txt" > "$out/cases/pulp_foil.toml"
before_initial "$out/cases/pulp_steady.toml" "$out/cases/sinusoid_pulse.txt" \
  > "$out/cases/pulp_sinusoid.toml"
# A weaker sinusoid (amplitude 0.4): two strengths of one pulse.
sed -e 's#^amplitude = 0.8#amplitude = 0.4#' "$out/cases/pulp_sinusoid.toml" \
  > "$out/cases/pulp_sinusoid_weak.toml"
for flow in steady foil sinusoid sinusoid_weak; do
  "$binary" population "$out/cases/pulp_$flow.toml" -o "$out/populations/$flow" -q
done
# The pulp against the sinusoid's frequency (amplitude 0.8, the same mean).
for frequency in 10 25 100 250; do
  period=$(/usr/bin/python3 -c "print(1.0 / $frequency)")
  printf '[flow.pulse]\nkind = "sinusoid"\nperiod = %s\namplitude = 0.8\n\n' "$period" \
    > "$out/cases/frequency_$frequency.txt"
  before_initial "$out/cases/pulp_steady.toml" "$out/cases/frequency_$frequency.txt" \
    > "$out/cases/pulp_f$frequency.toml"
  "$binary" population "$out/cases/pulp_f$frequency.toml" -o "$out/populations/f$frequency" -q
done
# Quasi-steady against unsteady (docs/pulsation.md#unsteady): the fibre in
# the foil pulse on a coarser grid (0.05 mm at the slot), in the Stokes
# superposition (quasi-steady), in unsteady Stokes flow at Re = 100 (the
# pulse's inertia alone) and in Navier-Stokes flow at Re = 100, each flow
# solved in time over 64 steps a period; about half a minute.
for mode in superposition unsteady_stokes navier_stokes; do
  case $mode in
    superposition) reynolds=0.0 extra="" ;;
    unsteady_stokes) reynolds=100.0 extra='convection = false\nsteps_per_period = 64' ;;
    navier_stokes) reynolds=100.0 extra='steps_per_period = 64' ;;
  esac
  sed -e 's#^cache_file = .*#cache_file = ""\nfine_spacing = 0.05e-3\ncoarse_spacing = 0.2e-3#' \
    -e "s#^reynolds = .*#reynolds = $reynolds#" -e "s#^phase_deg = .*#&\n$extra#" \
    "$here/examples/pulse/kraft_straight_foil.toml" > "$out/cases/unsteady_$mode.toml"
  "$binary" run "$out/cases/unsteady_$mode.toml" -o "$out/runs/unsteady_$mode" -q
done
/usr/bin/python3 "$here/tools/pulse_figures.py" "$out"
echo "reproduce_pulse: tables and figures in $out"
