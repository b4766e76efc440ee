#!/usr/bin/env bash
# population.sh FIBREFLOW DATA WORKDIR
# Populations and sweeps (docs/population.md):
#  (1) fibres.csv and passage.csv are byte-identical for 1, 2 and 3 threads,
#      and for 2 MPI ranks (mpirun --oversubscribe; skipped without mpirun);
#      also in a pulse solved in time (each process solves it, phases drawn);
#  (2) after SIGKILL, --resume runs only what is missing and the final files
#      equal an uninterrupted run's, byte for byte; after SIGINT the summary
#      says "interrupted" (exit 130) and --resume completes it the same way;
#  (3) an existing population folder is refused without --resume (4), and
#      --resume with other inputs is refused (2);
#  (4) a sweep's sweep.csv is the same for 1 and 2 threads and after a resume;
#  (5) --resume refuses another command's folder and rows edited by hand;
#  (6) a population with no decided fibre exits 3 without P.
set -uo pipefail
fibreflow=$1 data=$2 work=$3
case "$work" in /*/cli-work/*) ;; *) echo "population.sh: refusing work folder $work" >&2; exit 90 ;; esac
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 90
fail() { echo "population.sh: $*" >&2; exit 1; }
same() {  # FOLDER_A FOLDER_B FILE...
  local a=$1 b=$2; shift 2
  for f in "$@"; do cmp -s "$a/$f" "$b/$f" || fail "$a/$f and $b/$f differ"; done
}
status_of() { /usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['status'])" "$1"; }

cp "$data/population_lengths.csv" .
cp "$data/population_small.toml" small.toml
sed 's/^count = 48/count = 400/' small.toml > large.toml

# ---- (1) threads and ranks -----------------------------------------------------
for t in 1 2 3; do
  "$fibreflow" population small.toml -o "threads_$t" --threads $t -q || fail "--threads $t failed"
  [ "$(status_of "threads_$t/summary.json")" = completed ] || fail "--threads $t: not completed"
done
[ "$(($(wc -l < threads_1/fibres.csv) - 1))" = 48 ] || fail "fibres.csv does not hold 48 fibres"
same threads_1 threads_2 fibres.csv passage.csv
same threads_1 threads_3 fibres.csv passage.csv
echo "(1a) 48 fibres: fibres.csv and passage.csv identical for 1, 2 and 3 threads"
if command -v mpirun > /dev/null; then
  # OpenMPI's own allocations are not the project's: no leak report for them.
  ASAN_OPTIONS="${ASAN_OPTIONS:-}:detect_leaks=0" OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    mpirun --oversubscribe -np 2 "$fibreflow" population small.toml -o ranks_2 --threads 1 -q ||
    fail "mpirun -np 2 failed"
  grep -q '"ranks": 2' ranks_2/summary.json || fail "the MPI run did not use 2 ranks"
  same threads_1 ranks_2 fibres.csv passage.csv
  echo "(1b) 2 MPI ranks: identical to one process"
  # A one-process command is refused under mpirun, said once, before any
  # work (its ranks used to race for one folder).
  ASAN_OPTIONS="${ASAN_OPTIONS:-}:detect_leaks=0" OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    mpirun --oversubscribe -np 2 "$fibreflow" run small.toml -o ranks_run -q 2> ranks_run.err &&
    fail "run under mpirun -np 2 was not refused"
  [ "$(grep -c 'run is one process: under mpirun (2 ranks)' ranks_run.err)" = 1 ] ||
    fail "run under mpirun: $(cat ranks_run.err)"
  [ ! -e ranks_run ] || fail "run under mpirun made its folder"
  echo "(1c) run under 2 MPI ranks: refused once, nothing written"
else
  echo "(1b) skipped: no mpirun on this machine"
fi
# A pulse solved in time (Re = 20, a coarse 16-snapshot period on a grid
# of 0.1 mm at the slot, twice the small pulp's spacing: the solve is most
# of this check's time under the sanitizers): every process solves the
# same periodic flow and draws the same arrival phases.
sed 's/^fine_spacing = 0.05e-3/fine_spacing = 0.1e-3/; s/^coarse_spacing = 0.2e-3/coarse_spacing = 0.4e-3/; s/^cache_file = ""/cache_file = ""\nreynolds = 20\nslot_velocity_ratio = 0.67\n[flow.pulse]\nkind = "sinusoid"\nperiod = 0.01\namplitude = 0.8\nsteps_per_period = 16\nmax_periods = 6\nperiodicity = 1e-3/; s/^count = 48/count = 24/' \
  small.toml > pulse.toml
for t in 1 2; do
  "$fibreflow" population pulse.toml -o "pulse_$t" --threads $t -q || fail "pulse --threads $t failed"
done
grep -q '"kind": "sinusoid"' pulse_1/summary.json || fail "the pulse population has no pulse"
same pulse_1 pulse_2 fibres.csv passage.csv
if command -v mpirun > /dev/null; then
  ASAN_OPTIONS="${ASAN_OPTIONS:-}:detect_leaks=0" OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    mpirun --oversubscribe -np 2 "$fibreflow" population pulse.toml -o pulse_ranks --threads 1 -q ||
    fail "mpirun -np 2 of the pulse failed"
  same pulse_1 pulse_ranks fibres.csv passage.csv
fi
cut -d, -f11 pulse_1/fibres.csv | sort -u | wc -l | grep -qv '^2$' || fail "one start time for all fibres"
echo "(1c) a pulse solved in time: identical for 1 and 2 threads and 2 ranks"

# ---- (2) kill, interrupt, resume -------------------------------------------------
"$fibreflow" population large.toml -o whole -q || fail "the uninterrupted population failed"
for signal in KILL INT; do
  "$fibreflow" population large.toml -o "stopped_$signal" --threads 2 -q 2> "stopped_$signal.err" &
  pid=$!
  for _ in $(seq 400); do
    [ -f "stopped_$signal/fibres.csv" ] && [ "$(wc -l < "stopped_$signal/fibres.csv")" -gt 20 ] && break
    sleep 0.05
  done
  kill -$signal $pid
  wait $pid
  status=$?
  expected=137; [ $signal = INT ] && expected=130
  [ $status = $expected ] || fail "SIG$signal: exit $status, expected $expected"
  rows=$(($(wc -l < "stopped_$signal/fibres.csv") - 1))
  [ "$rows" -lt 400 ] || fail "SIG$signal: the population finished before the signal"
  if [ $signal = INT ]; then
    [ "$(status_of stopped_INT/summary.json)" = interrupted ] || fail "SIGINT: summary not 'interrupted'"
    grep -q "after $rows of 400 fibres" stopped_INT.err || fail "SIGINT: message: $(cat stopped_INT.err)"
  else
    [ "$(status_of stopped_KILL/summary.json)" = running ] || fail "SIGKILL: summary not 'running'"
  fi
  [ ! -e "stopped_$signal/passage.csv" ] || fail "SIG$signal: passage.csv written for an unfinished population"
  "$fibreflow" population large.toml -o "stopped_$signal" --resume -q || fail "SIG$signal: --resume failed"
  grep -q "\"resumed_from\": $rows," "stopped_$signal/summary.json" || fail "SIG$signal: the summary does not say it resumed from $rows"
  same whole "stopped_$signal" fibres.csv passage.csv
  echo "(2) SIG$signal after $rows of 400 fibres: --resume ran the rest, files identical to an uninterrupted run"
done

# ---- (3) refusals -------------------------------------------------------------------
"$fibreflow" population large.toml -o whole -q 2> refused.err
[ $? = 4 ] || fail "an existing population folder was not refused"
grep -q "use --resume" refused.err || fail "the refusal does not mention --resume: $(cat refused.err)"
sed 's/^seed = 7/seed = 8/' large.toml > other.toml
"$fibreflow" population other.toml -o whole --resume -q 2> other.err
[ $? = 2 ] || fail "--resume with other inputs was not refused"
grep -q "run from other inputs (population.seed: was 7, now 8)" other.err || fail "message: $(cat other.err)"
same whole stopped_KILL fibres.csv passage.csv
echo "(3) an existing folder refused without --resume; --resume with another seed refused"

# ---- (4) sweeps ------------------------------------------------------------------------
"$fibreflow" sweep "$data/sweep_small.toml" -o sweep_1 --threads 1 -q || fail "sweep, 1 thread"
"$fibreflow" sweep "$data/sweep_small.toml" -o sweep_2 --threads 2 -q || fail "sweep, 2 threads"
[ "$(($(wc -l < sweep_1/sweep.csv) - 1))" = 6 ] || fail "sweep.csv does not hold 6 points"
same sweep_1 sweep_2 sweep.csv
head -4 sweep_1/sweep.csv > cut && mkdir sweep_r && mv cut sweep_r/sweep.csv && cp sweep_1/summary.json sweep_r/
"$fibreflow" sweep "$data/sweep_small.toml" -o sweep_r --resume -q || fail "sweep --resume"
same sweep_1 sweep_r sweep.csv
grep -q '"resumed_from": 3,' sweep_r/summary.json || fail "the sweep did not resume from point 3"
# A kept row with a count or wall fibreflow never writes is refused with its line.
for edit in 's/^(1,([^,]*,){5})[^,]*,/\1the-moon,/:wall .the-moon. is not one fibreflow writes' \
            's/,509,/,-5,/:holds .-5., not a whole count'; do
  rm -rf sweep_e && mkdir sweep_e && head -4 sweep_1/sweep.csv > sweep_e/sweep.csv
  sed -E -i "${edit%%:*}" sweep_e/sweep.csv && cp sweep_1/summary.json sweep_e/
  "$fibreflow" sweep "$data/sweep_small.toml" -o sweep_e --resume -q 2> sweep_e.err
  [ $? = 2 ] || fail "sweep --resume kept an edited row ($edit): $(cat sweep_e.err)"
  grep -q "sweep.csv:[0-9]*: .*${edit#*:}" sweep_e.err || fail "message: $(cat sweep_e.err)"
done
# [sweep] high above the channel is refused when read, unless the sweep
# varies the channel's height.
sed -e 's/^mode = "trajectory"/mode = "hfcrit"\nhigh = 5.0e-3/' "$data/sweep_small.toml" > high.toml
"$fibreflow" check high.toml > /dev/null 2> high.err
[ $? = 2 ] || fail "[sweep] high above the channel was not refused"
grep -q "\[sweep\] high: 0.005 m is not below the channel's height" high.err || fail "message: $(cat high.err)"
sed -e 's/^\[sweep.values\]/[sweep.values]\nflow.channel_height = [2.0e-3, 6.0e-3]/' high.toml > high_swept.toml
"$fibreflow" check high_swept.toml > /dev/null 2> high_swept.err ||
  fail "a high within a swept channel was refused: $(cat high_swept.err)"
# A sweep none of whose points can start is no result: status 2, said.
sed 's/^midpoint = \[-10.25e-3, 0.4e-3\]/midpoint = [-10.25e-3, 0.0]/' "$data/sweep_small.toml" > on_wall.toml
"$fibreflow" sweep on_wall.toml -o on_wall -q 2> on_wall.err
[ $? = 2 ] || fail "a sweep of fibres on the wall: exit $?, expected 2: $(cat on_wall.err)"
grep -q "none of the 6 points gave a result" on_wall.err || fail "message: $(cat on_wall.err)"
grep -q '"status": "undecided"' on_wall/summary.json || fail "the sweep's summary does not say undecided"
echo "(4) sweep: identical for 1 and 2 threads and after a resume from point 3"
# ---- (5) resume only this command's own, unedited run ------------------------------------
expect_refusal() {  # STATUS PATTERN COMMAND...
  local status=$1 pattern=$2; shift 2
  "$@" -q 2> refusal.err
  local got=$?
  [ $got = "$status" ] || fail "$*: exit $got, expected $status: $(cat refusal.err)"
  grep -q -- "$pattern" refusal.err || fail "$*: message: $(cat refusal.err)"
}
"$fibreflow" run small.toml -o a_run -q || fail "run"
cp a_run/summary.json a_run.summary
expect_refusal 2 "holds the output of fibreflow run, not of a population" \
  "$fibreflow" population small.toml -o a_run --resume
cmp -s a_run/summary.json a_run.summary || fail "a refused resume replaced the run's summary"
expect_refusal 2 "holds the output of fibreflow population, not of a sweep" \
  "$fibreflow" sweep "$data/sweep_small.toml" -o whole --resume
expect_refusal 2 "holds the output of fibreflow sweep, not of a population" \
  "$fibreflow" population small.toml -o sweep_1 --resume
mkdir foreign && echo data > foreign/notes.txt
expect_refusal 2 "holds no population summary" "$fibreflow" population small.toml -o foreign --resume
# A kept row edited by hand (an impossible length, a NaN diameter) is refused with its line.
for edit in 's/^3,[^,]*,/3,-1,/' 's/^(5,[^,]*,[^,]*,[^,]*,[^,]*,)[^,]*,/\1nan,/'; do
  rm -rf edited && cp -r threads_1 edited && sed -E -i "$edit" edited/fibres.csv
  head -10 edited/fibres.csv > edited/cut && mv edited/cut edited/fibres.csv
  cp threads_1/summary.json edited/summary.json
  expect_refusal 2 "fibres.csv:[0-9]*: .*draw gives" "$fibreflow" population small.toml -o edited --resume
done
# ... and so is a kept outcome's wall or count that fibreflow never writes.
for edit in 's/^(4,([^,]*,){12})[^,]*,/\1the-moon,/:wall .the-moon. is not one fibreflow writes' \
            's/^(4,([^,]*,){13})[^,]*,/\15.5,/:holds .5.5., not a whole count'; do
  rm -rf edited && cp -r threads_1 edited && sed -E -i "${edit%%:*}" edited/fibres.csv
  head -10 edited/fibres.csv > edited/cut && mv edited/cut edited/fibres.csv
  cp threads_1/summary.json edited/summary.json
  expect_refusal 2 "fibres.csv:[0-9]*: .*${edit#*:}" "$fibreflow" population small.toml -o edited --resume
done
echo "(5) --resume refuses another command's folder, a foreign folder and edited rows (file:line)"

# ---- (6) a population with no decided fibre is no result ------------------------------------
sed 's/^end_time = 0.1/end_time = 1.0e-6/' small.toml > undecided.toml
expect_refusal 3 "none of the 48 fibres was decided" "$fibreflow" population undecided.toml -o undecided
[ "$(status_of undecided/summary.json)" = undecided ] || fail "the summary of an undecided population"
grep -q '"passage_ratio": null' undecided/summary.json || fail "an undecided population has a P"
sed 's/^midpoint = \[-10.25e-3, 1.0e-3\]/midpoint = [2.0e-3, 1.0e-3]/' small.toml > downstream.toml
expect_refusal 2 "must start upstream of the slot" "$fibreflow" population downstream.toml -o downstream
# A pulse whose period mean nearly cancels leaves the slot no share of the
# flux to divide by: refused, not a passage ratio of 10^5.
sed 's/^cache_file = ""/cache_file = ""\n[flow.pulse]\nkind = "table"\ntimes = [0.0, 0.01, 0.02]\nslot_velocity_ratios = [1.0, -1.0, 1.0]\nmean_velocities = [1.0, 1.0, 1.0]/' \
  small.toml > cancelled.toml
"$fibreflow" check cancelled.toml > /dev/null 2> cancelled.err
[ $? = 2 ] || fail "a pulse of no mean slot flux was not refused: $(cat cancelled.err)"
grep -q "too little for a passage ratio" cancelled.err || fail "message: $(cat cancelled.err)"
# Class edges beyond every drawn length: said, not a table of empty rows.
sed 's/^count = 48/count = 4/' small.toml > outside.toml
printf '\n[population.classes]\nlength = [1.0, 2.0]\n' >> outside.toml
"$fibreflow" population outside.toml -o outside -q 2> outside.err || fail "population with empty classes: $(cat outside.err)"
grep -q "no fibre fell within the length classes' edges" outside.err || fail "no warning: $(cat outside.err)"
grep -q "no fibre fell within the length classes" outside/summary.json || fail "the summary has no warning"
# check refuses it as population does (it used to pass it).
"$fibreflow" check downstream.toml > /dev/null 2> check.err
[ $? = 2 ] || fail "check passed a population that population refuses"
grep -q "must start upstream of the slot" check.err || fail "check's message: $(cat check.err)"
echo "(6) a population with no decided fibre exits 3 without P; a feed downstream of the slot refused"
echo "population.sh: all checks passed"
