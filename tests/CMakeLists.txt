add_executable(demcal_tests
  test_main.cpp
  test_linear_contact.cpp
  test_parallel_bond.cpp
  test_neighbor_list.cpp
  test_servo_and_triaxial.cpp
  test_inputs.cpp
  test_triaxial_regression.cpp
  test_lab_data.cpp
  test_lab_import.cpp
  test_lab_analysis.cpp
  test_geogrid.cpp
  test_sensitivity.cpp
  test_campaign.cpp
  test_micro.cpp
  test_optimizer.cpp
  test_calibration.cpp
  test_diagnosis.cpp
  test_calibration_stages.cpp
  test_diagnosis_steps.cpp
  test_physics_version.cpp
  test_contact_law.cpp
  test_energy_balance.cpp
  test_scale_bridge.cpp
  test_profile_interval.cpp
  test_next_test.cpp
)
target_link_libraries(demcal_tests PRIVATE demcal_runs Catch2::Catch2)
# The runner tests start the real program (kill/resume, mpirun).
add_dependencies(demcal_tests demcal)
target_compile_definitions(demcal_tests PRIVATE DEMCAL_BINARY="$<TARGET_FILE:demcal>"
                                               DEMCAL_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
include(Catch)
# Labels: "slow" for the end-to-end runs tagged [slow] in Catch (seconds to
# minutes each), "fast" for the rest (ctest -L fast; the sanitizer gate).
# "-w NoTests": a ctest entry whose name Catch cannot match (a ';' in a
# test's name splits it in CMake's lists) fails instead of passing empty.
catch_discover_tests(demcal_tests TEST_SPEC "~[slow]" EXTRA_ARGS -w NoTests PROPERTIES LABELS fast)
catch_discover_tests(demcal_tests TEST_SPEC "[slow]" EXTRA_ARGS -w NoTests PROPERTIES LABELS slow)

# The Python module (python/): pytest on tests/test_python_module.py and the
# example notebook executed, both against the program built here.
if(DEFINED DEMCAL_PYTHON_DIR)
  set(demcal_python_env "PYTHONPATH=${DEMCAL_PYTHON_DIR}" "DEMCAL_BINARY=$<TARGET_FILE:demcal>"
                        "PYTHONDONTWRITEBYTECODE=1")
  add_test(NAME python_module
           COMMAND ${DEMCAL_PYTHON_EXE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_python_module.py)
  set_tests_properties(python_module PROPERTIES ENVIRONMENT "${demcal_python_env}" LABELS slow)
endif()
if(DEFINED DEMCAL_PYTHON_DIR)
  add_test(NAME python_example_notebook
           COMMAND ${DEMCAL_PYTHON_EXE} -m nbconvert --to notebook --execute
                   --ExecutePreprocessor.timeout=900
                   --output-dir ${CMAKE_CURRENT_BINARY_DIR}/examples
                   ${CMAKE_SOURCE_DIR}/docs/examples/quickstart.ipynb)
  set_tests_properties(python_example_notebook PROPERTIES ENVIRONMENT "${demcal_python_env}"
                       LABELS slow)
endif()
