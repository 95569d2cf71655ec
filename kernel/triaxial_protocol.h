// The triaxial test as the seed study ran it in PFC3D: seated packing ->
// parallel bonds -> isotropic consolidation to sigma3 (servo on all walls) ->
// strain-controlled axial loading with sigma3 held by the side-wall servo.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "contact_state.h"
#include "curve_point.h"
#include "dem_system.h"
#include "geogrid.h"
#include "measuring_sphere.h"
#include "physics_model.h"
#include "specimen.h"

namespace demcal {

// Shear-phase throughput of one thread with bonds on, measured at 3,000 and
// 26,000 particles (docs/performance.md): for estimates only.
inline constexpr double kNominalParticleStepsPerS = 3.4e6;

struct TriaxialOptions {
  double sigma3 = 100e3;       // confining stress [Pa]
  double axial_strain = 0.15;  // end of loading [-]
  double strain_rate = 0;      // [1/s]; 0 = from target_inertial_number
  // Rate-independence measured at scale 3 (docs/performance.md): curves at
  // I = 2.5e-4, 5e-4 and 8e-4 agree within 1% of the peak.
  double target_inertial_number = 8e-4;
  // The platens' speed rises linearly from rest over this much axial strain
  // (0 = full speed at once). An abrupt start sends a stress wave of about
  // rho c v through the specimen; at the study's scale (v ~3x that of scale 3)
  // it shows as a spike of ~90 kPa in the first 0.02% of strain at 200 kPa.
  double loading_ramp_strain = 0;
  double density = 2650;                  // particle density [kg/m^3]
  double bond_gap_ratio = 0.05;           // bond pairs with gap <= ratio * min R
  double consolidation_tolerance = 0.01;  // |sigma/sigma3 - 1|
  double consolidation_unbalanced = 0.01;
  uint64_t max_consolidation_steps = 400000;
  int record_points = 300;  // curve points over the loading stage
  std::vector<double> snapshot_strains = {0.15};
  // Geogrid reinforcement: layers at equal spacing (0 = plain soil).
  int layers = 0;
  GeogridOptions grid;
  double grid_density = 800;          // [kg/m^3]
  double grid_bond_gap_ratio = 0.05;  // bonds between touching rib particles
  // Stiff grid bonds would set a tiny time step; scale the grid's inertial
  // mass so the grid does not limit dt (quasi-static test).
  bool grid_mass_scaling = true;
  double seating_stress = 10e3;  // re-equilibration after inserting the grid [Pa]
  // Soil particles that overlap a rib are shrunk to clear it and regrown to
  // their radius over this many steps (0 = remove them, the pre-v4 rule,
  // which leaves the layers round the grid looser than the plain specimen).
  int grid_refill_steps = 3000;
  double grid_refill_min_fraction = 0.1;  // smaller fits are removed [-]
  // Soil friction while the soil is regrown and re-seated round the grid:
  // the packing's seating friction, so the soil round the grid is placed as
  // the plain packing was. With the clay's own (calibrated, often > 1)
  // friction the regrown particles arch and the layers round the grid stay
  // looser than the plain specimen (porosity 0.462 against 0.447 at scale 3,
  // 3 layers, mu 1.48). Negative = the model's own.
  double grid_placement_friction = PackingOptions{}.friction;
  // Measuring spheres sampled at every curve point (porosity, coordination).
  std::vector<MeasuringSphereSpec> measuring_spheres = DefaultMeasuringSpheres();
  // A test whose loading needs more particle-steps than this is refused
  // before it runs (0 = no limit): 1e11 is about 8 h on one thread at the
  // measured kNominalParticleStepsPerS; one over an hour is warned of.
  double max_particle_steps = 1e11;
  SystemOptions system;
  // max_speed <= 0: the walls may move as fast as the loading strain rate
  // times the specimen height, so consolidation takes no more strain-time
  // than loading does.
  ServoOptions servo{0.8, 0.0, 1};

