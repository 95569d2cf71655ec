# File I/O, campaigns and the command line. Only this folder reads files.
add_library(demcal_runs
  units.cpp
  params_file.cpp
  effect_spec.cpp
  h5_file.cpp
  packing_cache.cpp
  triaxial_output.cpp
  gnuplot_figure.cpp
  lab_files.cpp
  lab_analysis.cpp
  vtk_writer.cpp
  micro_study.cpp
  campaign/experiment_design.cpp
  campaign/sensitivity.cpp
  campaign/campaign_spec.cpp
  campaign/campaign_run.cpp
  campaign/append_journal.cpp
  campaign/campaign_journal.cpp
  campaign/run_pool.cpp
  campaign/campaign_runner.cpp
  campaign/campaign_results.cpp
  campaign/campaign_mpi.cpp
  calibration/calibration_config.cpp
  calibration/calibration_runs.cpp
  calibration/calibration_driver.cpp
  calibration/calibration_report.cpp
  calibration/synthetic_lab.cpp
  diagnosis/boundary_fingerprint.cpp
  diagnosis/diagnosis_driver.cpp
  diagnosis/diagnosis_report.cpp
  diagnosis/diagnosis_selftest.cpp
)
demcal_include_root(demcal_runs runs)
target_include_directories(demcal_runs PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(demcal_runs PUBLIC demcal_kernel demcal_objectives demcal_calibrate ${HDF5_C_LIBRARIES}
                      tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json fmt::fmt GSL::gsl)

find_package(MPI COMPONENTS C)
if(MPI_C_FOUND)
  target_compile_definitions(demcal_runs PUBLIC DEMCAL_WITH_MPI)
  target_link_libraries(demcal_runs PUBLIC MPI::MPI_C)
endif()

add_executable(demcal demcal_main.cpp)
target_link_libraries(demcal PRIVATE demcal_runs CLI11::CLI11)
set_target_properties(demcal PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
