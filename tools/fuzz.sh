#!/usr/bin/env bash
# Builds nimbus's fuzz targets with clang's libFuzzer and runs them from their seed corpora,
# sharing FUZZ_SECONDS (default 60): the .nprobe loader and runtime sampler (half the time;
# build-fuzz/, from GLM and the sources alone), then the scene JSON, fields, image,
# cloud-medium and PRT targets (the other half, a tenth each; build-fuzz-libs/, the
# libraries built with clang, ASan, UBSan and fuzzer instrumentation). A crash leaves its
# input in build-fuzz*/crashes/ and fails this script: copy it to tests/fuzz/regressions/
# (regressions/<target>/ for the library targets), fix, commit.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${FUZZ_SECONDS:-60}
cmake -S tests/fuzz -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build-fuzz
rm -rf build-fuzz/corpus build-fuzz/crashes
mkdir -p build-fuzz/corpus build-fuzz/crashes
build-fuzz/make_seeds build-fuzz/seeds
# -seed fixes libFuzzer's mutation sequence; the regressions join the corpus.
build-fuzz/fuzz_probe_file -seed=1 -max_total_time="$((seconds / 2))" -timeout=10 -rss_limit_mb=2048 \
  -artifact_prefix=build-fuzz/crashes/ -print_final_stats=1 \
  build-fuzz/corpus build-fuzz/seeds tests/fuzz/regressions 2>&1 | tail -n 25

# The library targets: only they and the seed writer are built.
# NIMBUS_KERNEL_COPIES=0: the runtime's batch kernel in its baseline copy alone, as in build-fuzz.
flags="-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=undefined -fno-omit-frame-pointer -DNIMBUS_KERNEL_COPIES=0"
cmake -S . -B build-fuzz-libs -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS="$flags" -DNIMBUS_LIBFUZZER=ON -DNIMBUS_BUILD_BENCH=OFF -DNIMBUS_BUILD_TOOLS=OFF \
  -DNIMBUS_WITH_VTK=OFF -DNIMBUS_WITH_GLFW=OFF --no-warn-unused-cli >/dev/null
cmake --build build-fuzz-libs --target make_fuzz_seeds fuzz_scene fuzz_fields fuzz_image fuzz_medium fuzz_prt
rm -rf build-fuzz-libs/seeds build-fuzz-libs/crashes
mkdir -p build-fuzz-libs/crashes
ASAN_OPTIONS=detect_leaks=0 build-fuzz-libs/bin/make_fuzz_seeds build-fuzz-libs/seeds
each=$(( (seconds - seconds / 2) / 5 ))
for t in scene fields image medium prt; do
  echo "== fuzz_$t, ${each} s"
  mkdir -p "build-fuzz-libs/corpus/$t"
  # Leaks are off: OpenImageIO, OpenVDB and Assimp keep process-lifetime caches.
  ASAN_OPTIONS=detect_leaks=0 "build-fuzz-libs/bin/fuzz_$t" -seed=1 -max_total_time="$each" -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="build-fuzz-libs/crashes/$t-" -print_final_stats=1 \
    "build-fuzz-libs/corpus/$t" "build-fuzz-libs/seeds/$t" "tests/fuzz/regressions/$t" 2>&1 | tail -n 12
done
