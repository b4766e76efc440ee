#!/usr/bin/env bash
# Builds the libFuzzer targets (cmake --preset fuzz: clang, ASan + UBSan) and
# runs each one for a bounded time on a scratch copy of its seed corpus.
#
#   tools/run-fuzz.sh [SECONDS]        # default: $FUZZ_SECONDS, else 60 per target
#
# Environment:
#   FUZZ_SECONDS   seconds per target (the argument wins)
#   FUZZ_TARGETS   space-separated subset of: fuzz_case_file fuzz_flow_import
#                  fuzz_class_table fuzz_rest_shape
#   FUZZ_WORK      scratch folder (default: a fresh mktemp -d under /tmp); the
#                  grown corpora, logs and any reproducers are left there
#   FUZZ_JOBS      build parallelism (default: cmake's)
#   FUZZ_WORKERS   fuzzing processes per target (default: the machine's cores,
#                  at most 4); they share the target's scratch corpus
#
# Exits non-zero if any target crashes, hangs (-timeout=10), leaks, runs out
# of memory (-rss_limit_mb=2048), trips a sanitizer, or if a saved
# reproducer in fuzz/regressions/<target>/ still fails. The repository's
# corpus is only read, never written.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${1:-${FUZZ_SECONDS:-60}}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "run-fuzz: seconds must be a positive integer, got '$seconds'" >&2
  exit 2
fi
targets="${FUZZ_TARGETS:-fuzz_case_file fuzz_flow_import fuzz_class_table fuzz_rest_shape}"
work="${FUZZ_WORK:-$(mktemp -d /tmp/fibreflow-fuzz.XXXXXX)}"
mkdir -p "$work"

cd "$root"
echo "== configure + build (preset fuzz) =="
cmake --preset fuzz >"$work/configure.log" 2>&1 || { cat "$work/configure.log"; exit 2; }
build_args=(--build --preset fuzz)
[ -n "${FUZZ_JOBS:-}" ] && build_args+=(--parallel "$FUZZ_JOBS")
cmake "${build_args[@]}" >"$work/build.log" 2>&1 || { tail -n 60 "$work/build.log"; exit 2; }
bin="$root/build/fuzz/fuzz"

# ASan: leaks are findings; UBSan: stack traces, stop at the first report.
# The fuzzing loop runs without stack-use-after-return detection (its fake
# stacks cost 40 % of the executions), with a small quarantine, no malloc
# fill and no allocation stacks (recording one per malloc cost a fifth;
# a report still names the access) (fuzz/README.md#throughput); the saved
# regressions and every input the loop kept are then replayed once with all
# of them on (ASAN_FULL).
asan_common="detect_leaks=1:strict_string_checks=1:check_initialization_order=1"
export ASAN_OPTIONS="${ASAN_OPTIONS:-$asan_common:detect_stack_use_after_return=0:quarantine_size_mb=16:max_malloc_fill_size=0:malloc_context_size=0}"
asan_full="${ASAN_FULL:-$asan_common:detect_stack_use_after_return=1}"
workers="${FUZZ_WORKERS:-$(nproc 2>/dev/null || echo 1)}"
[ "$workers" -gt 4 ] && workers=4
[ "$workers" -lt 1 ] && workers=1
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1:report_error_type=1}"

corpus_of() {
  case "$1" in
    fuzz_case_file) echo case_file ;; fuzz_flow_import) echo flow_import ;;
    fuzz_class_table) echo class_table ;; fuzz_rest_shape) echo rest_shape ;;
  esac
}