  bool IsValid(std::string* error) const;
};

struct ParticleSnapshot {
  double axial_strain = 0;
  std::vector<uint32_t> tag;
  std::vector<double> x, y, z, radius, vx, vy, vz;
  std::vector<uint8_t> group;
  // Active contacts (touching or bonded).
  std::vector<uint32_t> tag_i, tag_j;
  std::vector<double> fn, fs;  // [N]
  std::vector<uint8_t> bonded;
};

struct StageSummary {
  std::string name;
  uint64_t steps = 0;
  double wall_time_s = 0;
};

struct TriaxialResult {
  std::vector<CurvePoint> curve;
  std::vector<ParticleSnapshot> snapshots;
  std::vector<BondBreak> breaks;
  std::vector<StageSummary> stages;
  double peak_deviator = 0;  // [Pa]
  double axial_strain_at_peak = 0;
  size_t particles = 0;
  double contacts_per_particle = 0;      // at the end
  double listed_pairs_per_particle = 0;  // neighbour-list candidates, at the end
  uint64_t neighbor_builds = 0;
  uint64_t steps = 0;  // all stages
  uint64_t loading_steps = 0;
  double timestep = 0;              // during loading [s]
  double wall_time_s = 0;           // consolidation + loading
  double particle_steps_per_s = 0;  // over consolidation + loading
  double max_inertial_number = 0;
  double strain_rate = 0;
  double loading_ramp_strain = 0;  // as run [-]
  size_t bonds_installed = 0;
  double specimen_height = 0, specimen_diameter = 0;  // after consolidation
  double specimen_z_bottom = 0;                       // bottom platen after consolidation [m]
  double porosity_consolidated = 0;
  int threads = 1;
  std::vector<std::string> warnings;
  // Geogrid.
  double sigma3 = 0;  // the test's confining stress target [Pa]
  int layers = 0;
  size_t soil_particles = 0, grid_particles = 0, soil_removed = 0;
  size_t soil_shrunk = 0;  // shrunk for the grid and regrown (grid refill)
  size_t grid_bonds = 0;
  double grid_mass_scale = 1;
  double peak_grid_tension = 0;  // [N/m]
  // Mean grid height per layer as a fraction of the platen distance, after
  // consolidation and at the end of loading.
  std::vector<double> grid_height_consolidated, grid_height_final;
  std::vector<double> grid_height_nominal;  // k / (layers + 1)
  // The loading stage's energy balance (options.system.track_energy only).
  EnergyBalance loading_energy;
};

// The particle data for a packing (soil group, given density).
ParticleData ParticlesFromPacking(const Packing& packing, double density);
// Soil of the packing with `layers` geogrid layers put in at equal spacing.
// Without start_radius_of_tag, soil particles that a grid particle would
// overlap are removed. With it, such a particle is kept if it clears the ribs
// at min_start_fraction of its radius or more: start_radius_of_tag[t] is then
// the radius it starts from (its packing radius for all others), and only
// those centred closer to a rib are removed. The rest of the packing is kept
// as it is. layer_of_tag[t] is the layer of particle t (-1 for soil). Grid
// particles follow the soil ones.
ParticleData ReinforcedParticles(const Packing& packing, double soil_density, int layers,
                                 const GeogridOptions& grid, double grid_density,
                                 std::vector<int8_t>* layer_of_tag, size_t* soil_removed,
                                 std::vector<double>* start_radius_of_tag = nullptr,
                                 double min_start_fraction = 0.1);
CylinderCell CellFromPacking(const Packing& packing);
// Strain rate that keeps the inertial number at `target` under sigma3.
double StrainRateForInertialNumber(double target, double mean_diameter, double density,
                                   double sigma3);

TriaxialResult RunTriaxial(const Packing& packing, const PhysicsModel& model,
                           const TriaxialOptions& options, const ProgressFn& progress = {});

}  // namespace demcal
