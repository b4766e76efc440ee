#!/usr/bin/env bash
# Rewrites the examples' reference results, tests/data/examples/, from a build:
# after a deliberate change of the physics or numerics, or for a new example
# (its example_test line in tests/CMakeLists.txt first).
#   tools/update_example_references.sh [BUILD_DIR [CTEST_ARGS...]]
# BUILD_DIR defaults to build/release (configured with the release preset);
# CTEST_ARGS select some of the examples, e.g. -R 'examples\.slot\.'.
# It builds fibreflow, runs the ctest tests labelled "examples" with
# FIBREFLOW_UPDATE_REFERENCES=1, so that each writes its reference instead of
# comparing (tests/examples/run_example.py), and, when every example ran,
# removes the references no test wrote. Review `git diff tests/data/examples`
# and commit it with the change that caused it.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build/release}
shift || true
[ -f "$build/CTestTestfile.cmake" ] ||
  { echo "update_example_references: no build in $build (cmake --preset release)" >&2; exit 2; }
references=$here/tests/data/examples
cmake --build "$build" --target fibreflow
marker=$(mktemp)
trap 'rm -f "$marker"' EXIT
FIBREFLOW_UPDATE_REFERENCES=1 ctest --test-dir "$build" -L '^examples$' \
  -E '^examples\.compare_results$' -j2 --output-on-failure "$@"
if [ $# -eq 0 ]; then
  find "$references" -name '*.json' ! -newer "$marker" -print -delete |
    sed 's/^/update_example_references: removed (no test writes it): /'
fi
git -C "$here" status --short -- tests/data/examples
