// `demcal diagnose` as a job: the diagnosis (calibrate/diagnosis/diagnosis.h)
// with every DEM run going through the executor and a run journal in the
// output folder (so a killed diagnosis resumes with --resume, and the
// calibration's journal can serve its runs), and diagnosis.json, report.md
// and the figures written at the end (runs/files/diagnosis_report.h).
#pragma once
#include <string>
#include <vector>

#include "calibrate/diagnosis/diagnosis.h"

namespace demcal {

// The method's options and where and how to run it.
struct DiagnosisJobOptions : DiagnosisOptions {
  std::string out_dir = "results/diagnose";
  std::string cache_dir;
  int workers = 0;
  bool resume = false, quiet = false, report = true;
  bool retry_failed = false;  // with resume: rerun the journal's failed runs
  // Other run journals whose finished runs are served instead of rerun (the
  // calibration's beside calibrated.toml: its validation and robustness
  // runs are this diagnosis's base and noise-seed runs).
  std::vector<std::string> reuse_journals;
  std::string data_identity;  // lab + params text: part of the journal hash
};

DiagnosisSummary RunDiagnosis(const LabData& lab, const ModelParameters& params,
                              const DiagnosisJobOptions& options);

}  // namespace demcal
