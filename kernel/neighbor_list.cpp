#include "neighbor_list.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace demcal {

namespace {
// Cells beyond this count mean particles have flown far apart: a blow-up.
constexpr double kMaxCells = 64.0 * 1024 * 1024;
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
    throw std::runtime_error(
        "particles spread over " + std::to_string(cells) +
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
  perm_.assign(cell_items_.begin(), cell_items_.end());  // stable by cell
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

void NeighborList::Build(ParticleData& p, double skin) {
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
  col.clear();
  state.clear();
  flags.clear();
  row_of.clear();

  const int nx = dims_[0], ny = dims_[1], nz = dims_[2];
  row_start[0] = 0;
  for (size_t i = 0; i < n; ++i) {
    row_buf_.clear();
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
            if (ddx * ddx + ddy * ddy + ddz * ddz < reach * reach) row_buf_.push_back(j);
          }
        }
      }
    }
    // Bonded partners stay listed even when they drifted beyond the skin.
    for (uint32_t k = old_row_start_[i]; k < old_row_start_[i + 1]; ++k)
      if (old_flags_[k] & kBonded) row_buf_.push_back(old_col_[k]);
    std::sort(row_buf_.begin(), row_buf_.end());
    row_buf_.erase(std::unique(row_buf_.begin(), row_buf_.end()), row_buf_.end());
    // Merge with the old row (both sorted by j) to carry history over.
    uint32_t k = old_row_start_[i];
    const uint32_t kend = old_row_start_[i + 1];
    for (uint32_t j : row_buf_) {
      while (k < kend && old_col_[k] < j) ++k;
      col.push_back(j);
      row_of.push_back(static_cast<uint32_t>(i));
      const bool known = k < kend && old_col_[k] == j;
      state.push_back(known ? old_state_[k] : ContactState{});
      flags.push_back(known ? old_flags_[k] : 0);
    }
    row_start[i + 1] = static_cast<uint32_t>(col.size());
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
