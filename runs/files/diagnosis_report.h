// The diagnosis's results: DIR/diagnosis.json (located, ranking, verdict,
// rmse_before_kPa, rmse_after_kPa, bic_before, bic_after, ...), the
// residual map and ranking figures, overlays of recordings, old and new
// fits, and DIR/report.md that ties them together. `figures` = false
// writes JSON and Markdown only.
#pragma once
#include <string>

#include "objectives/lab_data.h"
#include "runs/jobs/diagnosis_job.h"

namespace demcal {

void WriteDiagnosisReport(const LabData& lab, const DiagnosisOptions& options,
                          const DiagnosisSummary& summary, const std::string& dir,
                          bool figures = true);

// The next-test advice a diagnosis.json holds (its verdict's pass), for
// `diagnose --follow`. Throws naming the file when it has none.
NextTestAdvice ReadNextTestAdvice(const std::string& path);

}  // namespace demcal
