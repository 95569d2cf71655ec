// Neighbour search against brute force, and history kept across rebuilds.
#include <catch2/catch.hpp>
#include <set>

#include "kernel/dem_system.h"
#include "kernel/neighbor_list.h"
#include "kernel/physics_model.h"
#include "kernel/specimen.h"

using namespace demcal;

namespace {
ParticleData RandomParticles(size_t n, uint64_t seed) {
  SplitMix64 rng(seed);
  ParticleData p;
  for (size_t i = 0; i < n; ++i)
    p.Add(0.02 * rng.Uniform(), 0.02 * rng.Uniform(), 0.03 * rng.Uniform(),
          0.4e-3 + 1.4e-3 * rng.Uniform(), 2650);
  return p;
}

std::set<std::pair<uint32_t, uint32_t>> BruteForce(const ParticleData& p, double skin) {
  std::set<std::pair<uint32_t, uint32_t>> s;
  for (size_t i = 0; i < p.size(); ++i)
    for (size_t j = i + 1; j < p.size(); ++j) {
      const double dx = p.x[j] - p.x[i], dy = p.y[j] - p.y[i], dz = p.z[j] - p.z[i];
      const double reach = p.radius[i] + p.radius[j] + skin;
      if (dx * dx + dy * dy + dz * dz < reach * reach)
        s.insert({std::min(p.tag[i], p.tag[j]), std::max(p.tag[i], p.tag[j])});
    }
  return s;
}

std::set<std::pair<uint32_t, uint32_t>> Listed(const NeighborList& nl, const ParticleData& p) {
  std::set<std::pair<uint32_t, uint32_t>> s;
  for (size_t k = 0; k < nl.pairs(); ++k) {
    const uint32_t a = p.tag[nl.row_of[k]], b = p.tag[nl.col[k]];
    s.insert({std::min(a, b), std::max(a, b)});
  }
  return s;
}
}  // namespace

TEST_CASE("cell-list Verlet pairs equal brute force", "[neighbors]") {
  ParticleData p = RandomParticles(1500, 7);
  NeighborList nl;
  const double skin = 0.2e-3;
  nl.Build(p, skin);
  CHECK(Listed(nl, p) == BruteForce(p, skin));
  // Rows are sorted and the transposed index covers every pair once.
  for (size_t i = 0; i + 1 < nl.row_start.size(); ++i)
    for (uint32_t k = nl.row_start[i] + 1; k < nl.row_start[i + 1]; ++k)
      CHECK(nl.col[k - 1] < nl.col[k]);
  CHECK(nl.tpair.size() == nl.pairs());
  // After reordering by cell the same pairs are found.
  nl.SortParticlesByCell(p, skin);
  nl.Build(p, skin);
  CHECK(Listed(nl, p) == BruteForce(p, skin));
}

TEST_CASE("pair history survives rebuilds and reordering, and bonded pairs stay listed",
          "[neighbors]") {
  ParticleData p = RandomParticles(800, 11);
  NeighborList nl;
  const double skin = 0.2e-3;
  nl.Build(p, skin);
  // Mark every pair's history with its tags (first tag in fs.x).
  for (size_t k = 0; k < nl.pairs(); ++k) {
    nl.state[k].fs = Vec3{double(p.tag[nl.row_of[k]]), double(p.tag[nl.col[k]]), 0};
    nl.state[k].bond.fn = 1000.0 * p.tag[nl.row_of[k]] + p.tag[nl.col[k]];
    nl.flags[k] = kBonded;
  }
  const size_t before = nl.pairs();
  // Pull everything apart so no pair is within the skin any more.
  for (size_t i = 0; i < p.size(); ++i) {
    p.x[i] *= 3;
    p.y[i] *= 3;
    p.z[i] *= 3;
  }
  nl.SortParticlesByCell(p, skin);
  nl.Build(p, skin);
  REQUIRE(nl.pairs() == before);  // bonded pairs kept despite the distance
  for (size_t k = 0; k < nl.pairs(); ++k) {
    const ContactState& s = nl.state[k];
    const uint32_t a = p.tag[nl.row_of[k]], b = p.tag[nl.col[k]];
    // Either orientation, with the sign of "on the first particle" loads.
    const bool same = s.fs.x == a && s.fs.y == b;
    const bool flipped = s.fs.x == -double(b) && s.fs.y == -double(a);
    CHECK((same || flipped));
    CHECK(s.bond.fn == 1000.0 * std::min(a, b) + std::max(a, b));
  }
}

TEST_CASE("a contact the list misses is counted, and a packing misses none", "[neighbors]") {
  // Two spheres 2 skins apart: listed only if the list was built with them
  // close. Growing their radii past contact without a rebuild leaves a
  // touching pair the list does not hold.
  ParticleData p;
  const double r = 1e-3;
  p.Add(0, 0, 5e-3, r, 2650);
  p.Add(2 * r + 1.2e-3, 0, 5e-3, r, 2650);
  CylinderCell cell;
  cell.bottom.position = 0;
  cell.top.position = 10e-3;
  cell.side.position = 10e-3;
  DemSystem s(std::move(p), SingleMaterialModel(MicroParameters{}), cell, SystemOptions{});
  s.Refresh();
  REQUIRE(s.skin() < 1.2e-3);  // 0.4 r: the pair is beyond the list's reach
  CHECK(s.pairs().pairs() == 0);
  CHECK(s.UnlistedContacts() == 0);
  for (size_t i = 0; i < 2; ++i) s.particles().radius[i] = r + 0.7e-3;
  CHECK(s.UnlistedContacts() == 1);
  s.RequestRebuild();
  s.Refresh();
  CHECK(s.UnlistedContacts() == 0);
  // Grown step by step without a rebuild asked for: the system counts the
  // growth it is told of with the displacement and rebuilds in time; the
  // same growth untold is missed (the check can fail).
  for (const bool told : {true, false}) {
    ParticleData q;
    q.Add(0, 0, 5e-3, r, 2650);
    q.Add(2 * r + 1.2e-3, 0, 5e-3, r, 2650);
    DemSystem g(std::move(q), SingleMaterialModel(MicroParameters{}), cell, SystemOptions{});
    g.Refresh();
    size_t missed = 0;
    const double dr = 0.02 * g.skin();
    const auto gap = [&g] {
      const ParticleData& p = g.particles();
      return std::fabs(p.x[1] - p.x[0]) - p.radius[0] - p.radius[1];
    };
    while (gap() > -2 * dr) {  // the gap of 1.2 mm (3 skins) closes
      for (size_t i = 0; i < 2; ++i) g.particles().radius[i] += dr;
      if (told) g.NoteRadiusGrowth(dr);
      g.Step();
      missed += g.UnlistedContacts();
    }
    if (told) {
      CHECK(missed == 0);
      g.Step();
      CHECK(g.CountContacts().touching == 1);
    } else {
      CHECK(missed > 0);
    }
  }
  // During a packing's growth and seating, every step: none missed
  // (measured at scales 3-5 and seeds 1-3; this is the fast one).
  PackingOptions po;
  po.geometry.scale = 5;
  po.seed = 2;
  size_t steps = 0, missed = 0;
  GeneratePacking(po, {}, [&](const DemSystem& sys) {
    ++steps;
    missed += sys.UnlistedContacts();
  });
  CHECK(steps > 4000);
  CHECK(missed == 0);
}
