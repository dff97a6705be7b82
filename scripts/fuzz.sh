#!/usr/bin/env bash
# Builds the libFuzzer targets (the `fuzz` preset: clang, ASan + UBSan) and runs each for a bounded
# time, SECONDS (default 60) each. Fails on the first crash, leak, timeout (10 s on one input) or
# out-of-memory (2 GB); the input that caused it is kept in build/fuzz/findings/ and the log in
# build/fuzz/TARGET.log. Corpora grow in build/fuzz/corpus/TARGET/ from the seeds named below.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}

cmake --preset fuzz >/dev/null
cmake --build --preset fuzz

declare -A seeds=(
  [fuzz_scene]="scenes tests/data/bad"
  [fuzz_override]="fuzz/seeds/override"
  [fuzz_obj]="fuzz/seeds/obj tests/data/bad"
)
mkdir -p build/fuzz/findings
for target in fuzz_scene fuzz_override fuzz_obj; do
  corpus=build/fuzz/corpus/$target
  log=build/fuzz/$target.log
  mkdir -p "$corpus"
  echo "+ $target for ${seconds} s"
  # shellcheck disable=SC2086 # the seed folders are words
  if ! build/fuzz/fuzz/$target -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
         -artifact_prefix="build/fuzz/findings/$target-" "$corpus" ${seeds[$target]} >"$log" 2>&1; then
    tail -n 60 "$log"
    echo "fuzz.sh: $target failed; the input is in build/fuzz/findings/, the log in $log" >&2
    exit 1
  fi
  grep -E '^stat::number_of_executed_units|^#[0-9]+ *DONE' "$log" | tail -n 2
done
echo "fuzz.sh: every target ran ${seconds} s without a finding"
