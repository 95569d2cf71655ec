#include "neighbor_list.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace demcal {

namespace {
// Cells beyond this count mean particles have flown far apart: a blow-up.
constexpr double kMaxCells = 64.0 * 1024 * 1024;

// Interleaves the bits of three 10-bit cell coordinates (Morton / Z-order),
// so the 27 cells around any cell map to a few compact index ranges.
uint32_t Spread3(uint32_t v) {
  v &= 0x3ff;
  v = (v | (v << 16)) & 0x030000ff;
  v = (v | (v << 8)) & 0x0300f00f;
  v = (v | (v << 4)) & 0x030c30c3;
  v = (v | (v << 2)) & 0x09249249;
  return v;
}
}  // namespace

void NeighborList::BinParticles(const ParticleData& p, double skin) {
  const size_t n = p.size();
  double hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  lo_[0] = lo_[1] = lo_[2] = INFINITY;
  double rmax = 0;
  for (size_t i = 0; i < n; ++i) {
    const double c[3] = {p.x[i], p.y[i], p.z[i]};
    for (int d = 0; d < 3; ++d) {
      lo_[d] = std::min(lo_[d], c[d]);
      hi[d] = std::max(hi[d], c[d]);
    }
    rmax = std::max(rmax, p.radius[i]);
  }
  if (!(std::isfinite(lo_[0]) && std::isfinite(hi[0]) && std::isfinite(lo_[2]) &&
        std::isfinite(hi[2]) && std::isfinite(lo_[1]) && std::isfinite(hi[1])))
    throw std::runtime_error(
        "particle positions are not finite (the simulation blew up); reduce "
        "the time-step safety factor or the loading rate");
  cell_ = 2.0 * rmax + skin;
  double cells = 1;
  for (int d = 0; d < 3; ++d) {
    dims_[d] = std::max(1, static_cast<int>((hi[d] - lo_[d]) / cell_) + 1);
    cells *= dims_[d];
  }
  if (cells > kMaxCells)
    throw std::runtime_error("particles spread over " + std::to_string(cells) +
                             " neighbour cells: particles escaped the cell (blow-up); reduce the "
                             "time-step safety factor or the loading rate");
  const size_t nc = static_cast<size_t>(cells);
  cell_of_.resize(n);
  cell_start_.assign(nc + 1, 0);
  for (size_t i = 0; i < n; ++i) {
    const int cx = std::min(dims_[0] - 1, static_cast<int>((p.x[i] - lo_[0]) / cell_));
    const int cy = std::min(dims_[1] - 1, static_cast<int>((p.y[i] - lo_[1]) / cell_));
    const int cz = std::min(dims_[2] - 1, static_cast<int>((p.z[i] - lo_[2]) / cell_));
    const uint32_t c = static_cast<uint32_t>((cz * dims_[1] + cy) * dims_[0] + cx);
    cell_of_[i] = c;
    ++cell_start_[c + 1];
  }
  for (size_t c = 0; c < nc; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_items_.resize(n);
  std::vector<uint32_t>& fill = scratch32_;
  fill.assign(cell_start_.begin(), cell_start_.end() - 1);
  for (size_t i = 0; i < n; ++i) cell_items_[fill[cell_of_[i]]++] = static_cast<uint32_t>(i);
}

void NeighborList::SortParticlesByCell(ParticleData& p, double skin) {
  const size_t n = p.size();
  BinParticles(p, skin);
  // Order particles along a Morton curve of their cells (ties by cell list
  // order, so the permutation is deterministic).
  keys_.resize(n);
  for (size_t m = 0; m < n; ++m) {
    const uint32_t i = cell_items_[m];
    const uint32_t c = cell_of_[i];
    const uint32_t cx = c % dims_[0], cy = (c / dims_[0]) % dims_[1],
                   cz = c / (dims_[0] * dims_[1]);
    const uint64_t code = Spread3(cx) | (Spread3(cy) << 1) | (Spread3(cz) << 2);
    keys_[m] = {(code << 32) | m, i};
  }
  std::sort(keys_.begin(), keys_.end());
  perm_.resize(n);
  for (size_t m = 0; m < n; ++m) perm_[m] = keys_[m].second;
  inv_.resize(n);
  for (size_t k = 0; k < n; ++k) inv_[perm_[k]] = static_cast<uint32_t>(k);
  p.Permute(perm_, scratch_, scratch8_, scratch32_);
  // Remap the existing pairs into the new numbering, sorted by (i, j).
  const size_t np = col.size();
  keys_.resize(np);
  for (size_t i = 0; i + 1 < row_start.size(); ++i) {
    for (uint32_t k = row_start[i]; k < row_start[i + 1]; ++k) {
      uint64_t a = inv_[i], b = inv_[col[k]];
      if (a > b) {
        std::swap(a, b);
        // The pair's first particle flips: loads "on the first particle"
        // change sign. The twist scalar does not, since the normal flips too.
        ContactState& s = state[k];
        s.fs = -s.fs;
        s.mr = -s.mr;
        s.bond.fs = -s.bond.fs;
        s.bond.mb = -s.bond.mb;
      }
      keys_[k] = {(a << 32) | b, k};
    }
  }
  std::sort(keys_.begin(), keys_.end());
  old_state_.resize(np);
  old_col_.resize(np);
  old_flags_.resize(np);
  std::fill(row_start.begin(), row_start.end(), 0);
  row_start.resize(n + 1, 0);
  for (size_t k = 0; k < np; ++k) {
    const uint32_t a = static_cast<uint32_t>(keys_[k].first >> 32);
    old_col_[k] = static_cast<uint32_t>(keys_[k].first & 0xffffffffu);
    old_state_[k] = state[keys_[k].second];
    old_flags_[k] = flags[keys_[k].second];
    ++row_start[a + 1];
  }
  for (size_t i = 0; i < n; ++i) row_start[i + 1] += row_start[i];
  col.swap(old_col_);
  state.swap(old_state_);
  flags.swap(old_flags_);
}

void NeighborList::Build(ParticleData& p, double skin, int threads) {
  const size_t n = p.size();
  BinParticles(p, skin);
  // Keep the previous list for history transfer.
  if (row_start.size() != n + 1) {
    row_start.assign(n + 1, 0);
    col.clear();
    state.clear();
    flags.clear();
  }
  old_row_start_.swap(row_start);
  old_col_.swap(col);
  old_state_.swap(state);
  old_flags_.swap(flags);
  row_start.resize(n + 1);

  const int nx = dims_[0], ny = dims_[1], nz = dims_[2];
  constexpr size_t kBlocks = 64;
  const size_t rows_per_block = (n + kBlocks - 1) / kBlocks;
  blocks_.resize(kBlocks);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (size_t b = 0; b < kBlocks; ++b) {
    Block& blk = blocks_[b];
    blk.col.clear();
    blk.state.clear();
    blk.flags.clear();
    blk.row_len.clear();
    const size_t i0 = b * rows_per_block, i1 = std::min(n, i0 + rows_per_block);
    for (size_t i = i0; i < i1; ++i) {
      std::vector<uint32_t>& row = blk.row_buf;
      row.clear();
      const double xi = p.x[i], yi = p.y[i], zi = p.z[i], ri = p.radius[i];
      const uint32_t c = cell_of_[i];
      const int cx = c % nx, cy = (c / nx) % ny, cz = c / (nx * ny);
      for (int dz = -1; dz <= 1; ++dz) {
        const int z = cz + dz;
        if (z < 0 || z >= nz) continue;
        for (int dy = -1; dy <= 1; ++dy) {
          const int y = cy + dy;
          if (y < 0 || y >= ny) continue;
          for (int dx = -1; dx <= 1; ++dx) {
            const int x = cx + dx;
            if (x < 0 || x >= nx) continue;
            const uint32_t cc = static_cast<uint32_t>((z * ny + y) * nx + x);
            for (uint32_t m = cell_start_[cc]; m < cell_start_[cc + 1]; ++m) {
              const uint32_t j = cell_items_[m];
              if (j <= i) continue;
              const double ddx = p.x[j] - xi, ddy = p.y[j] - yi, ddz = p.z[j] - zi;
              const double reach = ri + p.radius[j] + skin;
              if (ddx * ddx + ddy * ddy + ddz * ddz < reach * reach) row.push_back(j);
            }
          }
        }
      }
      // Bonded partners stay listed even when they drifted beyond the skin.
      for (uint32_t k = old_row_start_[i]; k < old_row_start_[i + 1]; ++k)
        if (old_flags_[k] & kBonded) row.push_back(old_col_[k]);
      std::sort(row.begin(), row.end());
      row.erase(std::unique(row.begin(), row.end()), row.end());
      // Merge with the old row (both sorted by j) to carry history over.
      uint32_t k = old_row_start_[i];
      const uint32_t kend = old_row_start_[i + 1];
      for (uint32_t j : row) {
        while (k < kend && old_col_[k] < j) ++k;
        const bool known = k < kend && old_col_[k] == j;
        blk.col.push_back(j);
        blk.state.push_back(known ? old_state_[k] : ContactState{});
        blk.flags.push_back(known ? old_flags_[k] : 0);
      }
      blk.row_len.push_back(static_cast<uint32_t>(row.size()));
    }
  }
  // Concatenate the blocks in order.
  std::vector<size_t>& offset = block_offset_;
  offset.assign(kBlocks + 1, 0);
  for (size_t b = 0; b < kBlocks; ++b) offset[b + 1] = offset[b] + blocks_[b].col.size();
  const size_t np = offset[kBlocks];
  col.resize(np);
  state.resize(np);
  flags.resize(np);
  row_of.resize(np);
  row_start[0] = 0;
  for (size_t b = 0; b < kBlocks; ++b) {
    const size_t i0 = b * rows_per_block;
    uint32_t at = static_cast<uint32_t>(offset[b]);
    for (size_t r = 0; r < blocks_[b].row_len.size(); ++r) {
      at += blocks_[b].row_len[r];
      row_start[i0 + r + 1] = at;
    }
  }
#pragma omp parallel for schedule(static) num_threads(threads)
  for (size_t b = 0; b < kBlocks; ++b) {
    const Block& blk = blocks_[b];
    const size_t o = offset[b];
    std::copy(blk.col.begin(), blk.col.end(), col.begin() + o);
    std::copy(blk.state.begin(), blk.state.end(), state.begin() + o);
    std::copy(blk.flags.begin(), blk.flags.end(), flags.begin() + o);
    const size_t i0 = b * rows_per_block;
    for (size_t r = 0; r < blk.row_len.size(); ++r)
      for (uint32_t k = row_start[i0 + r]; k < row_start[i0 + r + 1]; ++k)
        row_of[k] = static_cast<uint32_t>(i0 + r);
  }
  // Transposed index (counting sort by j keeps pair indices ascending).
  trow_start.assign(n + 1, 0);
  for (uint32_t j : col) ++trow_start[j + 1];
  for (size_t i = 0; i < n; ++i) trow_start[i + 1] += trow_start[i];
  tpair.resize(col.size());
  scratch32_.assign(trow_start.begin(), trow_start.end() - 1);
  for (size_t k = 0; k < col.size(); ++k) tpair[scratch32_[col[k]]++] = static_cast<uint32_t>(k);
  for (size_t i = 0; i < n; ++i) {
    p.x0[i] = p.x[i];
    p.y0[i] = p.y[i];
    p.z0[i] = p.z[i];
  }
  ++builds_;
}

}  // namespace demcal
