#!/usr/bin/env bash
# concurrency.sh FIBREFLOW EXAMPLES DATA WORKDIR
# Many runs at once (docs/cli.md#concurrent-runs):
#  (1) two runs started together into one new output folder: exactly one
#      wins (exit 0, well-formed files), the other is refused with exit 4
#      before writing anything; 20 rounds;
#  (2) four first runs of one slot case sharing a flow cache: all exit 0 and
#      the cache is whole and reused afterwards; 10 rounds;
#  (3) cache_file naming a file that is not a flow cache (a user's field, a
#      case file) is refused and the file left byte-identical;
#  (4) a truncated or corrupt cache is rebuilt with a warning; a cache that
#      cannot be written is a warning; a cache_file naming a folder is
#      refused and leaves no temporary behind.
set -uo pipefail
fibreflow=$1 examples=$2 data=$3 work=$4
case "$work" in /*/cli-work/*) ;; *) echo "concurrency.sh: refusing work folder $work" >&2; exit 90 ;; esac
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 90
fail() { echo "concurrency.sh: $*" >&2; exit 1; }

well_formed() {  # FOLDER: whole rows, a completed summary, no lock or temporaries left
  local folder=$1
  [ -z "$(tail -c 1 "$folder/time_series.csv")" ] || fail "$folder/time_series.csv ends inside a row"
  local fields
  fields=$(head -1 "$folder/time_series.csv" | awk -F, '{print NF}')
  awk -F, -v n="$fields" 'NF != n { bad = 1 } END { exit bad }' "$folder/time_series.csv" ||
    fail "$folder/time_series.csv holds a row with the wrong number of fields"
  awk -F, 'NR > 1 && NF != 6 { bad = 1 } END { exit bad }' "$folder/shapes.csv" ||
    fail "$folder/shapes.csv holds a row with the wrong number of fields"
  /usr/bin/python3 -c "import json,sys; s = json.load(open(sys.argv[1])); assert s['status'] == 'completed', s['status']" \
    "$folder/summary.json" || fail "$folder/summary.json is not a completed summary"
  [ ! -e "$folder/.fibreflow.lock" ] || fail "$folder: the lock file was left behind"
  ! ls "$folder" | grep -q '\.tmp-' || fail "$folder: a temporary file was left behind"
}

# ---- (1) one new folder, two runs --------------------------------------------
case_file=$examples/shear_rigid_straight.toml
for round in $(seq 20); do
  rm -rf shared a.status b.status a.err b.err
  ("$fibreflow" run "$case_file" -o shared -q 2> a.err; echo $? > a.status) &
  ("$fibreflow" run "$case_file" -o shared -q 2> b.err; echo $? > b.status) &
  wait
  statuses=$(sort <(cat a.status) <(cat b.status) | tr '\n' ' ')
  [ "$statuses" = "0 4 " ] || fail "round $round: exit statuses $statuses, expected one 0 and one 4"
  grep -q "output folder exists and is not empty\|in use by another fibreflow run" a.err b.err ||
    fail "round $round: the loser's message does not say why"
  well_formed shared
done
# The winner's output equals a lone run's, byte for byte (the summary aside).
"$fibreflow" run "$case_file" -o lone -q
for f in time_series.csv shapes.csv shapes.pvd; do cmp -s "shared/$f" "lone/$f" || fail "$f differs from a lone run's"; done
echo "(1) 20 rounds of two runs into one new folder: one winner each, its files whole"
# A population into the folder of a run still writing is told it is in use
# (not "not empty, use --resume", which would be refused as in use).
"$fibreflow" run "$data/long_run.toml" -o live -q &
live=$!
for _ in $(seq 100); do [ -f live/time_series.csv ] && break; sleep 0.1; done
"$fibreflow" population "$data/population_small.toml" -o live -q 2> live.err
status=$?
kill "$live" 2> /dev/null; wait "$live" 2> /dev/null
[ "$status" = 4 ] || fail "a population into a live run's folder: exit $status, expected 4"
grep -q "live: output folder is in use by another fibreflow run" live.err || fail "message: $(cat live.err)"
echo "(1b) a population into a live run's folder: refused as in use"

# ---- (2) a shared flow cache -------------------------------------------------
sed -e 's/^cache_file = ""/cache_file = "shared.flow.vtk"/' -e 's/^end_time = 0.1/end_time = 0.002/' \
  "$data/slot_coarse.toml" > slot.toml
grep -q 'cache_file = "shared.flow.vtk"' slot.toml || fail "could not write slot.toml"
for round in $(seq 10); do
  rm -rf shared.flow.vtk* run_* status_*
  for i in 1 2 3 4; do ("$fibreflow" run slot.toml -o "run_$i" -q 2> "err_$i"; echo $? > "status_$i") & done
  wait
  for i in 1 2 3 4; do
    [ "$(cat "status_$i")" = 0 ] || fail "round $round: run $i exited $(cat "status_$i"): $(cat "err_$i")"
    well_formed "run_$i"
  done
  ! ls | grep -q 'shared.flow.vtk.tmp' || fail "round $round: a cache temporary was left behind"
  sed -n 2p shared.flow.vtk | grep -q '^fibreflow slot-channel v1 ' || fail "round $round: the cache has no signature"
  "$fibreflow" run slot.toml -o reuse -q --force 2> reuse.err || fail "round $round: a run reading the cache failed"
  grep -q '"flow": "slot channel flow (cached' reuse/summary.json || fail "round $round: the cache was not reused"
  [ ! -s reuse.err ] || fail "round $round: reading the cache warned: $(cat reuse.err)"
  cmp -s run_1/time_series.csv reuse/time_series.csv || fail "round $round: the cached flow gives other rows"
done
echo "(2) 10 rounds of four first runs sharing a cache: all exit 0, the cache whole and reused"

# ---- (3) a file that is not a cache is never replaced ------------------------
cp "$data/truncated_field.vtk" users_field.vtk
cp slot.toml own_case.toml
sed -i 's/^cache_file = "shared.flow.vtk"/cache_file = "users_field.vtk"/' slot.toml
sed -e 's/^cache_file = "shared.flow.vtk"/cache_file = "own_case.toml"/' own_case.toml > self.toml && mv self.toml own_case.toml
for target in users_field.vtk own_case.toml; do
  case_to_run=slot.toml; [ "$target" = own_case.toml ] && case_to_run=own_case.toml
  cp "$target" "$target.before"
  "$fibreflow" run "$case_to_run" -o "refused_$target" -q 2> refused.err
  status=$?
  [ "$status" = 2 ] || fail "cache_file = $target: exit $status, expected 2"
  grep -q "not a fibreflow flow cache" refused.err || fail "cache_file = $target: message: $(cat refused.err)"
  cmp -s "$target" "$target.before" || fail "cache_file = $target: the file was changed"
  [ ! -e "refused_$target" ] || fail "cache_file = $target: an output folder was left behind"
done
echo "(3) a user's field and a case file named as cache_file: refused, left byte-identical"

# ---- (4) corrupt, unwritable and folder caches -------------------------------
sed -e 's/^cache_file = .*/cache_file = "corrupt.flow.vtk"/' slot.toml > corrupt.toml
"$fibreflow" run corrupt.toml -o corrupt_first -q || fail "first run with corrupt.flow.vtk failed"
head -c 30000 corrupt.flow.vtk > cut && mv cut corrupt.flow.vtk
"$fibreflow" run corrupt.toml -o corrupt_rebuilt -q 2> rebuilt.err || fail "a truncated cache failed the run: $(cat rebuilt.err)"
grep -q "warning: the flow cache is unreadable" rebuilt.err || fail "no warning for a truncated cache"
cmp -s corrupt_first/time_series.csv corrupt_rebuilt/time_series.csv || fail "the rebuilt cache gives other rows"
"$fibreflow" run corrupt.toml -o corrupt_after -q 2> after.err || fail "the run after the rebuild failed"
[ ! -s after.err ] || fail "the rebuilt cache still warns: $(cat after.err)"

sed -e 's|^cache_file = .*|cache_file = "/proc/fibreflow-no-cache-here.vtk"|' slot.toml > unwritable.toml
"$fibreflow" run unwritable.toml -o unwritable -q 2> unwritable.err || fail "an unwritable cache failed the run"
grep -q "warning: cannot write the flow cache" unwritable.err || fail "no warning for an unwritable cache"
well_formed unwritable

mkdir cache_folder
sed -e 's|^cache_file = .*|cache_file = "cache_folder"|' slot.toml > folder.toml
"$fibreflow" run folder.toml -o folder_out -q 2> folder.err
status=$?
[ "$status" = 2 ] || fail "cache_file naming a folder: exit $status, expected 2"
grep -q "cache_file: .*is a folder" folder.err || fail "cache_file naming a folder: message: $(cat folder.err)"
[ -z "$(ls -A cache_folder)" ] && ! ls | grep -q '\.tmp' || fail "cache_file naming a folder left files"
echo "(4) truncated cache rebuilt with a warning; unwritable cache a warning; a folder refused"
echo "concurrency.sh: all checks passed"
