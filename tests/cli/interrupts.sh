#!/usr/bin/env bash
# interrupts.sh FIBREFLOW DATA WORKDIR
# Interrupts, full disks and file size limits (docs/cli.md#interrupts):
#  (1) SIGINT and SIGTERM end a run after its current step with exit 130 and
#      143, whole rows, and a summary "interrupted" with the time reached;
#  (2) hfcrit -o keeps every finished trial in hfcrit.json: "interrupted"
#      after SIGINT, "running" (with the trials) after SIGKILL;
#  (3) a full disk (a small tmpfs, where the machine lets us mount one) and a
#      file size limit (ulimit -f, always): exit 4, files of whole rows, and
#      a summary "failed" with the reason.
set -uo pipefail
fibreflow=$1 data=$2 work=$3
case "$work" in /*/cli-work/*) ;; *) echo "interrupts.sh: refusing work folder $work" >&2; exit 90 ;; esac
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 90
fail() { echo "interrupts.sh: $*" >&2; exit 1; }

whole_rows() {  # CSV
  [ -s "$1" ] || fail "$1 is missing or empty"
  [ -z "$(tail -c 1 "$1")" ] || fail "$1 ends inside a row"
  local fields
  fields=$(head -1 "$1" | awk -F, '{print NF}')
  awk -F, -v n="$fields" 'NF != n { bad = 1 } END { exit bad }' "$1" || fail "$1 holds a row with the wrong number of fields"
}
summary_field() {  # FILE EXPRESSION
  /usr/bin/python3 -c "import json,sys; s = json.load(open(sys.argv[1])); print($2)" "$1"
}
wait_for_rows() {  # FILE ROWS
  for _ in $(seq 200); do
    [ -f "$1" ] && [ "$(wc -l < "$1")" -gt "$2" ] && return 0
    sleep 0.05
  done
  fail "$1 did not reach $2 rows"
}

# ---- (1) SIGINT, SIGTERM ------------------------------------------------------
for signal in INT TERM; do
  expected=130; [ $signal = TERM ] && expected=143
  "$fibreflow" run "$data/long_run.toml" -o "stopped_$signal" -q 2> "stopped_$signal.err" &
  pid=$!
  wait_for_rows "stopped_$signal/time_series.csv" 20
  kill -$signal $pid
  wait $pid
  status=$?
  [ $status = $expected ] || fail "SIG$signal: exit $status, expected $expected"
  grep -q "interrupted by SIG$signal at t = " "stopped_$signal.err" || fail "SIG$signal: message: $(cat "stopped_$signal.err")"
  whole_rows "stopped_$signal/time_series.csv"
  [ "$(summary_field "stopped_$signal/summary.json" "s['status']")" = interrupted ] || fail "SIG$signal: summary not 'interrupted'"
  [ "$(summary_field "stopped_$signal/summary.json" "s['interrupted']['signal']")" = "SIG$signal" ] || fail "SIG$signal: summary names no signal"
  reached=$(summary_field "stopped_$signal/summary.json" "s['interrupted']['time_s'] > 0 and s['interrupted']['time_s'] < 1000")
  [ "$reached" = True ] || fail "SIG$signal: the summary's time reached is not in (0, end time)"
  last=$(tail -1 "stopped_$signal/time_series.csv" | cut -d, -f1)
  /usr/bin/python3 -c "import sys; assert float(sys.argv[1]) <= float(sys.argv[2]) + 1e-12" "$last" \
    "$(summary_field "stopped_$signal/summary.json" "s['interrupted']['time_s']")" || fail "SIG$signal: rows beyond the time reached"
  [ ! -e "stopped_$signal/.fibreflow.lock" ] || fail "SIG$signal: the lock file was left behind"
done
echo "(1) SIGINT and SIGTERM: exit 130 and 143, whole rows, summary 'interrupted' with the time reached"

# ---- (2) hfcrit -o --------------------------------------------------------------
# A long scan (many cheap trials) so that the signal comes mid-search.
for signal in INT KILL; do
  "$fibreflow" hfcrit "$data/slot_coarse.toml" --scan 20000 -o "search_$signal" > "search_$signal.log" 2>&1 &
  pid=$!
  for _ in $(seq 200); do
    [ -f "search_$signal/hfcrit.json" ] && [ "$(summary_field "search_$signal/hfcrit.json" "len(s['trials'])")" -ge 5 ] && break
    sleep 0.05
  done
  kill -$signal $pid
  wait $pid
  status=$?
  expected=130; [ $signal = KILL ] && expected=137
  [ $status = $expected ] || fail "hfcrit SIG$signal: exit $status, expected $expected"
  trials=$(summary_field "search_$signal/hfcrit.json" "len(s['trials'])")
  [ "$trials" -ge 5 ] || fail "hfcrit SIG$signal: only $trials trials kept"
  printed=$(grep -cE '^ +[0-9]+ +[0-9.]+ ' "search_$signal.log")
  [ "$trials" -ge $((printed - 1)) ] || fail "hfcrit SIG$signal: $printed trials printed, $trials kept"
  status_word=$(summary_field "search_$signal/hfcrit.json" "s['status']")
  want=interrupted; [ $signal = KILL ] && want=running
  [ "$status_word" = $want ] || fail "hfcrit SIG$signal: hfcrit.json says '$status_word', expected '$want'"
done
echo "(2) hfcrit -o: every finished trial kept after SIGINT (status 'interrupted') and SIGKILL ('running')"

# ---- (3) full disk, file size limit ------------------------------------------------
check_failed_run() {  # FOLDER WHAT
  whole_rows "$1/time_series.csv"
  [ "$(summary_field "$1/summary.json" "s['status']")" = failed ] || fail "$2: summary not 'failed'"
  summary_field "$1/summary.json" "s['failure']['reason']" | grep -q "write failed" || fail "$2: the summary gives no reason"
}
(ulimit -f 64; exec "$fibreflow" run "$data/long_run.toml" -o limited -q 2> limited.err)
status=$?
[ $status = 4 ] || fail "file size limit: exit $status, expected 4"
grep -q "write failed: File too large (the file ends at its last whole row)" limited.err || fail "file size limit: message: $(cat limited.err)"
check_failed_run limited "file size limit"
echo "(3a) file size limit (ulimit -f 64): exit 4, whole rows, summary 'failed' with the reason"

mkdir -p small_disk
if mount -t tmpfs -o size=256k tmpfs small_disk 2> /dev/null; then
  "$fibreflow" run "$data/long_run.toml" -o small_disk/full -q 2> full.err
  status=$?
  rows=$(($(wc -l < small_disk/full/time_series.csv) - 1))
  check_failed_run small_disk/full "full disk" || { umount small_disk; exit 1; }
  grep -q "No space left on device" full.err || { umount small_disk; fail "full disk: message: $(cat full.err)"; }
  umount small_disk
  [ $status = 4 ] || fail "full disk: exit $status, expected 4"
  echo "(3b) full disk (256 KiB tmpfs): exit 4, $rows whole rows, summary 'failed' with the reason"
else
  echo "(3b) skipped: this machine does not let the test mount a tmpfs"
fi
# A population whose passage.csv cannot be written (20000 length classes
# under a file size limit that fibres.csv and the summary fit): exit 4, the
# summary 'failed' with the reason, every fibre kept; --resume writes it.
cp "$data/population_lengths.csv" .
/usr/bin/python3 - "$data/population_small.toml" <<'PY' > classes.toml
import sys
text = open(sys.argv[1]).read().replace("count = 48", "count = 6")
edges = ", ".join(repr(1e-3 + k * 1e-7) for k in range(20001))
print(text + "\n[population.classes]\nlength = [" + edges + "]\n")
PY
(ulimit -f 700; exec "$fibreflow" population classes.toml -o classes -q 2> classes.err)
status=$?
[ $status = 4 ] || fail "passage.csv past the file size limit: exit $status, expected 4"
grep -q "classes/passage.csv: not written (write failed: File too large)" classes.err ||
  fail "passage.csv past the limit: message: $(cat classes.err)"
[ "$(summary_field classes/summary.json "s['status']")" = failed ] ||
  fail "passage.csv past the limit: the summary does not say failed"
summary_field classes/summary.json "s['failure']['reason']" | grep -q "fibres.csv holds every fibre" ||
  fail "passage.csv past the limit: the summary gives no reason"
[ "$(($(wc -l < classes/fibres.csv) - 1))" = 6 ] || fail "passage.csv past the limit: fibres lost"
"$fibreflow" population classes.toml -o classes --resume -q || fail "resume after the limit"
[ "$(summary_field classes/summary.json "s['status']")" = completed ] || fail "resume: not completed"
[ -s classes/passage.csv ] || fail "resume: no passage.csv"
echo "(3c) passage.csv past a file size limit: exit 4, summary 'failed', fibres kept; --resume writes it"
echo "interrupts.sh: all checks passed"
