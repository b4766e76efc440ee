#!/usr/bin/env bash
# upward_include.sh CXX LAYERS_ROOT WORK
# The layers are enforced by the build (src/CMakeLists.txt): compiled with a
# layer's include root, a header of its own or a lower layer is found and
# one of a higher layer is not. Checked for each layer against the next one
# up, and for flow against screen (the reach docs/architecture.md names).
set -euo pipefail
cxx=$1 root=$2 work=$3
case "$work" in /*/cli-work/*) ;; *) echo "upward_include.sh: refusing work folder $work" >&2; exit 90 ;; esac
rm -rf "$work" && mkdir -p "$work"
layers=(base geometry flow fibre integrate dynamics contact io screen driver)
header_of() { ls "$root/$1/public/fibreflow/$1/" | head -n 1; }
compiles() {  # compiles LAYER HEADER
  printf '#include "fibreflow/%s"\n' "$2" > "$work/probe.cpp"
  "$cxx" -std=c++20 -fsyntax-only -I"$root/$1/public" -I/usr/include/eigen3 "$work/probe.cpp" \
    > "$work/probe.log" 2>&1
}
for k in "${!layers[@]}"; do
  layer=${layers[$k]}
  own="$layer/$(header_of "$layer")"
  [ "$own" != "$layer/" ] || { echo "no header in $layer" >&2; exit 1; }
  [ -e "$root/$layer/public/fibreflow/$own" ] || { echo "$layer: own header $own not visible" >&2; exit 1; }
  next=$((k + 1))
  if [ "$next" -lt "${#layers[@]}" ]; then
    up=${layers[$next]}
    upper="$up/$(header_of "$up")"
    if compiles "$layer" "$upper"; then
      echo "upward_include.sh: layer $layer compiled an include of $upper" >&2
      exit 1
    fi
    grep -q "No such file" "$work/probe.log" || { cat "$work/probe.log"; exit 1; }
  fi
done
compiles base base/errors.hpp || { cat "$work/probe.log"; exit 1; }
if compiles flow screen/population.hpp; then
  echo "upward_include.sh: flow compiled an include of screen/population.hpp" >&2
  exit 1
fi
echo "upward_include.sh: each layer sees its own and lower layers' headers only"
