#!/usr/bin/env bash
# consumer.sh BUILD_DIR SOURCE_DIR WORK [SANITIZERS]
# Installs the build into WORK/prefix (cmake --install), then configures,
# builds and runs tests/install/consumer against the installed tree alone:
# find_package(fibreflow), fibreflow::fibreflow, a trajectory run from code.
# The installed command must run too. SANITIZERS: the build's -fsanitize
# list, which a consumer of a sanitized static library must link with.
set -euo pipefail
build=$1 source=$2 work=$3 sanitizers=${4:-}
case "$work" in /*/cli-work/*) ;; *) echo "consumer.sh: refusing work folder $work" >&2; exit 90 ;; esac
rm -rf "$work" && mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
for f in include/fibreflow/io/case_file.hpp include/fibreflow/version.hpp \
         lib/cmake/fibreflow/fibreflowConfig.cmake bin/fibreflow; do
  [ -e "$work/prefix/$f" ] || { echo "consumer.sh: not installed: $f" >&2; exit 1; }
done
"$work/prefix/bin/fibreflow" --version
flags=()
[ -n "$sanitizers" ] && flags=(-DCMAKE_CXX_FLAGS="-fsanitize=$sanitizers -fno-omit-frame-pointer")
# Only the prefix: nothing of the source or build tree is on the paths.
cmake -S "$source/tests/install/consumer" -B "$work/build" -DCMAKE_PREFIX_PATH="$work/prefix" \
      -DCMAKE_BUILD_TYPE=Release "${flags[@]}" > "$work/configure.log"
cmake --build "$work/build" > "$work/build.log" || { cat "$work/build.log"; exit 1; }
"$work/build/consumer" "$work/out"
grep -q '"status": "completed"' "$work/out/summary.json"
echo "consumer.sh: the installed package builds and runs a consumer"
