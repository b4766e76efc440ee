#!/usr/bin/env bash
# A kraft pulp over the thesis's screen slot (examples/population): the
# population on all cores, its passage table and figures (fractionation
# curve, P against curl and stiffness, starting heights), and the sweep of
# straight fibres' H_fcrit against length and stiffness (examples/sweep).
#   tools/reproduce_population.sh [FIBREFLOW_BINARY] [OUTPUT_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
binary=${1:-$here/build/release/apps/fibreflow}
out=${2:-$here/out/population}
[ -x "$binary" ] || { echo "reproduce_population: no fibreflow binary at $binary (build first)" >&2; exit 2; }
mkdir -p "$out"
rm -rf "$out/kraft_pulp" "$out/straight_hfcrit"
"$binary" population "$here/examples/population/kraft_pulp.toml" -o "$out/kraft_pulp"
/usr/bin/python3 "$here/tools/population_figures.py" "$out/kraft_pulp"
"$binary" sweep "$here/examples/sweep/straight_hfcrit_length_stiffness.toml" -o "$out/straight_hfcrit"
echo "reproduce_population: populations and sweep in $out"
