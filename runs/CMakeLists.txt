# The application around the libraries: the executor (run pool, journal,
# packing cache), campaigns and MPI, file formats, the jobs that join a
# library to the executor and the files, and the command line. Only this
# folder reads or writes files.
add_library(demcal_runs
  executor/append_journal.cpp
  executor/run_pool.cpp
  executor/rank_dispatch.cpp
  executor/packing_cache.cpp
  executor/triaxial_setup.cpp
  executor/dem_runner.cpp
  files/units.cpp
  files/params_file.cpp
  files/calibration_file.cpp
  files/effect_spec.cpp
  files/h5_file.cpp
  files/triaxial_output.cpp
  files/gnuplot_figure.cpp
  files/lab_files.cpp
  files/vtk_writer.cpp
  files/calibration_report.cpp
  files/diagnosis_report.cpp
  campaign/experiment_design.cpp
  campaign/sensitivity.cpp
  campaign/campaign_spec.cpp
  campaign/campaign_run.cpp
  campaign/campaign_journal.cpp
  campaign/campaign_runner.cpp
  campaign/campaign_results.cpp
  campaign/campaign_mpi.cpp
  jobs/lab_analysis.cpp
  jobs/micro_study.cpp
  jobs/calibration_job.cpp
  jobs/synthetic_lab.cpp
  jobs/diagnosis_job.cpp
  jobs/diagnosis_selftest.cpp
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

# The command line: one file per subcommand (cli/subcommand.h) and the
# parser that runs them (cli/command_line.h), a library so that the program
# and the Python module run the same commands.
add_library(demcal_cli
  cli/cli_args.cpp
  cli/cmd_analyze_lab.cpp
  cli/cmd_bench.cpp
  cli/cmd_calibrate.cpp
  cli/cmd_campaign.cpp
  cli/cmd_diagnose.cpp
  cli/cmd_diagnose_selftest.cpp
  cli/cmd_effects.cpp
  cli/cmd_make_seed_data.cpp
  cli/cmd_micro.cpp
  cli/cmd_synthetic_lab.cpp
  cli/cmd_tensile.cpp
  cli/cmd_triaxial.cpp
  cli/command_line.cpp
  cli/diagnosis_args.cpp
  cli/specimen_args.cpp
)
target_link_libraries(demcal_cli PUBLIC demcal_runs CLI11::CLI11)
add_executable(demcal cli/demcal_main.cpp)
target_link_libraries(demcal PRIVATE demcal_cli)
set_target_properties(demcal PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