failed=()
summary=()
for target in $targets; do
  exe="$bin/$target"
  name="$(corpus_of "$target")"
  if [ ! -x "$exe" ] || [ -z "$name" ]; then
    echo "run-fuzz: unknown or unbuilt target '$target'" >&2
    failed+=("$target (not built)")
    continue
  fi
  corpus="$work/corpus/$name"
  artifacts="$work/artifacts/$target"
  log="$work/$target.log"
  rm -rf "$corpus" "$artifacts"
  mkdir -p "$corpus" "$artifacts"
  cp -R "$root/fuzz/corpus/$name/." "$corpus/"
  seeds=$(find "$corpus" -type f | wc -l)
  dict=()
  [ "$target" = fuzz_case_file ] && dict=(-dict="$root/fuzz/toml.dict")

  # Saved reproducers of earlier findings must pass (run once each, no fuzzing).
  regressions="$root/fuzz/regressions/$target"
  if [ -d "$regressions" ] && [ -n "$(find "$regressions" -type f ! -name '*.md' ! -name '*.txt' | head -n 1)" ]; then
    echo "== $target: regressions in fuzz/regressions/$target =="
    while IFS= read -r case_path; do
      if ! ASAN_OPTIONS="$asan_full" "$exe" -timeout=10 -rss_limit_mb=2048 "$case_path" \
           >"$work/$target.regression.log" 2>&1; then
        echo "FAIL: $target regression ${case_path#"$root"/} still fails (log: $work/$target.regression.log)"
        grep -m5 -E "ERROR: |runtime error:|terminate called|what\(\)|#[0-9] " "$work/$target.regression.log" || true
        failed+=("$target (regression ${case_path#"$root"/})")
      fi
    done < <(find "$regressions" -type f ! -name '*.md' ! -name '*.txt' | sort)
  fi

  echo "== $target: ${seconds}s, $workers worker(s), on $seeds seeds (copy in $corpus) =="
  status=0
  jobs_dir="$work/$target.jobs"
  rm -rf "$jobs_dir"
  mkdir -p "$jobs_dir"
  # -jobs/-workers: independent processes on one shared corpus, each logging
  # to fuzz-<k>.log in the current folder; -reload picks up the others' finds.
  (cd "$jobs_dir" && "$exe" "$corpus" "${dict[@]}" -max_total_time="$seconds" -timeout=10 \
     -rss_limit_mb=2048 -artifact_prefix="$artifacts/" -print_final_stats=1 -print_pcs=0 \
     -jobs="$workers" -workers="$workers" -reload=1 >"$log" 2>&1) || status=$?
  cat "$jobs_dir"/fuzz-*.log >>"$log" 2>/dev/null || true
  if grep -qE "==ERROR|runtime error:|invariant broken|ERROR: libFuzzer" "$jobs_dir"/fuzz-*.log 2>/dev/null; then
    [ "$status" -eq 0 ] && status=1
  fi

  grown=$(find "$corpus" -type f | wc -l)
  sum_stat() { grep -h "^stat::$1:" "$jobs_dir"/fuzz-*.log 2>/dev/null | awk '{s += $2} END {printf "%d", s}'; }
  max_stat() { grep -h "^stat::$1:" "$jobs_dir"/fuzz-*.log 2>/dev/null | awk '$2 > m {m = $2} END {printf "%d", m}'; }
  execs=$(sum_stat number_of_executed_units)
  rate=$(( execs / seconds ))
  added=$(sum_stat new_units_added)
  rss=$(max_stat peak_rss_mb)
  cov=$(grep -hE "^#[0-9]+" "$jobs_dir"/fuzz-*.log 2>/dev/null | grep -oE "cov: [0-9]+ ft: [0-9]+" | sort -t' ' -k2n | tail -n 1 || true)
  line="$target: exit $status, ${execs:-?} execs in ${seconds}s ($rate/s, $workers workers), corpus $seeds -> $grown files (+${added:-?} new units), ${cov:-cov ?}, peak RSS ${rss:-?} MB"

  # Every input the loop kept, replayed once with the full ASan checks.
  if ! ASAN_OPTIONS="$asan_full" "$exe" "$corpus" -runs=0 -timeout=10 -rss_limit_mb=2048 \
       -artifact_prefix="$artifacts/" >"$work/$target.replay.log" 2>&1; then
    echo "FAIL: $target: the kept corpus fails under the full ASan checks (log: $work/$target.replay.log)"
    [ "$status" -eq 0 ] && status=1
  else
    line="$line, corpus replayed with stack-use-after-return"
  fi
  summary+=("$line")
  echo "$line"

  mapfile -t found < <(find "$artifacts" -type f \( -name 'crash-*' -o -name 'timeout-*' -o -name 'leak-*' \
                              -o -name 'oom-*' -o -name 'deadly-*' -o -name 'mismatch-*' \) | sort)
  if [ "$status" -ne 0 ] || [ "${#found[@]}" -gt 0 ]; then
    echo "FAIL: $target (libFuzzer exit $status; full log: $log)"
    grep -m12 -E "==ERROR|ERROR: libFuzzer|SUMMARY: |runtime error:|terminate called|what\(\): |invariant broken|ALARM|out-of-memory|detected memory leaks|^    #[0-9]+ " "$log" || true
    for artifact in "${found[@]}"; do
      echo "  reproducer: $artifact"
      echo "  reproduce:  $exe $artifact"
    done
    failed+=("$target")
  fi
done

echo
echo "== summary (scratch folder: $work) =="
printf '  %s\n' "${summary[@]}"
if [ "${#failed[@]}" -gt 0 ]; then
  echo "FAILED: ${failed[*]}"
  echo "Save a reproducer under fuzz/regressions/<target>/ once it is understood (fuzz/README.md)."
  exit 1
fi
echo "OK: no findings"
