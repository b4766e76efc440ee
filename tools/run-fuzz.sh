#!/usr/bin/env bash
# Builds the libFuzzer targets (cmake --preset fuzz: clang, ASan + UBSan) and
# runs each one for a bounded time on a scratch copy of its seed corpus.
#
#   tools/run-fuzz.sh [SECONDS]        # default: $FUZZ_SECONDS, else 60 per target
#
# Environment:
#   FUZZ_SECONDS   seconds per target (the argument wins)
#   FUZZ_TARGETS   space-separated subset of: fuzz_case_file fuzz_flow_import
#   FUZZ_WORK      scratch folder (default: a fresh mktemp -d under /tmp); the
#                  grown corpora, logs and any reproducers are left there
#   FUZZ_JOBS      build parallelism (default: cmake's)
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
targets="${FUZZ_TARGETS:-fuzz_case_file fuzz_flow_import}"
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
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1:report_error_type=1}"

corpus_of() { case "$1" in fuzz_case_file) echo case_file ;; fuzz_flow_import) echo flow_import ;; esac; }
stat_of() { grep -m1 "^stat::$1:" "$2" 2>/dev/null | awk '{print $2}'; }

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
      if ! "$exe" -timeout=10 -rss_limit_mb=2048 "$case_path" >"$work/$target.regression.log" 2>&1; then
        echo "FAIL: $target regression ${case_path#"$root"/} still fails (log: $work/$target.regression.log)"
        grep -m5 -E "ERROR: |runtime error:|terminate called|what\(\)|#[0-9] " "$work/$target.regression.log" || true
        failed+=("$target (regression ${case_path#"$root"/})")
      fi
    done < <(find "$regressions" -type f ! -name '*.md' ! -name '*.txt' | sort)
  fi

  echo "== $target: ${seconds}s on $seeds seeds (copy in $corpus) =="
  status=0
  "$exe" "$corpus" "${dict[@]}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="$artifacts/" -print_final_stats=1 -print_pcs=0 >"$log" 2>&1 || status=$?

  grown=$(find "$corpus" -type f | wc -l)
  execs=$(stat_of number_of_executed_units "$log")
  rate=$(stat_of average_exec_per_sec "$log")
  added=$(stat_of new_units_added "$log")
  rss=$(stat_of peak_rss_mb "$log")
  cov=$(grep -E "^#[0-9]+" "$log" | tail -n 1 | grep -oE "cov: [0-9]+ ft: [0-9]+" || true)
  line="$target: exit $status, ${execs:-?} execs, ${rate:-?} exec/s, corpus $seeds -> $grown files (+${added:-?} new units), ${cov:-cov ?}, peak RSS ${rss:-?} MB"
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
