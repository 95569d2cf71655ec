#!/usr/bin/env bash
# CI's gates besides the test suite (.ci/run): the sources are clang-formatted,
# and a build with warnings as errors and AddressSanitizer +
# UndefinedBehaviorSanitizer passes the fast tests (ctest label "fast").
# Run from anywhere; builds in ./build-gates.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "gates: clang-format" >&2
mapfile -t sources < <(git ls-files '*.cpp' '*.h')
clang-format --dry-run --Werror "${sources[@]}"
echo "gates: -Werror + ASan/UBSan build" >&2
cmake -S . -B build-gates -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g" \
  -DDEMCAL_WERROR=ON -DDEMCAL_SANITIZE=ON >/dev/null
cmake --build build-gates -j"$(nproc)"
echo "gates: fast tests under the sanitizers" >&2
# Leaks are not checked: OpenMP's and Open MPI's runtimes keep allocations
# to the end of the process by design.
ASAN_OPTIONS=detect_leaks=0:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-gates -L fast --output-on-failure
