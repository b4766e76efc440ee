#!/usr/bin/env bash
# expect.sh STATUS PATTERN WORKDIR [--setup SHELL-COMMAND] -- COMMAND [ARGS...]
# Runs COMMAND in a fresh WORKDIR (after SHELL-COMMAND, if given, ran there);
# passes when it exits with STATUS and its combined output matches the
# extended regular expression PATTERN.
set -u
status=$1 pattern=$2 workdir=$3
shift 3
setup=""
if [ "$1" = "--setup" ]; then setup=$2; shift 2; fi
[ "$1" = "--" ] && shift
case "$workdir" in /*/cli-work/*) ;; *) echo "expect.sh: refusing work folder $workdir" >&2; exit 90 ;; esac
rm -rf "$workdir" && mkdir -p "$workdir" && cd "$workdir" || exit 90
if [ -n "$setup" ]; then sh -c "$setup" || exit 90; fi
output=$("$@" 2>&1)
actual=$?
printf '%s\n' "$output"
if [ "$actual" -ne "$status" ]; then
  echo "expect.sh: exit status $actual, expected $status" >&2
  exit 1
fi
if ! printf '%s\n' "$output" | grep -Eq -- "$pattern"; then
  echo "expect.sh: output does not match: $pattern" >&2
  exit 1
fi
exit 0
