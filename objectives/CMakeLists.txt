# Lab data, curve objectives, Duncan-Chang and Mohr-Coulomb analysis, and the
# CVODE continuum model. Text in, structs out: files are read by runs/.
set(SEED_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
file(READ ${SEED_DATA_DIR}/seed_lab_curves.csv SEED_LAB_CSV)
file(READ ${SEED_DATA_DIR}/seed_geogrid_tensile.csv SEED_TENSILE_CSV)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${SEED_DATA_DIR}/seed_lab_curves.csv ${SEED_DATA_DIR}/seed_geogrid_tensile.csv)
configure_file(seed_data_embedded.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/seed_data_embedded.cpp @ONLY)

add_library(demcal_objectives
  curve_metrics.cpp
  number_text.cpp
  csv_table.cpp
  lab_data.cpp
  lab_import.cpp
  hold_out.cpp
  seed_study.cpp
  duncan_chang.cpp
  duncan_chang_ode.cpp
  mohr_coulomb.cpp
  curve_objective.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/seed_data_embedded.cpp
)
demcal_include_root(demcal_objectives objectives)
target_link_libraries(demcal_objectives PUBLIC SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
                      PRIVATE fmt::fmt)
