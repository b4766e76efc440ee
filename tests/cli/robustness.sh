#!/usr/bin/env bash
# robustness.sh FIBREFLOW EXAMPLES DATA WORKDIR
# Issue 4: (1) identical inputs give identical output bytes, run after run
# (the summary's wall time aside); (2) a run killed with SIGKILL mid-way
# leaves a CSV of whole rows and a summary saying it did not finish.
set -euo pipefail
fibreflow=$1 examples=$2 data=$3 work=$4
case "$work" in /*/cli-work/*) ;; *) echo "robustness.sh: refusing work folder $work" >&2; exit 90 ;; esac
rm -rf "$work" && mkdir -p "$work" && cd "$work"
fail() { echo "robustness.sh: $*" >&2; exit 1; }

# ---- determinism ------------------------------------------------------------
for case_file in "$examples/shear_rigid_straight.toml" "$examples/thesis/fig713_r343.8mm_a0.5deg_m3.toml"; do
  [ -f "$case_file" ] || fail "missing example $case_file"
  "$fibreflow" run "$case_file" -o a --force -q
  "$fibreflow" run "$case_file" -o b --force -q
  (cd a && find . -type f ! -name summary.json | sort) > files_a
  (cd b && find . -type f ! -name summary.json | sort) > files_b
  cmp -s files_a files_b || fail "$case_file: the two runs wrote different files"
  while read -r f; do cmp "a/$f" "b/$f" || fail "$case_file: $f differs between identical runs"; done < files_a
  strip() { grep -v 'wall_time_s"' "$1"; }
  diff <(strip a/summary.json) <(strip b/summary.json) ||
    fail "$case_file: summary.json differs beyond its wall time"
  echo "identical output: $(basename "$case_file") ($(wc -l < files_a) files)"
done

# ---- SIGKILL mid-way ----------------------------------------------------------
"$fibreflow" run "$data/long_run.toml" -o killed --force -q &
pid=$!
for _ in $(seq 100); do  # until some rows are written, at most 10 s
  [ -f killed/time_series.csv ] && [ "$(wc -l < killed/time_series.csv)" -gt 50 ] && break
  sleep 0.1
done
kill -KILL "$pid"
wait "$pid" 2>/dev/null && fail "the run finished before it was killed"
rows=$(($(wc -l < killed/time_series.csv) - 1))
[ "$rows" -gt 50 ] || fail "only $rows rows before the kill"
[ -z "$(tail -c 1 killed/time_series.csv)" ] || fail "time_series.csv ends inside a row"
fields=$(head -1 killed/time_series.csv | awk -F, '{print NF}')
awk -F, -v n="$fields" 'NF != n { bad = 1 } END { exit bad }' killed/time_series.csv ||
  fail "time_series.csv holds a row with the wrong number of fields"
/usr/bin/python3 - killed <<'PY'
import csv, json, math, sys
folder = sys.argv[1]
rows = list(csv.reader(open(f"{folder}/time_series.csv")))
for row in rows[1:]:
    assert all(math.isfinite(float(v)) for v in row), row  # every field a whole number
summary = json.load(open(f"{folder}/summary.json"))
assert summary["status"] == "running", summary["status"]  # not "completed"
print(f"killed run: {len(rows) - 1} whole rows, summary status '{summary['status']}'")
PY
echo "robustness.sh: all checks passed"
