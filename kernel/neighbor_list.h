// Verlet half list of candidate pairs (i < j) built from a cell list, with a
// skin. Pair history (ContactState) is carried across rebuilds by pair
// identity, bonded pairs stay listed however far apart they drift, and a
// transposed index lets the force gather run per particle in a fixed order.
#pragma once
#include <cstdint>
#include <vector>

#include "contact_state.h"
#include "particle_data.h"

namespace demcal {

class NeighborList {
 public:
  // Candidate pairs: row i holds j > i with gap < skin, sorted by j.
  std::vector<uint32_t> row_start;  // size N+1
  std::vector<uint32_t> col;        // partner j of each pair
  std::vector<uint32_t> row_of;     // i of each pair
  std::vector<ContactState> state;  // history of each pair
  std::vector<uint8_t> flags;       // PairFlag bits of each pair
  // Transposed: pairs in which a particle is the second member.
  std::vector<uint32_t> trow_start;  // size N+1
  std::vector<uint32_t> tpair;       // pair indices, ascending

  size_t pairs() const { return col.size(); }

  // Rebuilds the list from the current positions; transfers history.
  // Rows are built in fixed blocks in parallel; the result does not depend
  // on the number of threads.
  void Build(ParticleData& p, double skin, int threads = 1);

  // Reorders the particles by cell (for cache locality) and remaps the pair
  // history into the new numbering. Call Build afterwards.
  void SortParticlesByCell(ParticleData& p, double skin);

  // Number of rebuilds so far.
  uint64_t builds() const { return builds_; }

 private:
  void BinParticles(const ParticleData& p, double skin);

  uint64_t builds_ = 0;
  // Cell grid.
  double lo_[3] = {0, 0, 0};
  double cell_ = 1;
  int dims_[3] = {1, 1, 1};
  std::vector<uint32_t> cell_of_, cell_start_, cell_items_;
  // Previous list, kept to transfer history without reallocating.
  std::vector<uint32_t> old_row_start_, old_col_;
  std::vector<ContactState> old_state_;
  std::vector<uint8_t> old_flags_;
  // Per-block output of the parallel build, reused between builds.
  struct Block {
    std::vector<uint32_t> col, row_len, row_buf;
    std::vector<ContactState> state;
    std::vector<uint8_t> flags;
  };
  std::vector<Block> blocks_;
  std::vector<size_t> block_offset_;
  // Scratch for reordering.
  std::vector<uint32_t> perm_, inv_;
  std::vector<std::pair<uint64_t, uint32_t>> keys_;
  std::vector<double> scratch_;
  std::vector<uint8_t> scratch8_;
  std::vector<uint32_t> scratch32_;
};

}  // namespace demcal
