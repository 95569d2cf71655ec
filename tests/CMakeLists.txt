add_executable(demcal_tests test_main.cpp)
target_link_libraries(demcal_tests PRIVATE demcal_runs Catch2::Catch2)
include(Catch)
catch_discover_tests(demcal_tests)
