add_executable(demcal_tests
  test_main.cpp
  test_linear_contact.cpp
  test_parallel_bond.cpp
  test_neighbor_list.cpp
  test_servo_and_triaxial.cpp
  test_inputs.cpp
  test_triaxial_regression.cpp
  test_lab_data.cpp
  test_lab_analysis.cpp
  test_geogrid.cpp
  test_sensitivity.cpp
)
target_link_libraries(demcal_tests PRIVATE demcal_runs Catch2::Catch2)
include(Catch)
catch_discover_tests(demcal_tests)
