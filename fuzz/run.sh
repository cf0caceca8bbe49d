#!/usr/bin/env bash
# Usage: fuzz/run.sh FUZZER TARGET SECONDS
# Replays every input of fuzz/regressions/TARGET (the crashers found so far, each a test now),
# then fuzzes for SECONDS from fuzz/corpus/TARGET in a scratch copy (the committed corpus is not
# changed; pass REORIENT_FUZZ_KEEP=DIR to keep what it grows). A crash, hang (> 10 s on one
# input), leak, sanitizer report or an input needing more than 1 GiB fails the run; the input
# is saved next to the log and its path printed: add it to fuzz/regressions/TARGET with the fix.
set -euo pipefail
fuzzer=$1 target=$2 seconds=$3
here=$(cd "$(dirname "$0")" && pwd)
regressions=$here/regressions/$target
corpus=$here/corpus/$target
[ -x "$fuzzer" ] || { echo "fuzz/run.sh: no fuzzer $fuzzer (build it first)" >&2; exit 2; }
[ -d "$corpus" ] || { echo "fuzz/run.sh: no seed corpus $corpus" >&2; exit 2; }
work=${REORIENT_FUZZ_KEEP:-$(mktemp -d "${TMPDIR:-/tmp}/reorient_fuzz_${target}.XXXXXX")}
mkdir -p "$work/corpus" "$work/crashes"
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:allocator_may_return_null=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
limits=(-rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10)

shopt -s nullglob
replay=("$regressions"/*)
if [ ${#replay[@]} -gt 0 ]; then
  echo "fuzz $target: replaying ${#replay[@]} regression input(s)"
  "$fuzzer" "${limits[@]}" "${replay[@]}"
fi
cp "$corpus"/* "$work/corpus/"
echo "fuzz $target: ${seconds} s from $(ls "$corpus" | wc -l) seed(s), scratch $work"
if ! "$fuzzer" "${limits[@]}" -max_total_time="$seconds" -seed=1 -print_final_stats=1 \
     -artifact_prefix="$work/crashes/" "$work/corpus" > "$work/log.txt" 2>&1; then
  tail -n 60 "$work/log.txt"
  echo "fuzz $target: FAILED; input(s): $(ls "$work"/crashes/* 2>/dev/null | tr '\n' ' ')" >&2
  exit 1
fi
grep -E "^stat::number_of_executed_units|^Done" "$work/log.txt" || true
[ -n "${REORIENT_FUZZ_KEEP:-}" ] || rm -rf "$work"
echo "fuzz $target: ok"
