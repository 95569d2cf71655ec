// Neighbour search against brute force, and history kept across rebuilds.
#include <catch2/catch.hpp>
#include <set>

#include "kernel/neighbor_list.h"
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
