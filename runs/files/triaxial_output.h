// Writes a triaxial run's results: curve.csv, summary.json, run.h5 (and
// reads run.h5 back).
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "kernel/triaxial_protocol.h"

namespace demcal {

void WriteCurveCsv(const std::string& path, const TriaxialResult& r);
// Porosity and coordination number of each measuring sphere against strain.
void WriteSpheresCsv(const std::string& path, const TriaxialResult& r);
nlohmann::json SummaryJson(const TriaxialResult& r);
void WriteRunH5(const std::string& path, const TriaxialResult& r, const std::string& params_toml);
// What WriteRunH5 wrote, read back: the curve (with the layers' tensions and
// the measuring spheres), the snapshots, the bond breaks and the peak; the
// run's other figures stay in the file's summary_json attribute. Doubles come
// back bit for bit. Throws std::runtime_error naming a missing dataset.
TriaxialResult ReadRunH5(const std::string& path);
// DIR/curve.png|svg (q and sigma3 against axial strain) and
// DIR/volumetric.png|svg (volumetric strain and coordination number).
void WriteTriaxialPlots(const std::string& dir, const TriaxialResult& r, const std::string& title);

}  // namespace demcal
