# Lab data, curve metrics and continuum models. SUNDIALS (CVODE) serves the
# Duncan-Chang continuum model of the lab-data issue.
add_library(demcal_objectives curve_metrics.cpp)
target_include_directories(demcal_objectives PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(demcal_objectives PUBLIC SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared)
