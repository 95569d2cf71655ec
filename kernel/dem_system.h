// One DEM system: particles, their candidate pairs with history, the rigid
// cylinder cell, and the time-step loop. It knows no stages or files; the
// triaxial driver (triaxial_protocol.h) and the tests drive it through Step().
#pragma once
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "contact_state.h"
#include "energy_ledger.h"
#include "neighbor_list.h"
#include "particle_data.h"
#include "physics_model.h"
#include "servo_wall.h"

namespace demcal {

struct SystemOptions {
  double skin_ratio = 0.4;       // Verlet skin as a fraction of the min radius
  double timestep_safety = 0.8;  // dt = safety * min sqrt(m/k)
  double timestep = 0;           // fixed dt [s]; 0 = automatic
  int threads = 1;               // OpenMP threads
  int sort_every = 20;           // neighbour rebuilds between cell reorders
  double mass_scale = 1;         // density scaling of the inertial mass
  // A particle moving more than this fraction of its own radius in one
  // step means the integration is unstable.
  double blowup_step_ratio = 0.1;
  // Book the boundary work and every dissipation (energy()): a second
  // instantiation of the time step, 5-10% slower (measured), for checks.
  bool track_energy = false;
  // Step four pairs at once where no pair effect is on (pair_lanes.h): the
  // same bits as one at a time, faster; off only to check that.
  bool pair_lanes = true;

  bool IsValid(std::string* error) const;
};

// Raised when a run diverges; the message says what was seen and what to do.
class SimulationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ContactCounts {
  size_t touching = 0;           // pairs with overlap
  size_t bonded = 0;             // intact parallel bonds
  size_t active = 0;             // touching or bonded
  size_t soil_active = 0;        // active soil-soil pairs
  size_t sliding = 0;            // touching pairs at the Coulomb limit
  double mean_normal_force = 0;  // over touching pairs [N]
};

class DemSystem {
 public:
  DemSystem(ParticleData particles, const PhysicsModel& model, const CylinderCell& cell,
            const SystemOptions& options);

  // Advances one time step.
  void Step();
  void Run(uint64_t steps) {
    for (uint64_t s = 0; s < steps; ++s) Step();
  }

  // Installs parallel bonds on every candidate pair of groups (a, b) whose
  // gap is at most gap_ratio * min(R1, R2). Returns how many were added.
  size_t InstallBonds(double gap_ratio, Group a = Group::kSoil, Group b = Group::kSoil);
  // Replaces the physics (e.g. between stages) without touching history.
  void SetModel(const PhysicsModel& model);
  // Forces a neighbour rebuild and time-step update before the next step
  // (after the caller changed radii or positions).
  void RequestRebuild() { need_rebuild_ = true; }
  // The caller grew particle radii by at most dr since the last step (a
  // packing's growth, the soil regrown round a grid): counted with the
  // particles' displacement towards the next neighbour rebuild.
  void NoteRadiusGrowth(double dr) { grown_ += dr; }
  // Touching pairs (overlap > 0) the neighbour list does not hold: contacts
  // the pair loop would miss. A check for tests, O(N^2).
  size_t UnlistedContacts() const;
  // Performs a pending rebuild now (neighbour list, time step).
  void Refresh() {
    if (need_rebuild_) Rebuild();
  }

  ParticleData& particles() { return p_; }
  const ParticleData& particles() const { return p_; }
  CylinderCell& cell() { return cell_; }
  const CylinderCell& cell() const { return cell_; }
  const NeighborList& pairs() const { return nl_; }
  const PhysicsModel& model() const { return model_; }
  const SystemOptions& options() const { return opt_; }

  double timestep() const { return dt_; }
  double skin() const { return skin_; }  // Verlet skin [m]
  double critical_timestep() const { return dt_crit_; }
  // Critical time step of one group's particles alone (INFINITY if none).
  double critical_timestep(Group g) const { return dt_crit_group_[static_cast<int>(g)]; }
  // Multiplies the inertial mass and moment of inertia of a group (density
  // scaling, e.g. of stiff geogrid particles in a quasi-static test).
  void ScaleMass(Group g, double factor);
  uint64_t step_count() const { return step_; }
  double time() const { return time_; }
  uint64_t neighbor_builds() const { return nl_.builds(); }
  const std::vector<BondBreak>& bond_breaks() const { return breaks_; }
  size_t bonds_installed() const { return bonds_installed_; }

