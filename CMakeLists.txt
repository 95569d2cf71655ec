cmake_minimum_required(VERSION 3.20)
project(demcal VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
add_compile_options(-Wall -Wextra)
# Position-independent code so that the Python module (python/, a shared
# object) links the same libraries as the program; no semantic
# interposition keeps GCC inlining across a library's own functions as it
# does without -fPIC (same instructions in the time step).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
add_compile_options(-fno-semantic-interposition)
# CI's gates (runs/ci_gates.sh): a build whose warnings are errors, and one
# with AddressSanitizer and UndefinedBehaviorSanitizer.
option(DEMCAL_WERROR "treat compiler warnings as errors" OFF)
option(DEMCAL_SANITIZE "build with -fsanitize=address,undefined" OFF)
if(DEMCAL_WERROR)
  add_compile_options(-Werror)
endif()
if(DEMCAL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Recompiles through ccache when it is installed (runs/debian-packages.txt):
# CI builds a fresh clone twice (Release, sanitizers), and the cache in the
# user's home serves what an earlier clone compiled. Paths under the
# source tree are hashed relative to it, and the build folder is left out
# of the hash of a -g compile (the sanitizer build's; its debug info then
# names the first clone's folder), so another clone's folder hits.
option(DEMCAL_CCACHE "compile through ccache when it is installed" ON)
find_program(DEMCAL_CCACHE_PROGRAM ccache)
if(DEMCAL_CCACHE AND DEMCAL_CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER
      "${CMAKE_COMMAND};-E;env;CCACHE_BASEDIR=${CMAKE_SOURCE_DIR};CCACHE_NOHASHDIR=1;${DEMCAL_CCACHE_PROGRAM}")
  set(CMAKE_C_COMPILER_LAUNCHER "${CMAKE_CXX_COMPILER_LAUNCHER}")
endif()

# Every dependency is a Debian package (see runs/debian-packages.txt).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenMP REQUIRED)
find_package(NLopt REQUIRED)
find_package(Ceres REQUIRED)
find_package(SUNDIALS REQUIRED)
find_package(Catch2 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(fmt REQUIRED)
find_package(GSL REQUIRED)

# Each library's include root holds only a link to its own folder, so that
# `#include "runs/..."` resolves in a library only if it links demcal_runs:
# a wrong-way include (kernel/ including runs/) fails to build.
# kernel <- objectives (none) ; calibrate -> kernel, objectives ; runs -> all.
function(demcal_include_root target folder)
  set(root ${CMAKE_BINARY_DIR}/include_roots/${folder})
  file(MAKE_DIRECTORY ${root})
  file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${folder} ${root}/${folder} SYMBOLIC)
  target_include_directories(${target} PUBLIC ${root})
endfunction()

add_subdirectory(kernel)
add_subdirectory(objectives)
add_subdirectory(calibrate)
add_subdirectory(runs)
# `import demcal` (pybind11): optional at build time; runs/setup.sh installs it.
option(DEMCAL_PYTHON "build the Python module (needs pybind11-dev)" ON)
if(DEMCAL_PYTHON)
  add_subdirectory(python)
endif()

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
