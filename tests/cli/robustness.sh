#!/usr/bin/env bash
# robustness.sh FIBREFLOW EXAMPLES DATA WORKDIR
# (1) identical inputs give identical output bytes, run after run (the
# summary's wall time aside); (2) a run killed with SIGKILL mid-way leaves a
# CSV of whole rows and a summary saying it did not finish; (3) the summary's
# wall time includes the flow's solve.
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
# ---- a probe never writes over a run's files --------------------------------
# Found by a probe: `probe --force -o RUN/time_series.csv` replaced a live
# run's table, whose summary then counted rows the file did not hold.
cp killed/time_series.csv killed_rows.csv
for target in killed/time_series.csv killed/probe.csv a/time_series.csv; do
  status=0
  "$fibreflow" probe "$examples/shear_rigid_straight.toml" --points "$data/probe_points.csv" \
    -o "$target" --force > /dev/null 2> probe_error || status=$?
  [ "$status" -eq 4 ] || fail "probe -o $target --force: exit $status, expected 4"
done
grep -q "a file of the run in its folder" probe_error || fail "probe's refusal: $(cat probe_error)"
cmp -s killed_rows.csv killed/time_series.csv || fail "the probe changed the killed run's rows"
[ ! -e killed/probe.csv ] || fail "the probe wrote into a claimed folder"
"$fibreflow" probe "$examples/shear_rigid_straight.toml" --points "$data/probe_points.csv" \
  -o a/probe.csv > /dev/null || fail "a new file beside a finished run's was refused"
echo "probe: refused over a run's files and into a claimed folder"

# ---- wall time covers the flow's solve ---------------------------------------
# docs/outputs.md: statistics.wall_time_s is the whole run, the flow's solve
# included. On a finer grid the solve costs about 60 times the integration
# and its outputs; a wall time that left it out would be near their sum.
sed 's/fine_spacing = 0.05e-3/fine_spacing = 0.025e-3/; s/coarse_spacing = 0.2e-3/coarse_spacing = 0.1e-3/' \
  "$data/slot_coarse.toml" > solved.toml
start=$(date +%s.%N)
"$fibreflow" run solved.toml -o solved --force -q
end=$(date +%s.%N)
python3 - solved/summary.json "$start" "$end" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["statistics"]
elapsed = float(sys.argv[3]) - float(sys.argv[2])
parts = s["integration_wall_time_s"] + s["output_wall_time_s"]
assert s["wall_time_s"] > 10 * parts, (s["wall_time_s"], parts)
assert s["wall_time_s"] <= elapsed, (s["wall_time_s"], elapsed)
print(f"wall time {s['wall_time_s']:.3f} s (integration and outputs {parts:.4f} s, process {elapsed:.3f} s)")
PY

# ---- an output folder that cannot be made -----------------------------------
# An immutable (root) or read-only (other users) parent is named with the
# system's reason, status 4, never "No such file or directory".
mkdir -p locked
undo=""
if chattr +i locked 2>/dev/null; then
  undo="chattr -i locked"
elif [ "$(id -u)" -ne 0 ]; then
  chmod 555 locked && undo="chmod 755 locked"
fi
if [ -n "$undo" ]; then
  status=0
  message=$("$fibreflow" run "$examples/shear_rigid_straight.toml" -o locked/out -q 2>&1) || status=$?
  $undo
  [ "$status" -eq 4 ] || fail "a locked parent: exit $status, expected 4 ($message)"
  echo "$message" | grep -Eq "locked/out: cannot create output folder: (Operation not permitted|Permission denied)" ||
    fail "a locked parent: $message"
  echo "locked parent: $message"
else
  echo "locked parent: skipped (root without chattr)"
fi

echo "robustness.sh: all checks passed"
