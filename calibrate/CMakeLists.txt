# Calibration loops: the parameter space and the optimisers (NLopt global and
# derivative-free, Ceres least squares). No file I/O: runs/ supplies the
# evaluator that runs the DEM tests.
add_library(demcal_calibrate
  parameter_space.cpp
  optimizer.cpp
  omitted_effect_score.cpp
)
demcal_include_root(demcal_calibrate calibrate)
target_link_libraries(demcal_calibrate PUBLIC demcal_kernel demcal_objectives
                      NLopt::nlopt Ceres::ceres Eigen3::Eigen GSL::gsl)
