#!/usr/bin/env bash
# Builds the libFuzzer harnesses (VIF_FUZZ=ON, clang, folder build-fuzz) and runs each on
# a copy of its seed corpus for a bounded time. Exits non-zero when a harness crashes,
# leaks, trips a sanitizer, times out on one input or runs out of memory; the input that
# did it is left in the artifact folder, named in the output, to be kept under
# tests/fuzz/regressions/<harness>/.
#   VIF_FUZZ_SECONDS     seconds per harness (default 8)
#   VIF_FUZZ_BUILD_DIR   build folder (default <root>/build-fuzz)
#   VIF_FUZZ_HARNESSES   which harnesses (default all)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${VIF_FUZZ_BUILD_DIR:-$root/build-fuzz}"
seconds="${VIF_FUZZ_SECONDS:-8}"
harnesses=(${VIF_FUZZ_HARNESSES:-imu_csv feature_csv groundtruth_csv trajectory sensor_yaml config replay})

cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DVIF_FUZZ=ON -DVIF_BUILD_TESTS=OFF \
      -DCMAKE_CXX_COMPILER=clang++
cmake --build "$build" -j2 --target "${harnesses[@]/#/fuzz_}"

export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
work="$build/fuzz-work"
failed=()
for h in "${harnesses[@]}"; do
  # The run works on a copy: what libFuzzer adds to the corpus stays out of the repository.
  rm -rf "$work/$h"
  mkdir -p "$work/$h/corpus" "$work/$h/artifacts"
  cp "$root/tests/fuzz/corpus/$h"/* "$work/$h/corpus/"
  echo "== fuzz_$h: ${seconds} s"
  if ! "$build/tests/fuzz/fuzz_$h" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
        -print_final_stats=1 -artifact_prefix="$work/$h/artifacts/" \
        "$work/$h/corpus" 2> "$work/$h/log"; then
    failed+=("$h")
    tail -n 60 "$work/$h/log"
    echo "fuzz_$h failed; inputs in $work/$h/artifacts/:"
    ls -l "$work/$h/artifacts/"
  fi
  grep -E '^stat::number_of_executed_units' "$work/$h/log" | sed "s/^/fuzz_$h /" || true
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzzing found crashes in: ${failed[*]}"
  exit 1
fi
echo "fuzzing: ${#harnesses[@]} harnesses ran ${seconds} s each without a finding"
