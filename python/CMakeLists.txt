# `import demcal`: the package python/demcal/ and its C++ core (pybind11),
# assembled in build/python/demcal so that `PYTHONPATH=build/python` imports
# it. Built for Debian's interpreter, whose python3-numpy and python3-pandas
# runs/setup.sh installs (an interpreter earlier in PATH, such as a pyenv
# one, may lack them).
if(NOT DEFINED PYTHON_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(PYTHON_EXECUTABLE /usr/bin/python3)
endif()
find_package(pybind11 CONFIG)
if(NOT pybind11_FOUND)
  message(WARNING "pybind11 not found: no Python module (apt-get install pybind11-dev, or "
                  "-DDEMCAL_PYTHON=OFF)")
  return()
endif()
set(DEMCAL_PYTHON_DIR ${CMAKE_BINARY_DIR}/python PARENT_SCOPE)
set(DEMCAL_PYTHON_EXE ${PYTHON_EXECUTABLE} PARENT_SCOPE)
# NO_EXTRAS: no link-time optimisation (the libraries it links are built without).
pybind11_add_module(demcal_core NO_EXTRAS core_module.cpp)
set_target_properties(demcal_core PROPERTIES OUTPUT_NAME _core
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/demcal)
target_link_libraries(demcal_core PRIVATE demcal_cli)
target_compile_definitions(demcal_core PRIVATE DEMCAL_VERSION="${PROJECT_VERSION}")
# The pure-Python part, copied beside the core at every build.
file(GLOB demcal_py CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/demcal/*.py)
add_custom_target(demcal_python ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/python/demcal
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${demcal_py} ${CMAKE_BINARY_DIR}/python/demcal/
  DEPENDS ${demcal_py} demcal_core)
