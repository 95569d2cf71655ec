// What a calibration does: the parameter space (start values, bounds,
// scales), the stages in order with the parameters each frees and its
// optimiser, and the DEM test settings. Defaults follow the seed study's
// method; a TOML file (docs/calibration.md, read by
// runs/files/calibration_file.h) overrides any of it.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "calibrate/calibration/scale_bridge.h"
#include "calibrate/optimizer.h"
#include "calibrate/parameter_space.h"
#include "objectives/curve_objective.h"
#include "objectives/lab_data.h"

namespace demcal {

// geogrid: tensile target; clay: plain-soil curves (the built-in stages
// clay and cohesion); interface: reinforced
// curves; validation: all curves, nothing free, plus the robustness reruns;
// fullscale: the calibrated parameters at full scale (not in the default);
// bridge: the parameters carried from the cheap scale to target_scale
// (scale_bridge.h; not in the default).
enum class StageKind { kGeogrid, kClay, kInterface, kValidation, kFullScale, kBridge };
// The stage kinds, which are also the names of the built-in stages of each.
inline constexpr const char* kStageKinds =
    "geogrid, clay, interface, validation, fullscale, bridge";

struct StageConfig {
  std::string name;
  StageKind kind = StageKind::kClay;
  std::vector<std::string> free;  // parameter names freed in this stage
  // Confining pressures of the stage's tests; empty = all recorded ones.
  std::vector<double> sigma3_kpa;
  OptimizerOptions optimizer;
  // Packings this stage's curves are averaged over; empty = the
  // calibration's packing_seeds. A stage that fits few tests can afford
  // more packings, so its parameters follow the packings' mean instead of
  // one packing's luck.
  std::vector<uint64_t> packing_seeds;
  // kBridge only: the bridge's settings. An empty `free` there means every
  // parameter the clay, cohesion and interface stages free (the grid-soil
  // friction only when reinforced tests are recorded).
  ScaleBridgeOptions bridge;
};

struct CalibrationConfig {
  // DEM tests.
  double scale = 3.0;  // particle-size scale of every calibration run
  double strain = 0.15;
  double inertial_number = 8e-4;
  // Packings of every evaluation (common random numbers): a test's curve is
  // the mean over these seeds, the same seeds for the whole calibration.
  std::vector<uint64_t> packing_seeds = {1};
  int threads_per_run = 1;
  // Evaluations 1e-9 away from each stage's best point that measure the
  // objective's noise floor (reported; 0 = none).
  int noise_probes = 2;
  // Validation: reruns on other packing seeds (peak spread).
  std::vector<uint64_t> robustness_seeds = {2, 3, 4};
  // Confining pressures rerun there (all layer counts); empty = every test.
  // Every test by default: the reruns then also give the fit of the curves
  // averaged over packings (CalibrationSummary::packing_mean), which one
  // packing's fit overstates (session 7: ordered peaks on the 4-packing
  // mean, not on the calibration packing alone).
  std::vector<double> robustness_sigma3_kpa = {};
  // Full-scale check.
  double full_scale = 1.0;
  std::vector<int> full_scale_layers = {0, 3};
  double full_scale_sigma3_kpa = 100;
  // The full-scale runs start their platens from rest over this much axial
  // strain: at scale 1 an abrupt start sends a stress wave through the
  // specimen (docs/performance.md, "Start-up of the loading").
  double full_scale_loading_ramp = 0.002;
  // The bridge stage: the scale its parameters are for (finer than
  // `scale`), the loading rate there (0 = inertial_number), and the packing
  // seed of its replicate runs (the noise sample; packing_seeds[0] is the
  // path's). Target runs start from rest over full_scale_loading_ramp.
  double target_scale = 1.0;
  double target_inertial_number = 0;
  uint64_t target_replicate_seed = 2;
  // Each target evaluation the mean of k packings (empty: k = 1, the path
  // packing_seeds[0] and the replicate target_replicate_seed): the model's
  // share of the noise floor falls by sqrt(k) for k times the runs. Both
  // lists of the same length, no seed in both.
  std::vector<uint64_t> target_packing_seeds, target_replicate_seeds;
  std::vector<uint64_t> TargetPathSeeds() const;
  std::vector<uint64_t> TargetReplicateSeeds() const;
  // Stages run by default, in order, and the settings of every stage.
  std::vector<std::string> stages = {"geogrid", "clay", "cohesion", "interface", "validation"};
  std::map<std::string, StageConfig> stage;
  ParameterSpace space = DefaultParameterSpace();
  ObjectiveOptions objective;
  std::string source = "(defaults)";
  // Drainage of the model's tests: "drained" (the default), "undrained", or
  // "from_lab" (the recordings' '# drainage:' line). Undrained switches on
  // undrained_pore_pressure and frees its K_w/n in the clay stage
  // (ResolveDrainage): a compacted, partly saturated clay's pore-fluid
  // stiffness is not known beforehand. The default stays drained although
  // the seed tests are CU: measured on the seed data, the undrained
  // calibration fitted the plain curves better but the reinforced ones worse
  // (validation objective 1.88 against 1.25) and took 21 instead of 13 min
  // (docs/calibration.md).
  std::string drainage = "drained";

  bool IsValid(std::string* error) const;
  // Canonical text of everything that changes a result (not the stage list):
  // it keys the journal, so a journal of another configuration is refused.
  // Without budgets: not the bridge's max_target_evaluations, which only
  // says where a deterministic path stops, so a bridge that spent its
  // budget resumes with a larger one (the journal's identity since session
  // 31; Describe() is the one journals carried before).
  std::string Describe(bool with_budgets = true) const;
};

// The cohesion stage's parameter and its default search range (linear,
// from the neutral 0).
inline constexpr const char* kSuctionParameter = "effect.suction_cohesion.suction";
inline constexpr double kSuctionUpper = 1e5;

CalibrationConfig DefaultCalibrationConfig();

// The parameter an undrained calibration frees, its start and search range
// (log scale) when the config does not set them.
inline constexpr const char* kPoreFluidParameter =
    "effect.undrained_pore_pressure.fluid_modulus_over_porosity";
inline constexpr double kPoreFluidStart = 1e6, kPoreFluidLower = 1e5, kPoreFluidUpper = 3e7;
// For undrained tests: switches the pore-pressure effect on at its start
// value (unless the config set it) and frees it in the clay stage (unless the
// stage already lists it). Drained tests: the config unchanged.
CalibrationConfig ResolveDrainage(const CalibrationConfig& config, const LabData& lab);
// The kind of a built-in stage name (geogrid, clay, interface, validation,
// fullscale); throws for other names.
StageKind StageKindFromName(const std::string& name);
// Throws, naming the stages the config defines, when it has no stage 'name'.
void CheckStageName(const CalibrationConfig& config, const std::string& name);

}  // namespace demcal
