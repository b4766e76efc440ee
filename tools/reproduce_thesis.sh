#!/usr/bin/env bash
# Runs every case in examples/thesis and makes thesis Figures 7.1.3-1 to
# 7.1.3-5 and the deflection table.
#   tools/reproduce_thesis.sh [FIBREFLOW_BINARY] [OUTPUT_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
binary=${1:-$here/build/release/apps/fibreflow}
out=${2:-$here/out/thesis}
[ -x "$binary" ] || { echo "reproduce_thesis: no fibreflow binary at $binary (build first)" >&2; exit 2; }
mkdir -p "$out/runs"
for case_file in "$here"/examples/thesis/*.toml; do
  name=$(basename "$case_file" .toml)
  "$binary" run "$case_file" -o "$out/runs/$name" --force
done
/usr/bin/python3 "$here/tools/thesis_figures.py" "$out/runs" "$out"
# Figure 7.1.3-5 again, from Python (docs/python.md), when the build has
# the module.
package="$(dirname "$(dirname "$binary")")/python"
if [ -d "$package/fibreflow" ]; then
  PYTHONPATH="$package" /usr/bin/python3 "$here/examples/python/thesis_modes.py" \
    "$out/python_thesis_modes.png" > "$out/python_thesis_modes.txt"
fi
echo "reproduce_thesis: figures and deflection_table.md in $out"
