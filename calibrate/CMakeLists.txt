# Calibration loops: NLopt (global and derivative-free) and Ceres (least
# squares). Their sources arrive with the calibration issue; the target
# already carries both libraries so every consumer links them one way.
add_library(demcal_calibrate INTERFACE)
target_include_directories(demcal_calibrate INTERFACE ${CMAKE_SOURCE_DIR})
target_link_libraries(demcal_calibrate INTERFACE demcal_kernel demcal_objectives
                      NLopt::nlopt Ceres::ceres Eigen3::Eigen)
