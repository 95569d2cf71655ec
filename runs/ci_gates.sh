#!/usr/bin/env bash
# CI's gates besides the test suite (.ci/run, which builds ./build with
# -Werror): the sources are clang-formatted, and a build with AddressSanitizer
# + UndefinedBehaviorSanitizer (./build-sanitize) passes the fast tests (ctest
# label "fast"), and the names docs/ARCHITECTURE.md gives exist in the code.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "gates: ARCHITECTURE.md names" >&2
bash runs/check_doc_names.sh
echo "gates: clang-format" >&2
mapfile -t sources < <(git ls-files '*.cpp' '*.h')
clang-format --dry-run --Werror "${sources[@]}"
# No -Werror here: GCC 12's -Wmaybe-uninitialized reports false positives in
# libstdc++'s <regex> (Catch2) once the sanitizers instrument it.
echo "gates: ASan + UBSan build, fast tests" >&2
cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g" -DDEMCAL_SANITIZE=ON -DDEMCAL_PYTHON=OFF >/dev/null
cmake --build build-sanitize -j"$(nproc)"
# Leaks are not checked: OpenMP's and Open MPI's runtimes keep allocations
# to the end of the process by design.
ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-sanitize -L fast --output-on-failure
