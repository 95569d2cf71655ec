#include "dem_system.h"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <sstream>

#include "contact_law.h"
#include "pair_lanes.h"
#include "stop_request.h"

namespace demcal {

namespace {
// Fixed chunking of particle loops: reductions are summed chunk by chunk in
// index order, so results do not depend on the number of threads.
constexpr size_t kChunk = 256;
// The pair loop's unit of work: a block of consecutive (Morton-sorted)
// particles whose forces one thread owns. A pair within a block adds to both
// particles at once; a pair reaching into a later block leaves the second
// particle's share for the gather. Fixed, so the order in which each
// particle's force is summed does not depend on the number of threads.
constexpr size_t kForceBlock = 512;
static_assert(kForceBlock % kChunk == 0, "a force block is whole integration chunks");
// A particle's integration (gather, walls, update) costs about as much as
// this many listed pairs in the pair loop: the weight that balances the
// threads' ranges of blocks (measured: docs/performance.md).
constexpr size_t kParticleWork = 2;

inline double Sign(double v) { return (v > 0) - (v < 0); }

// The force block's sums, shared by the scalar pair loop and the lanes' (the
// same order of additions in both: the bits do not depend on the path).
struct BlockForces {
  double *fx, *fy, *fz, *tx, *ty, *tz;
  static BlockForces Of(ParticleData& p) {
    return {p.fx.data(), p.fy.data(), p.fz.data(), p.tx.data(), p.ty.data(), p.tz.data()};
  }
  void Zero(size_t i0, size_t i1) const {
    for (size_t i = i0; i < i1; ++i) fx[i] = fy[i] = fz[i] = tx[i] = ty[i] = tz[i] = 0;
  }
  // A pair's share for its second particle j, inside the block.
  void AddToSecond(uint32_t j, Vec3 f, Vec3 tj) const {
    fx[j] -= f.x;
    fy[j] -= f.y;
    fz[j] -= f.z;
    tx[j] += tj.x;
    ty[j] += tj.y;
    tz[j] += tj.z;
  }
  // Row i's own sum, after the earlier rows' shares.
  void AddRow(size_t i, Vec3 f, Vec3 t) const {
    fx[i] += f.x;
    fy[i] += f.y;
    fz[i] += f.z;
    tx[i] += t.x;
    ty[i] += t.y;
    tz[i] += t.z;
  }
};

// PFC local non-viscous damping: F_d = F - alpha |F| sign(v), per component.
inline double Damped(double f, double v, double alpha) {
  return f - alpha * std::fabs(f) * Sign(v);
}
}  // namespace

bool SystemOptions::IsValid(std::string* error) const {
  std::ostringstream s;
  if (!(skin_ratio > 0 && skin_ratio <= 2))
    s << "skin_ratio = " << skin_ratio << " must be in (0, 2]";
  else if (!(timestep_safety > 0 && timestep_safety <= 1))
    s << "timestep_safety = " << timestep_safety << " must be in (0, 1]";
  else if (!(timestep >= 0))
    s << "timestep = " << timestep << " s must be >= 0 (0 = automatic)";
  else if (threads < 1)
    s << "threads = " << threads << " must be at least 1";
  else if (sort_every < 1)
    s << "sort_every = " << sort_every << " must be at least 1";
  else if (!(mass_scale > 0))
    s << "mass_scale = " << mass_scale << " must be positive";
  else if (!(blowup_step_ratio > 0))
    s << "blowup_step_ratio must be positive";
  if (s.str().empty()) return true;
  if (error) *error = s.str();
  return false;
}

DemSystem::DemSystem(ParticleData particles, const PhysicsModel& model, const CylinderCell& cell,
                     const SystemOptions& options)
    : p_(std::move(particles)), model_(model), cell_(cell), opt_(options) {
  std::string err;
  if (!opt_.IsValid(&err)) throw std::invalid_argument(err);
  if (p_.size() == 0) throw std::invalid_argument("the system has no particles");
  rmin_ = *std::min_element(p_.radius.begin(), p_.radius.end());
  far_on_ = model_.ActsAtDistance();
  lanes_ = LanesApply();
  if (!(rmin_ > 0)) throw std::invalid_argument("particle radii must be positive");
  skin_ = opt_.skin_ratio * rmin_;
  if (opt_.mass_scale != 1.0)
    for (size_t i = 0; i < p_.size(); ++i) {
      p_.mass[i] *= opt_.mass_scale;
      p_.inertia[i] *= opt_.mass_scale;
    }
  chunks_.resize((p_.size() + kChunk - 1) / kChunk);
  ktran_.resize(p_.size());
  krot_.resize(p_.size());
}

void DemSystem::SetModel(const PhysicsModel& model) {
  model_ = model;
  far_on_ = model_.ActsAtDistance();
  lanes_ = LanesApply();
  need_rebuild_ = true;  // stiffnesses may differ: recompute the time step
}

void DemSystem::Rebuild() {
  if (nl_.builds() % static_cast<uint64_t>(opt_.sort_every) == 0)
    nl_.SortParticlesByCell(p_, skin_);
  nl_.Build(p_, skin_, opt_.threads);
  const size_t np = nl_.pairs();
  if (pf_.size() < np) {
    // Grows only when the list outgrows every earlier one.
    pf_.resize(np + np / 4);
    active_.resize(np + np / 4);
    break_pair_.resize(np + np / 4);
    break_mode_.resize(np + np / 4);
  }
  // The integrator multiplies by these every step; masses change only
  // between rebuilds (ScaleMass asks for one) and sorting permutes them.
  inv_mass_.resize(p_.size());
  inv_inertia_.resize(p_.size());
  for (size_t i = 0; i < p_.size(); ++i) {
    inv_mass_[i] = 1.0 / p_.mass[i];
    inv_inertia_[i] = 1.0 / p_.inertia[i];
  }
  // Pairs whose first particle lies in an earlier block than the second:
  // the only ones the gather visits (the transposed list, filtered).
  const size_t n = p_.size();
  cross_start_.resize(n + 1);
  cross_pair_.clear();
  cross_start_[0] = 0;
  for (size_t j = 0; j < n; ++j) {
    const size_t block_start = j - j % kForceBlock;
    for (uint32_t t = nl_.trow_start[j]; t < nl_.trow_start[j + 1]; ++t) {
      const uint32_t k = nl_.tpair[t];
      if (nl_.row_of[k] < block_start) cross_pair_.push_back(k);
    }
    cross_start_[j + 1] = static_cast<uint32_t>(cross_pair_.size());
  }
  SplitBlocksAmongThreads();
  if (lanes_) {
    size_t most = 0;
    for (size_t i0 = 0; i0 < n; i0 += kForceBlock)
      most =
          std::max<size_t>(most, nl_.row_start[std::min(n, i0 + kForceBlock)] - nl_.row_start[i0]);
    lane_out_.resize(opt_.threads);
    lane_status_.resize(opt_.threads);
    for (int t = 0; t < opt_.threads; ++t) {
      if (lane_out_[t].size() < 9 * (most + 4)) lane_out_[t].resize(9 * (most + most / 4 + 4));
      if (lane_status_[t].size() < most) lane_status_[t].resize(most + most / 4);
    }
  }
  ComputeTimestep();
  need_rebuild_ = false;
  max_disp_ = 0;
  grown_ = 0;
}

void DemSystem::SplitBlocksAmongThreads() {
  // Each thread takes a contiguous run of force blocks, and the integration
  // the same particles, so a core integrates the forces it summed. The runs
  // are cut where the work (listed pairs plus the particles' integration)
  // reaches an equal share: even counts of blocks left one core waiting
  // (26 against 25 blocks at 26,000 particles, and dense rows unevenly
  // spread). Which thread sums a block does not change a bit.
  const size_t n = p_.size();
  const size_t nblocks = (n + kForceBlock - 1) / kForceBlock;
  const size_t threads = static_cast<size_t>(opt_.threads);
  auto work_before = [&](size_t b) {  // of blocks [0, b)
    const size_t i = std::min(n, b * kForceBlock);
    return static_cast<double>(nl_.row_start[i]) + static_cast<double>(kParticleWork * i);
  };
  const double total = work_before(nblocks);
  thread_block_.assign(threads + 1, nblocks);
  thread_block_[0] = 0;
  size_t b = 0;
  for (size_t t = 1; t < threads; ++t) {
    const double share = total * static_cast<double>(t) / static_cast<double>(threads);
    while (b < nblocks && work_before(b + 1) <= share) ++b;
    // The block that straddles the share goes to the side it mostly lies on.
    if (b < nblocks && share - work_before(b) > work_before(b + 1) - share) ++b;
    thread_block_[t] = b;
  }
}

size_t DemSystem::UnlistedContacts() const {
  const size_t n = p_.size();
  std::vector<uint32_t> listed(n, UINT32_MAX);  // stamp: listed[j] == i
  size_t missed = 0;
  for (size_t i = 0; i < n; ++i) {
    for (uint32_t k = nl_.row_start[i]; k < nl_.row_start[i + 1]; ++k) listed[nl_.col[k]] = i;
    for (uint32_t t = nl_.trow_start[i]; t < nl_.trow_start[i + 1]; ++t)
      listed[nl_.row_of[nl_.tpair[t]]] = i;
    for (size_t j = i + 1; j < n; ++j) {
      if (listed[j] == i) continue;
      const double dx = p_.x[j] - p_.x[i], dy = p_.y[j] - p_.y[i], dz = p_.z[j] - p_.z[i];
      const double rs = p_.radius[i] + p_.radius[j];
      missed += dx * dx + dy * dy + dz * dz < rs * rs;
    }
  }
  return missed;
}

void DemSystem::ComputeTimestep() {
  const size_t n = p_.size();
  // Floor: one contact with an equal sphere, so isolated particles still
  // bound dt when contacts form before the next rebuild.
  for (size_t i = 0; i < n; ++i) {
    const PairParams& pp = model_.pair[p_.group[i]][p_.group[i]];
    const double kself = LinearNormalStiffness(p_.radius[i], p_.radius[i], pp.modulus);
    ktran_[i] = kself;
    krot_[i] = kself * pp.inv_stiffness_ratio * p_.radius[i] * p_.radius[i];
  }
  const auto& nl = nl_;
  // Stiffness a pair adds to each of its particles (translation, rotation
  // excluding the R^2 arm factor, and bending), or zero when too far apart.
  auto pair_stiffness = [&](size_t k, double* kt, double* ksh, double* kbend) {
    const uint32_t i = nl.row_of[k], j = nl.col[k];
    const double ri = p_.radius[i], rj = p_.radius[j];
    const double dx = p_.x[j] - p_.x[i], dy = p_.y[j] - p_.y[i], dz = p_.z[j] - p_.z[i];
    const double gap = std::sqrt(dx * dx + dy * dy + dz * dz) - ri - rj;
    const bool bonded = nl.flags[k] & kBonded;
    if (gap > skin_ && !bonded) return false;
    const TimestepStiffness ts =
        PairStiffnessForTimestep(model_.pair[p_.group[i]][p_.group[j]], ri, rj, bonded);
    *kt = ts.normal;
    *ksh = ts.shear;
    *kbend = ts.bending;
    return true;
  };
  // Per particle over its row and its transposed pairs, in a fixed order.
#pragma omp parallel for schedule(static, 256) num_threads(opt_.threads)
  for (size_t i = 0; i < n; ++i) {
    const double r2 = p_.radius[i] * p_.radius[i];
    double kt, ksh, kbend;
    for (uint32_t k = nl.row_start[i]; k < nl.row_start[i + 1]; ++k)
      if (pair_stiffness(k, &kt, &ksh, &kbend)) {
        ktran_[i] += std::max(kt, ksh);
        krot_[i] += ksh * r2 + kbend;
      }
    for (uint32_t t = nl.trow_start[i]; t < nl.trow_start[i + 1]; ++t)
      if (pair_stiffness(nl.tpair[t], &kt, &ksh, &kbend)) {
        ktran_[i] += std::max(kt, ksh);
        krot_[i] += ksh * r2 + kbend;
      }
  }
  const double zb = cell_.bottom.position, zt = cell_.top.position, rw = cell_.side.position;
  for (size_t i = 0; i < n; ++i) {
    const double r = p_.radius[i];
    const double kw = WallNormalStiffness(r, model_.wall_modulus[p_.group[i]]);
    const double rxy = std::sqrt(p_.x[i] * p_.x[i] + p_.y[i] * p_.y[i]);
    int walls = 0;
    if (p_.z[i] - zb - r < skin_) ++walls;
    if (zt - p_.z[i] - r < skin_) ++walls;
    if (rw - rxy - r < skin_) ++walls;
    ktran_[i] += walls * kw;
    krot_[i] += walls * kw * model_.wall_inv_stiffness_ratio[p_.group[i]] * r * r;
  }
  double crit = INFINITY;
  for (double& c : dt_crit_group_) c = INFINITY;
  for (size_t i = 0; i < n; ++i) {
    const double ci =
        std::min(std::sqrt(p_.mass[i] / ktran_[i]), std::sqrt(p_.inertia[i] / krot_[i]));
    crit = std::min(crit, ci);
    dt_crit_group_[p_.group[i]] = std::min(dt_crit_group_[p_.group[i]], ci);
  }
  dt_crit_ = crit;
  if (opt_.timestep > 0) {
    if (opt_.timestep > dt_crit_) {
      std::ostringstream s;
      s << "the time step " << opt_.timestep << " s exceeds the critical time step " << dt_crit_
        << " s of this specimen (min sqrt(m/k) over particles) and would "
        << "be unstable; give a smaller --timestep, leave it automatic (0), or "
        << "scale the density with --mass-scale";
      throw SimulationError(s.str());
    }
    dt_ = opt_.timestep;
  } else {
    dt_ = opt_.timestep_safety * dt_crit_;
  }
}

template <bool kMoments, bool kEnergy>
void DemSystem::ComputePairForces() {
  const size_t n = p_.size();
  const double dt = dt_;
  const uint32_t* row_start = nl_.row_start.data();
  const uint32_t* col = nl_.col.data();
  ContactState* state = nl_.state.data();
  uint8_t* flags = nl_.flags.data();
  const double *X = p_.x.data(), *Y = p_.y.data(), *Z = p_.z.data();
  const double *VX = p_.vx.data(), *VY = p_.vy.data(), *VZ = p_.vz.data();
  const double *WX = p_.wx.data(), *WY = p_.wy.data(), *WZ = p_.wz.data();
  const double* R = p_.radius.data();
  const uint8_t* G = p_.group.data();
  const uint32_t* tag = p_.tag.data();
  const double* M = p_.mass.data();
  const bool far_on = far_on_;
  const BlockForces sums = BlockForces::Of(p_);
  PairForceOut* out = pf_.data();
  uint8_t* act = active_.data();
  std::atomic<uint32_t> nbreak{0};
  uint32_t* bpair = break_pair_.data();
  uint8_t* bmode = break_mode_.data();

  // Blocks are owned by one thread: a particle's force is the sum, in this
  // order, of the shares of its block's earlier rows, its own row (summed in
  // registers) and, in the gather, the pairs from earlier blocks.
  const size_t nblocks = (n + kForceBlock - 1) / kForceBlock;
  if constexpr (kEnergy) block_energy_.assign(nblocks, EnergyLedger{});
  EnergyLedger* block_energy = block_energy_.data();
  // Contiguous runs of blocks per thread (SplitBlocksAmongThreads), as the
  // integration's: each core sums and integrates the same particles
  // (interleaved blocks were 0.8x on two threads at 26,000 particles: the
  // forces and positions crossed between the cores' caches every step).
#pragma omp parallel num_threads(opt_.threads)
  for (int t = omp_get_thread_num(); t < opt_.threads; t += omp_get_num_threads())
    for (size_t b = thread_block_[t]; b < thread_block_[t + 1]; ++b) {
      const size_t i0 = b * kForceBlock, i1 = std::min(n, i0 + kForceBlock);
      EnergyLedger eb;
      sums.Zero(i0, i1);
      for (size_t i = i0; i < i1; ++i) {
        const double xi = X[i], yi = Y[i], zi = Z[i], ri = R[i];
        const Vec3 vi{VX[i], VY[i], VZ[i]}, wi{WX[i], WY[i], WZ[i]};
        Vec3 fsum, tsum;
        for (uint32_t k = row_start[i]; k < row_start[i + 1]; ++k) {
          const uint32_t j = col[k];
          const double rj = R[j];
          const Vec3 d{X[j] - xi, Y[j] - yi, Z[j] - zi};
          const double d2 = Dot(d, d);
          uint8_t fl = flags[k];
          const PairParams& pp = model_.pair[G[i]][G[j]];
          if (!PairInteracts(pp, far_on, fl, d2, ri, rj)) {
            if (fl & kTouching) {
              if constexpr (kEnergy)
                eb.history_dropped += ContactSpringEnergy(
                    pp, ri, rj, LinearNormalStiffness(ri, rj, pp.modulus), state[k]);
              state[k] = ContactState{};
              flags[k] = 0;
            }
            act[k] = 0;
            continue;
          }
          const PairGeometry g = MakePairGeometry(d, d2, ri, rj);
          const PairMotion mo =
              MakePairMotion(g, vi, wi, Vec3{VX[j], VY[j], VZ[j]}, Vec3{WX[j], WY[j], WZ[j]});
          const PairBodies bodies{ri, rj, M[i], M[j], tag[i], tag[j]};
          const PairStepResult r =
              StepPair<kMoments, kEnergy>(pp, g, mo, bodies, dt, far_on, state[k], fl, &eb);
          if (r.failure != BondFailure::kNone) {
            const uint32_t slot = nbreak.fetch_add(1, std::memory_order_relaxed);
            bpair[slot] = k;
            bmode[slot] = static_cast<uint8_t>(r.failure);
          }
          if (fl != flags[k]) flags[k] = fl;
          fsum += r.f;
          tsum += Cross(g.arm_i, r.f) + r.m;
          const Vec3 tj = Cross(g.arm_j, -r.f) - r.m;
          if (j < i1) {
            sums.AddToSecond(j, r.f, tj);
          } else {
            act[k] = 1;
            out[k].f = r.f;
            out[k].tj = tj;
          }
        }
        sums.AddRow(i, fsum, tsum);
      }
      if constexpr (kEnergy) block_energy[b] = eb;
    }

  LogBondBreaks(nbreak.load());
}

void DemSystem::LogBondBreaks(uint32_t nb) {
  if (nb > 0) {
    const double *X = p_.x.data(), *Y = p_.y.data(), *Z = p_.z.data();
    const uint8_t* G = p_.group.data();
    const uint32_t* col = nl_.col.data();
    // Log breaks in pair order, whatever order the threads found them in.
    std::vector<std::pair<uint32_t, uint8_t>>& found = break_sort_;
    found.resize(nb);
    for (uint32_t b = 0; b < nb; ++b) found[b] = {break_pair_[b], break_mode_[b]};
    std::sort(found.begin(), found.end());
    for (const auto& [k, mode] : found) {
      const uint32_t i = nl_.row_of[k], j = col[k];
      BondBreak br;
      br.step = step_;
      br.tag_i = p_.tag[i];
      br.tag_j = p_.tag[j];
      br.mode = static_cast<BondFailure>(mode);
      br.x = 0.5 * (X[i] + X[j]);
      br.y = 0.5 * (Y[i] + Y[j]);
      br.z = 0.5 * (Z[i] + Z[j]);
      br.group_i = G[i];
      br.group_j = G[j];
      breaks_.push_back(br);
    }
  }
}

// ComputePairForces<false, false> with the law stepped four pairs at a time
// (pair_lanes.h), then each particle's sums made in the scalar loop's order:
// its block's earlier rows, its own row, and (in the gather) earlier blocks.
void DemSystem::ComputePairForcesLanes() {
  const size_t n = p_.size();
  const uint32_t* row_start = nl_.row_start.data();
  const uint32_t* col = nl_.col.data();
  const BlockForces sums = BlockForces::Of(p_);
  PairForceOut* out = pf_.data();
  uint8_t* act = active_.data();
  std::atomic<uint32_t> nbreak{0};
  PairLanesJob job0;
  job0.row_of = nl_.row_of.data();
  job0.col = col;
  job0.x = p_.x.data();
  job0.y = p_.y.data();
  job0.z = p_.z.data();
  job0.vx = p_.vx.data();
  job0.vy = p_.vy.data();
  job0.vz = p_.vz.data();
  job0.wx = p_.wx.data();
  job0.wy = p_.wy.data();
  job0.wz = p_.wz.data();
  job0.radius = p_.radius.data();
  job0.group = p_.group.data();
  job0.pair = model_.pair;
  job0.dt = dt_;
  job0.state = nl_.state.data();
  job0.flags = nl_.flags.data();
// Blocks to threads as in ComputePairForces.
#pragma omp parallel num_threads(opt_.threads)
  for (int t = omp_get_thread_num(); t < opt_.threads; t += omp_get_num_threads())
    for (size_t b = thread_block_[t]; b < thread_block_[t + 1]; ++b) {
      const size_t i0 = b * kForceBlock, i1 = std::min(n, i0 + kForceBlock);
      const size_t k0 = row_start[i0], k1 = row_start[i1];
      PairLanesJob job = job0;
      job.out = lane_out_[t].data();
      job.status = lane_status_[t].data();
      StepPairLanes(job, k0, k1);
      sums.Zero(i0, i1);
      for (size_t i = i0; i < i1; ++i) {
        Vec3 fsum, tsum;
        for (uint32_t k = row_start[i]; k < row_start[i + 1]; ++k) {
          const uint8_t st = job.status[k - k0];
          if (!st) {
            act[k] = 0;
            continue;
          }
          if (st >> 1) {
            const uint32_t slot = nbreak.fetch_add(1, std::memory_order_relaxed);
            break_pair_[slot] = k;
            break_mode_[slot] = st >> 1;
          }
          const size_t q = k - k0;  // lane-major: 9 vectors of 4 per batch of 4 pairs
          const double* o = job.out + 36 * (q / 4) + q % 4;
          const Vec3 f{o[0], o[4], o[8]}, ti{o[12], o[16], o[20]}, tj{o[24], o[28], o[32]};
          fsum += f;
          tsum += ti;
          const uint32_t j = col[k];
          if (j < i1) {
            sums.AddToSecond(j, f, tj);
          } else {
            act[k] = 1;
            out[k].f = f;
            out[k].tj = tj;
          }
        }
        sums.AddRow(i, fsum, tsum);
      }
    }
  LogBondBreaks(nbreak.load());
}

template <bool kEnergy>
void DemSystem::IntegrateParticles() {
  const size_t n = p_.size();
  const size_t nchunks = chunks_.size();
  const double dt = dt_;
  const double alpha = model_.damping;
  const double zb = cell_.bottom.position, zt = cell_.top.position;
  const double rw = cell_.side.position;
  const double mu_p = model_.platen_friction;

  // The particles of each thread's force blocks (SplitBlocksAmongThreads).
  constexpr size_t kChunksPerBlock = kForceBlock / kChunk;
#pragma omp parallel num_threads(opt_.threads)
  for (int t = omp_get_thread_num(); t < opt_.threads; t += omp_get_num_threads())
    for (size_t c = kChunksPerBlock * thread_block_[t];
         c < std::min(nchunks, kChunksPerBlock * thread_block_[t + 1]); ++c) {
      ChunkSums cs;
      const size_t end = std::min(n, (c + 1) * kChunk);
      for (size_t i = c * kChunk; i < end; ++i) {
        // The pair loop left its block's sums in f/t; add the earlier blocks'.
        Vec3 F{p_.fx[i], p_.fy[i], p_.fz[i]}, T{p_.tx[i], p_.ty[i], p_.tz[i]};
        for (uint32_t t = cross_start_[i]; t < cross_start_[i + 1]; ++t) {
          const uint32_t k = cross_pair_[t];
          if (active_[k]) {
            F -= pf_[k].f;
            T += pf_[k].tj;
          }
        }
        // Walls.
        const double r = p_.radius[i];
        const uint8_t g = p_.group[i];
        const double kw = WallNormalStiffness(r, model_.wall_modulus[g]);
        const Vec3 w{p_.wx[i], p_.wy[i], p_.wz[i]};
        const Vec3 v{p_.vx[i], p_.vy[i], p_.vz[i]};
        // Platens: index 0 bottom (normal +z into the specimen), 1 top (-z).
        for (int side = 0; side < 2; ++side) {
          const double gap = side == 0 ? p_.z[i] - zb - r : zt - p_.z[i] - r;
          Vec3& hist = side == 0 ? p_.shear_bottom[i] : p_.shear_top[i];
          if (gap >= 0) {
            if (mu_p > 0) {  // without friction it stays zero
              if constexpr (kEnergy)
                cs.energy.history_dropped +=
                    0.5 * Dot(hist, hist) / (kw * model_.wall_inv_stiffness_ratio[g]);
              hist = Vec3{};
            }
            continue;
          }
          const double ov = -gap;
          const double nz = side == 0 ? 1.0 : -1.0;  // wall normal into specimen
          const double fn = kw * ov;
          F.z += nz * fn;
          cs.force[side] += fn;
          cs.stiffness[side] += kw;
          ++cs.contacts[side];
          if (mu_p > 0) {
            const Vec3 arm{0, 0, -nz * (r - 0.5 * ov)};
            const Vec3 vc = v + Cross(w, arm);
            const Vec3 vrel{vc.x, vc.y, 0.0};  // platens move only along z
            const double ks = kw * model_.wall_inv_stiffness_ratio[g];
            bool sliding;
            double trial2 = 0;
            // Force on the particle opposes its slip relative to the platen.
            EvaluateLinearContact(ov, -dt * vrel, kw, ks, mu_p, hist, &sliding,
                                  kEnergy ? &trial2 : nullptr);
            if constexpr (kEnergy)
              if (sliding) cs.energy.platen_slip += (trial2 - Dot(hist, hist)) / (2 * ks);
            F += hist;
            T += Cross(arm, hist);
          }
        }
        // The side wall: the root only for the few particles that touch it.
        const double rxy2 = p_.x[i] * p_.x[i] + p_.y[i] * p_.y[i];
        const double reach = rw - r;
        if (reach <= 0 || rxy2 > reach * reach) {
          const double rxy = std::sqrt(rxy2);
          const double ov = r - (rw - rxy);
          if (ov > 0 && rxy > 0) {
            const double fn = kw * ov;
            F.x -= fn * p_.x[i] / rxy;
            F.y -= fn * p_.y[i] / rxy;
            cs.force[2] += fn;
            cs.stiffness[2] += kw;
            ++cs.contacts[2];
          }
        }
        p_.fx[i] = F.x;
        p_.fy[i] = F.y;
        p_.fz[i] = F.z;
        p_.tx[i] = T.x;
        p_.ty[i] = T.y;
        p_.tz[i] = T.z;
        if (!p_.fixed[i]) {
          const double im = dt * inv_mass_[i], ii = dt * inv_inertia_[i];
          if constexpr (kEnergy) {
            // Leapfrog: the kinetic energy between half steps changes by
            // F_damped . (v_old + v_new)/2 dt exactly, so the damping removed
            // (F - F_damped) . (v_old + v_new)/2 dt.
            auto damp = [&](double f, double& v, double inv) {
              const double fd = Damped(f, v, alpha);
              const double v_new = v + fd * inv;
              cs.energy.local_damping += (f - fd) * 0.5 * (v + v_new) * dt;
              v = v_new;
            };
            damp(F.x, p_.vx[i], im);
            damp(F.y, p_.vy[i], im);
            damp(F.z, p_.vz[i], im);
            damp(T.x, p_.wx[i], ii);
            damp(T.y, p_.wy[i], ii);
            damp(T.z, p_.wz[i], ii);
          } else {
            p_.vx[i] += Damped(F.x, p_.vx[i], alpha) * im;
            p_.vy[i] += Damped(F.y, p_.vy[i], alpha) * im;
            p_.vz[i] += Damped(F.z, p_.vz[i], alpha) * im;
            p_.wx[i] += Damped(T.x, p_.wx[i], alpha) * ii;
            p_.wy[i] += Damped(T.y, p_.wy[i], alpha) * ii;
            p_.wz[i] += Damped(T.z, p_.wz[i], alpha) * ii;
          }
        } else if constexpr (kEnergy) {
          // A particle of prescribed velocity works on the specimen against
          // the forces on it.
          cs.energy.boundary_work -= (F.x * p_.vx[i] + F.y * p_.vy[i] + F.z * p_.vz[i] +
                                      T.x * p_.wx[i] + T.y * p_.wy[i] + T.z * p_.wz[i]) *
                                     dt;
        }
        const double sx = p_.vx[i] * dt, sy = p_.vy[i] * dt, sz = p_.vz[i] * dt;
        p_.x[i] += sx;
        p_.y[i] += sy;
        p_.z[i] += sz;
        const double s2 = sx * sx + sy * sy + sz * sz;
        if (!(s2 < INFINITY)) cs.finite = false;
        if (s2 > cs.max_step_ratio2 * r * r) {
          cs.max_step_ratio2 = s2 / (r * r);
          cs.ratio_radius = r;
        }
        const double ex = p_.x[i] - p_.x0[i], ey = p_.y[i] - p_.y0[i], ez = p_.z[i] - p_.z0[i];
        cs.max_disp2 = std::max(cs.max_disp2, ex * ex + ey * ey + ez * ez);
      }
      chunks_[c] = cs;
    }
}

void DemSystem::Step() {
  if (opt_.track_energy)
    StepWith<true>();
  else
    StepWith<false>();
}

template <bool kEnergy>
void DemSystem::StepWith() {
  // A pair unlisted at the last rebuild had a gap of at least the skin; it
  // closes by at most twice (largest displacement + largest radius growth)
  // since, so the list holds every contact while that sum is below skin/2.
  if (need_rebuild_ || max_disp_ + grown_ > 0.5 * skin_) Rebuild();
  if (model_.HasContactMoments())
    ComputePairForces<true, kEnergy>();
  else if (!kEnergy && lanes_)
    ComputePairForcesLanes();
  else
    ComputePairForces<false, kEnergy>();
  IntegrateParticles<kEnergy>();
  Wall* walls[3] = {&cell_.bottom, &cell_.top, &cell_.side};
  for (Wall* w : walls) {
    w->force = 0;
    w->stiffness = 0;
    w->contacts = 0;
  }
  double max_disp2 = 0, max_ratio2 = 0, ratio_radius = 0;
  bool finite = true;
  for (const ChunkSums& cs : chunks_) {
    for (int w = 0; w < 3; ++w) {
      walls[w]->force += cs.force[w];
      walls[w]->stiffness += cs.stiffness[w];
      walls[w]->contacts += cs.contacts[w];
    }
    max_disp2 = std::max(max_disp2, cs.max_disp2);
    if (cs.max_step_ratio2 > max_ratio2) {
      max_ratio2 = cs.max_step_ratio2;
      ratio_radius = cs.ratio_radius;
    }
    finite = finite && cs.finite;
    if constexpr (kEnergy) energy_ += cs.energy;
  }
  if constexpr (kEnergy)
    for (const EnergyLedger& e : block_energy_) energy_ += e;
  // Per particle, against its own radius: a particle shrunk to clear the
  // grid ribs (to 10% of its radius) must not set the limit for the others
  // (measured: a 5 um step in the first steps of a full-scale 3-layer
  // refill, under 0.1 of the moving particle's radius, stopped the run).
  const double ratio = opt_.blowup_step_ratio;
  if (!finite || max_ratio2 > ratio * ratio) {
    std::ostringstream s;
    s << "blow-up at step " << step_ << " (t = " << time_ << " s): a particle of radius "
      << ratio_radius << " m moved " << std::sqrt(max_ratio2) * ratio_radius
      << " m in one step, more than " << ratio << " of its radius; the time step " << dt_
      << " s is too large for these stiffnesses or the loading is too fast. "
      << "Lower --timestep-safety, the loading rate, or raise --mass-scale";
    throw SimulationError(s.str());
  }
  cell_.Advance(dt_);
  if constexpr (kEnergy)  // the walls' forces on the particles times their motion
    energy_.boundary_work +=
        (cell_.bottom.force * cell_.bottom.velocity - cell_.top.force * cell_.top.velocity -
         cell_.side.force * cell_.side.velocity) *
        dt_;
  time_ += dt_;
  ++step_;
  max_disp_ = std::sqrt(max_disp2);
  if ((step_ & 1023) == 0) ThrowIfStopRequested();  // one relaxed load per 1024 steps
}

void DemSystem::ScaleMass(Group g, double factor) {
  if (!(factor > 0)) throw std::invalid_argument("mass scale factor must be positive");
  for (size_t i = 0; i < p_.size(); ++i)
    if (p_.group[i] == static_cast<uint8_t>(g)) {
      p_.mass[i] *= factor;
      p_.inertia[i] *= factor;
    }
  need_rebuild_ = true;
}

size_t DemSystem::InstallBonds(double gap_ratio, Group a, Group b) {
  if (need_rebuild_) Rebuild();
  size_t added = 0;
  for (size_t k = 0; k < nl_.pairs(); ++k) {
    const uint32_t i = nl_.row_of[k], j = nl_.col[k];
    const bool match =
        (p_.group[i] == static_cast<uint8_t>(a) && p_.group[j] == static_cast<uint8_t>(b)) ||
        (p_.group[i] == static_cast<uint8_t>(b) && p_.group[j] == static_cast<uint8_t>(a));
    ContactState& st = nl_.state[k];
    if (!match || (nl_.flags[k] & kBonded)) continue;
    const double dx = p_.x[j] - p_.x[i], dy = p_.y[j] - p_.y[i], dz = p_.z[j] - p_.z[i];
    const double gap = std::sqrt(dx * dx + dy * dy + dz * dz) - p_.radius[i] - p_.radius[j];
    if (gap <= gap_ratio * std::min(p_.radius[i], p_.radius[j])) {
      nl_.flags[k] |= kBonded;
      st.bond = BondLoads{};  // installed stress-free
      ++added;
    }
  }
  bonds_installed_ += added;
  need_rebuild_ = true;  // bond stiffness enters the time step
  return added;
}

ContactCounts DemSystem::CountContacts() const {
  // Fixed chunks summed in order: the mean force (which steers the
  // equilibrium checks) is the same for any number of threads.
  constexpr size_t kPairChunk = 4096;
  const size_t np = nl_.pairs();
  const size_t nchunks = (np + kPairChunk - 1) / kPairChunk;
  std::vector<ContactCounts>& part = count_parts_;
  std::vector<double>& fsum = count_force_;
  part.assign(nchunks, ContactCounts{});  // no allocation once grown
  fsum.assign(nchunks, 0.0);
#pragma omp parallel for schedule(static) num_threads(opt_.threads)
  for (size_t c = 0; c < nchunks; ++c) {
    ContactCounts& cc = part[c];
    for (size_t k = c * kPairChunk; k < std::min(np, (c + 1) * kPairChunk); ++k) {
      const uint8_t fl = nl_.flags[k];
      if (!(fl & (kTouching | kBonded))) continue;
      if (fl & kTouching) {
        ++cc.touching;
        double fn, fs;
        PairForce(k, &fn, &fs);
        fsum[c] += fn;
        if (fl & kSliding) ++cc.sliding;
      }
      if (fl & kBonded) ++cc.bonded;
      ++cc.active;
      if (p_.group[nl_.row_of[k]] == 0 && p_.group[nl_.col[k]] == 0) ++cc.soil_active;
    }
  }
  ContactCounts c;
  double total = 0;
  for (size_t k = 0; k < nchunks; ++k) {
    c.touching += part[k].touching;
    c.bonded += part[k].bonded;
    c.active += part[k].active;
    c.soil_active += part[k].soil_active;
    c.sliding += part[k].sliding;
    total += fsum[k];
  }
  c.mean_normal_force = c.touching ? total / c.touching : 0.0;
  return c;
}

void DemSystem::PairForce(size_t k, double* fn, double* fs) const {
  const uint32_t i = nl_.row_of[k], j = nl_.col[k];
  const Vec3 d{p_.x[j] - p_.x[i], p_.y[j] - p_.y[i], p_.z[j] - p_.z[i]};
  const double ri = p_.radius[i], rj = p_.radius[j];
  const PairGeometry g = MakePairGeometry(d, Dot(d, d), ri, rj);
  const PairMotion mo =
      MakePairMotion(g, {p_.vx[i], p_.vy[i], p_.vz[i]}, {p_.wx[i], p_.wy[i], p_.wz[i]},
                     {p_.vx[j], p_.vy[j], p_.vz[j]}, {p_.wx[j], p_.wy[j], p_.wz[j]});
  const PairBodies b{ri, rj, p_.mass[i], p_.mass[j], p_.tag[i], p_.tag[j]};
  const PairForceMagnitudes f = PairAppliedForce(model_.pair[p_.group[i]][p_.group[j]], g, mo, b,
                                                 far_on_, nl_.state[k], nl_.flags[k]);
  *fn = f.normal;
  *fs = f.shear;
}

double DemSystem::UnbalancedForceRatio() const {
  double net = 0;
  size_t nfree = 0;
  for (size_t i = 0; i < p_.size(); ++i) {
    if (p_.fixed[i]) continue;
    net += std::sqrt(p_.fx[i] * p_.fx[i] + p_.fy[i] * p_.fy[i] + p_.fz[i] * p_.fz[i]);
    ++nfree;
  }
  const ContactCounts c = CountContacts();
  if (nfree == 0 || c.mean_normal_force <= 0) return INFINITY;
  return (net / nfree) / c.mean_normal_force;
}

double DemSystem::KineticEnergy() const {
  double e = 0;
  for (size_t i = 0; i < p_.size(); ++i) {
    e += 0.5 * p_.mass[i] * (p_.vx[i] * p_.vx[i] + p_.vy[i] * p_.vy[i] + p_.vz[i] * p_.vz[i]);
    e += 0.5 * p_.inertia[i] * (p_.wx[i] * p_.wx[i] + p_.wy[i] * p_.wy[i] + p_.wz[i] * p_.wz[i]);
  }
  return e;
}

StoredEnergy DemSystem::Stored() const {
  StoredEnergy e;
  e.kinetic = KineticEnergy();
  for (size_t k = 0; k < nl_.pairs(); ++k) {
    const uint32_t i = nl_.row_of[k], j = nl_.col[k];
    const double ri = p_.radius[i], rj = p_.radius[j];
    const double dx = p_.x[j] - p_.x[i], dy = p_.y[j] - p_.y[i], dz = p_.z[j] - p_.z[i];
    const double ov = ri + rj - std::sqrt(dx * dx + dy * dy + dz * dz);
    const PairParams& pp = model_.pair[p_.group[i]][p_.group[j]];
    e.pair_strain += PairStrainEnergy(pp, ri, rj, ov, nl_.state[k], nl_.flags[k]);
    e.gap_potential += PairGapPotential(pp, far_on_, ri, rj, ov);
  }
  for (size_t i = 0; i < p_.size(); ++i) {
    const double r = p_.radius[i];
    const uint8_t g = p_.group[i];
    const double modulus = model_.wall_modulus[g];
    const double rxy = std::sqrt(p_.x[i] * p_.x[i] + p_.y[i] * p_.y[i]);
    for (double ov : {r - (p_.z[i] - cell_.bottom.position), r - (cell_.top.position - p_.z[i]),
                      r - (cell_.side.position - rxy)})
      e.wall_strain += WallStrainEnergy(r, modulus, ov);
    const double ks = WallNormalStiffness(r, modulus) * model_.wall_inv_stiffness_ratio[g];
    if (ks > 0)
      for (const Vec3& h : {p_.shear_bottom[i], p_.shear_top[i]})
        e.wall_strain += 0.5 * Dot(h, h) / ks;
  }
  return e;
}

double DemSystem::StrainEnergy() const {
  const StoredEnergy e = Stored();
  return e.pair_strain + e.wall_strain;
}

}  // namespace demcal
