#!/usr/bin/env bash
# Builds the .nprobe fuzz target with clang's libFuzzer (tests/fuzz) in build-fuzz/ and runs
# it from the seed corpus for FUZZ_SECONDS (default 60). A crash leaves its input in
# build-fuzz/crashes/ and fails this script: copy it to tests/fuzz/regressions/, fix, commit.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${FUZZ_SECONDS:-60}
cmake -S tests/fuzz -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build-fuzz
rm -rf build-fuzz/corpus build-fuzz/crashes
mkdir -p build-fuzz/corpus build-fuzz/crashes
build-fuzz/make_seeds build-fuzz/seeds
# -seed fixes libFuzzer's mutation sequence; the regressions join the corpus.
build-fuzz/fuzz_probe_file -seed=1 -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
  -artifact_prefix=build-fuzz/crashes/ -print_final_stats=1 \
  build-fuzz/corpus build-fuzz/seeds tests/fuzz/regressions 2>&1 | tail -n 25
