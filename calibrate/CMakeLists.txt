# The calibration and the diagnosis as library code: the parameter space,
# the optimisers (NLopt global and derivative-free, Ceres least squares),
# the calibration's stages and the diagnosis' steps. No file I/O and no DEM
# runs of its own: every model run goes through a ModelEvaluator
# (model_evaluator.h), which runs/ implements with its executor and journal.
add_library(demcal_calibrate
  parameter_space.cpp
  optimizer.cpp
  omitted_effect_score.cpp
  profile_interval.cpp
  model_parameters.cpp
  model_evaluator.cpp
  calibration/calibration_config.cpp
  calibration/calibration_stages.cpp
  calibration/scale_bridge.cpp
  diagnosis/boundary_fingerprint.cpp
  diagnosis/diagnosis_problem.cpp
  diagnosis/locate.cpp
  diagnosis/fingerprints.cpp
  diagnosis/model_step.cpp
  diagnosis/parameter_profile.cpp
  diagnosis/next_test.cpp
  diagnosis/diagnosis.cpp
)
demcal_include_root(demcal_calibrate calibrate)
target_link_libraries(demcal_calibrate PUBLIC demcal_kernel demcal_objectives
                      NLopt::nlopt Ceres::ceres Eigen3::Eigen GSL::gsl PRIVATE fmt::fmt)
