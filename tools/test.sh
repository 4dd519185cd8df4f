#!/usr/bin/env bash
# Builds nimbus and passes its tests, on a fresh Debian 12 machine as root:
#   1. installs what is missing (tools/setup-debian.sh, idempotent);
#   2. Release build in build/ and every test under ctest (unit tests, dependency smoke
#      tests, CLI tests, an outside find_package(nimbus) consumer);
#   3. the unit tests again, built with ASan and UBSan in build-asan/;
#   4. the runtime alone (build-runtime/): configured with NIMBUS_RUNTIME_ONLY and every heavy
#      package hidden from CMake, built from GLM and a compiler, its fuzz corpus replayed, its
#      kernel test run (natively, on the machine's own kernel copy, then under qemu-x86_64 as a
#      Haswell and a Nehalem, on its AVX2 and baseline copies), an outside consumer built against
#      its install, and its libraries checked for POSIX calls; then the same under ThreadSanitizer (build-runtime-tsan/), with
#      its scalar path (build-runtime-scalar/), with clang (build-runtime-clang/), without
#      exceptions or RTTI (build-runtime-noexcept/: -fno-exceptions -fno-rtti, and checked to
#      throw and catch nothing) and cross-compiled for aarch64 with its tests under qemu
#      (build-aarch64/);
#   5. libFuzzer for 60 s in all (tools/fuzz.sh, clang): the .nprobe loader (build-fuzz/), then
#      the scene, field, image and cloud-medium loaders (build-fuzz-libs/).
# Ends with ctest's summary line; exits non-zero on the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc)

bash tools/setup-debian.sh

echo "== Release build and tests (build/)"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$jobs"
ctest --test-dir build --output-on-failure -j "$jobs"

echo "== ASan/UBSan build and tests (build-asan/)"
# -O1 -g1, as the sanitizers' documentation advises: stack traces keep file and line, and the
# build takes half the time of RelWithDebInfo's -O2 -g.
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
      -DNIMBUS_SANITIZE=address,undefined -DNIMBUS_BUILD_BENCH=OFF >/dev/null
cmake --build build-asan -j "$jobs"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1 \
UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan --output-on-failure -j "$jobs"

echo "== The runtime alone: GLM and a compiler (build-runtime/)"
hidden=()
for pkg in OpenVDB embree VTK MPI glfw3 OpenGL OpenImageIO TBB assimp CLI11 nlohmann_json GTest benchmark Boost; do
  hidden+=("-DCMAKE_DISABLE_FIND_PACKAGE_${pkg}=ON")
done
cmake -S . -B build-runtime -G Ninja -DCMAKE_BUILD_TYPE=Release -DNIMBUS_RUNTIME_ONLY=ON --no-warn-unused-cli "${hidden[@]}" >/dev/null
cmake --build build-runtime -j "$jobs"
ctest --test-dir build-runtime --output-on-failure -j "$jobs"
bash tools/check_runtime_symbols.sh build-runtime
echo "== The batch kernel's AVX2 and baseline copies: its tests under qemu-x86_64 as a Haswell and a Nehalem"
# (qemu's TCG warns of every model feature it lacks, such as pcid: those lines are dropped.)
for cpu in Haswell:x86-64-v3 Nehalem:x86-64; do
  NIMBUS_EXPECT_KERNEL_ISA=${cpu#*:} qemu-x86_64 -cpu "${cpu%%:*}" build-runtime/bin/test_runtime_kernel --gtest_brief=1 \
    2> >(grep -v "TCG doesn't support requested feature" >&2)
done

echo "== The runtime alone under ThreadSanitizer (build-runtime-tsan/): hot reload while threads sample"
cmake -S . -B build-runtime-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DNIMBUS_RUNTIME_ONLY=ON -DNIMBUS_SANITIZE=thread \
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
      --no-warn-unused-cli "${hidden[@]}" >/dev/null
cmake --build build-runtime-tsan -j "$jobs"
TSAN_OPTIONS=halt_on_error=1 ctest --test-dir build-runtime-tsan --output-on-failure -j "$jobs"

echo "== The runtime alone with its scalar path for compilers without vector extensions (build-runtime-scalar/)"
cmake -S . -B build-runtime-scalar -G Ninja -DCMAKE_BUILD_TYPE=Release -DNIMBUS_RUNTIME_ONLY=ON -DCMAKE_CXX_FLAGS=-DNIMBUS_SCALAR_KERNEL \
      --no-warn-unused-cli "${hidden[@]}" >/dev/null
cmake --build build-runtime-scalar -j "$jobs"
ctest --test-dir build-runtime-scalar --output-on-failure -j "$jobs"

echo "== The runtime alone with clang (build-runtime-clang/)"
cmake -S . -B build-runtime-clang -G Ninja -DCMAKE_BUILD_TYPE=Release -DNIMBUS_RUNTIME_ONLY=ON \
      -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 --no-warn-unused-cli "${hidden[@]}" >/dev/null
cmake --build build-runtime-clang -j "$jobs"
ctest --test-dir build-runtime-clang --output-on-failure -j "$jobs"

echo "== The runtime alone without exceptions or RTTI, as engines build it (build-runtime-noexcept/)"
cmake -S . -B build-runtime-noexcept -G Ninja -DCMAKE_BUILD_TYPE=Release -DNIMBUS_RUNTIME_ONLY=ON \
      "-DCMAKE_CXX_FLAGS=-fno-exceptions -fno-rtti" --no-warn-unused-cli "${hidden[@]}" >/dev/null
cmake --build build-runtime-noexcept -j "$jobs"
ctest --test-dir build-runtime-noexcept --output-on-failure -j "$jobs"
bash tools/check_runtime_symbols.sh build-runtime-noexcept --no-exceptions

echo "== The runtime alone for aarch64, its tests under qemu (build-aarch64/)"
cmake -S . -B build-aarch64 -G Ninja -DCMAKE_BUILD_TYPE=Release -DNIMBUS_RUNTIME_ONLY=ON \
      -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/aarch64-linux-gnu.cmake --no-warn-unused-cli "${hidden[@]}" >/dev/null
cmake --build build-aarch64 -j "$jobs"
ctest --test-dir build-aarch64 --output-on-failure -j "$jobs"

echo "== libFuzzer: the .nprobe, scene, field, image, cloud-medium and .nprt loaders (build-fuzz*/, 60 s)"
FUZZ_SECONDS=60 bash tools/fuzz.sh