  ContactCounts CountContacts() const;
  // Mean |net force| on free particles over the mean contact force.
  double UnbalancedForceRatio() const;
  double KineticEnergy() const;
  // Elastic energy stored in contacts, bonds and wall contacts [J].
  double StrainEnergy() const;
  // Kinetic, strain and gap-potential energy now, term by term.
  StoredEnergy Stored() const;
  // Work done and energy dissipated since the system was built (zero
  // unless SystemOptions::track_energy).
  const EnergyLedger& energy() const { return energy_; }
  // Normal (compression positive) and shear force pair k applies now: its
  // springs, bond and the pair effects' forces at the current state [N].
  void PairForce(size_t k, double* fn, double* fs) const;

 private:
  void Rebuild();
  void SplitBlocksAmongThreads();  // thread_block_, from the rebuilt list
  void ComputeTimestep();
  template <bool kMoments, bool kEnergy>
  void ComputePairForces();
  void ComputePairForcesLanes();
  void LogBondBreaks(uint32_t count);  // the step's failed bonds, from break_pair_/mode_
  // The pair lanes are asked for and no pair effect is on.
  bool LanesApply() const {
    return opt_.pair_lanes && !model_.AnyPairEffect([](auto) { return true; });
  }
  template <bool kEnergy>
  void IntegrateParticles();
  template <bool kEnergy>
  void StepWith();

  struct PairForceOut {
    Vec3 f;   // on the first particle (the second gets -f)
    Vec3 tj;  // torque on the second particle
  };
  struct ChunkSums {
    double force[3] = {0, 0, 0};
    double stiffness[3] = {0, 0, 0};
    int contacts[3] = {0, 0, 0};
    double max_disp2 = 0;  // since the last rebuild
    // Largest (step / radius)^2 of a particle in this step, and that
    // particle's radius: the blow-up test is per particle.
    double max_step_ratio2 = 0, ratio_radius = 0;
    bool finite = true;
    EnergyLedger energy;  // with track_energy: damping, platens, prescribed particles
  };

  ParticleData p_;
  PhysicsModel model_;
  CylinderCell cell_;
  SystemOptions opt_;
  NeighborList nl_;
  std::vector<PairForceOut> pf_;
  std::vector<uint8_t> active_;
  std::vector<uint32_t> cross_start_, cross_pair_;  // pairs the gather visits
  std::vector<ChunkSums> chunks_;
  // Thread t sums the force blocks [thread_block_[t], thread_block_[t+1])
  // and integrates their particles; set at each rebuild.
  std::vector<size_t> thread_block_;
  std::vector<EnergyLedger> block_energy_;  // the pair loop's, per force block
  EnergyLedger energy_;
  std::vector<uint32_t> break_pair_;
  std::vector<uint8_t> break_mode_;
  std::vector<BondBreak> breaks_;
  std::vector<double> ktran_, krot_;            // scratch for the time step
  std::vector<double> inv_mass_, inv_inertia_;  // set at each rebuild
  std::vector<std::pair<uint32_t, uint8_t>> break_sort_;
  // The lanes' per-pair outputs for one force block, one buffer per thread
  // (sized at rebuilds to the largest block).
  std::vector<std::vector<double>> lane_out_;
  std::vector<std::vector<uint8_t>> lane_status_;
  mutable std::vector<ContactCounts> count_parts_;
  mutable std::vector<double> count_force_;
  double skin_ = 0, rmin_ = 0;
  double max_disp_ = 0, grown_ = 0;  // largest displacement, radius growth since the rebuild
  double dt_ = 0, dt_crit_ = 0, time_ = 0;
  double dt_crit_group_[kNumGroups] = {INFINITY, INFINITY};
  uint64_t step_ = 0;
  size_t bonds_installed_ = 0;
  bool need_rebuild_ = true;
  bool far_on_ = false;  // model_.ActsAtDistance(), set with the model
  bool lanes_ = false;   // the pair lanes apply: asked for, and no pair effect on
};

}  // namespace demcal
