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
malloc_mb=1024
rss_mb=2048
# libtorch 1.13's unpickler reserves and fills a string of the length a record declares before
# it finds the record shorter, so a damaged 15 KiB checkpoint can take up to 4 GiB and seconds
# before its load fails (in the server, --job-memory bounds it and the job fails cleanly).
# Allowed here, so the fuzzer goes past it.
# Its zip reader also leaks on a damaged archive: those leaks are suppressed (not reorient's).
if [ "$target" = checkpoint ]; then
  malloc_mb=8192 rss_mb=6144
  export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$here/lsan_libtorch.supp:print_suppressions=0}
fi
limits=(-rss_limit_mb=$rss_mb -malloc_limit_mb=$malloc_mb -timeout=10)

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
