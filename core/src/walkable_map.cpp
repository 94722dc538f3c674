// WalkableMap: sphere-stack clearance test on the SDF, components, nearest walkable cell (2D EDT).
#include "longmotion/walkable_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "scene_internal.h"

namespace lm {

WalkableMap WalkableMap::build(const SceneSDF& sdf, const WalkableOptions& o) {
  if (!(o.cell > 0) || !(o.radius > 0) || !(o.height > o.radius)) throw Error("walkable map: cell, radius and height must be positive");
  WalkableMap m;
  m.cell_ = o.cell;
  m.floorY_ = sdf.floorY();
  const float gx0 = sdf.origin().x(), gz0 = sdf.origin().z();
  const float gx1 = gx0 + sdf.voxel() * float(sdf.nx()), gz1 = gz0 + sdf.voxel() * float(sdf.nz());
  m.x0_ = gx0;
  m.z0_ = gz0;
  m.nx_ = std::max(1, int(std::floor((gx1 - gx0) / o.cell)));
  m.nz_ = std::max(1, int(std::floor((gz1 - gz0) / o.cell)));
  const size_t n = size_t(m.nx_) * size_t(m.nz_);
  m.walk_.assign(n, 0);
  const float yLow = m.floorY_ + o.radius + 0.02f, yHigh = m.floorY_ + o.height - o.radius;
  const int steps = std::max(1, int(std::ceil((yHigh - yLow) / (0.5f * o.radius))));
  const auto& foot = sdf.footprint();
  for (int k = 0; k < m.nz_; ++k)
    for (int i = 0; i < m.nx_; ++i) {
      const float x = m.x0_ + (float(i) + 0.5f) * o.cell, z = m.z0_ + (float(k) + 0.5f) * o.cell;
      if (!foot.empty()) {
        const int vi = std::clamp(int((x - gx0) / sdf.voxel()), 0, sdf.nx() - 1);
        const int vk = std::clamp(int((z - gz0) / sdf.voxel()), 0, sdf.nz() - 1);
        if (!foot[size_t(vi) + size_t(sdf.nx()) * size_t(vk)]) continue;
      }
      bool ok = true;
      for (int s = 0; s <= steps && ok; ++s) {
        const float y = yLow + (yHigh - yLow) * float(s) / float(steps);
        ok = sdf.distance(Vec3(x, y, z)) >= o.radius;
      }
      m.walk_[size_t(i) + size_t(m.nx_) * size_t(k)] = ok;
    }
  // Components (4-connected), renumbered by size.
  m.comp_.assign(n, -1);
  std::vector<int> sizes;
  std::vector<int> stack;
  for (size_t c0 = 0; c0 < n; ++c0) {
    if (!m.walk_[c0] || m.comp_[c0] >= 0) continue;
    const int id = int(sizes.size());
    sizes.push_back(0);
    stack.push_back(int(c0));
    m.comp_[c0] = id;
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      sizes.back()++;
      const int i = c % m.nx_, k = c / m.nx_;
      const int nb[4] = {i > 0 ? c - 1 : -1, i + 1 < m.nx_ ? c + 1 : -1, k > 0 ? c - m.nx_ : -1, k + 1 < m.nz_ ? c + m.nx_ : -1};
      for (int q : nb)
        if (q >= 0 && m.walk_[size_t(q)] && m.comp_[size_t(q)] < 0) { m.comp_[size_t(q)] = id; stack.push_back(q); }
    }
  }
  std::vector<int> order(sizes.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return sizes[size_t(a)] > sizes[size_t(b)]; });
  std::vector<int> rank(sizes.size());
  for (size_t r = 0; r < order.size(); ++r) rank[size_t(order[r])] = int(r);
  for (auto& c : m.comp_) if (c >= 0) c = rank[size_t(c)];
  m.compCells_.resize(sizes.size());
  for (size_t r = 0; r < order.size(); ++r) m.compCells_[r] = sizes[size_t(order[r])];
  m.walkCells_ = std::accumulate(sizes.begin(), sizes.end(), 0L);
  // Nearest walkable cell per cell: 2D EDT with argmin (rows, then columns).
  m.nearest_.assign(n, -1);
  if (m.walkCells_ > 0) {
    const float INF = std::numeric_limits<float>::infinity();
    const int L = std::max(m.nx_, m.nz_);
    std::vector<float> f(static_cast<size_t>(L)), d(static_cast<size_t>(L)), zb(size_t(L) + 1), G(n);
    std::vector<int> arg(static_cast<size_t>(L)), v(static_cast<size_t>(L)), S(n);
    for (int k = 0; k < m.nz_; ++k) {
      for (int i = 0; i < m.nx_; ++i) f[size_t(i)] = m.walk_[size_t(i) + size_t(m.nx_) * size_t(k)] ? 0.0f : INF;
      detail::edt1d(f.data(), m.nx_, d.data(), arg.data(), v.data(), zb.data());
      for (int i = 0; i < m.nx_; ++i) {
        G[size_t(i) + size_t(m.nx_) * size_t(k)] = d[size_t(i)];
        S[size_t(i) + size_t(m.nx_) * size_t(k)] = arg[size_t(i)] < 0 ? -1 : arg[size_t(i)] + m.nx_ * k;
      }
    }
    std::vector<int> col(size_t(m.nz_));
    for (int i = 0; i < m.nx_; ++i) {
      for (int k = 0; k < m.nz_; ++k) {
        f[size_t(k)] = G[size_t(i) + size_t(m.nx_) * size_t(k)];
        col[size_t(k)] = S[size_t(i) + size_t(m.nx_) * size_t(k)];
      }
      detail::edt1d(f.data(), m.nz_, d.data(), arg.data(), v.data(), zb.data());
      for (int k = 0; k < m.nz_; ++k) m.nearest_[size_t(i) + size_t(m.nx_) * size_t(k)] = arg[size_t(k)] < 0 ? -1 : col[size_t(arg[size_t(k)])];
    }
  }
  return m;
}

bool WalkableMap::walkableAt(float x, float z) const {
  const int i = int(std::floor((x - x0_) / cell_)), k = int(std::floor((z - z0_) / cell_));
  if (i < 0 || k < 0 || i >= nx_ || k >= nz_) return false;
  return walkable(i, k);
}

int WalkableMap::componentAt(float x, float z) const {
  const int i = int(std::floor((x - x0_) / cell_)), k = int(std::floor((z - z0_) / cell_));
  if (i < 0 || k < 0 || i >= nx_ || k >= nz_) return -1;
  return component(i, k);
}

bool WalkableMap::nearestWalkable(float x, float z, float& ox, float& oz) const {
  if (walkCells_ == 0) return false;
  const int i = std::clamp(int(std::floor((x - x0_) / cell_)), 0, nx_ - 1);
  const int k = std::clamp(int(std::floor((z - z0_) / cell_)), 0, nz_ - 1);
  const int c = nearest_[size_t(i) + size_t(nx_) * size_t(k)];
  if (c < 0) return false;
  ox = x0_ + (float(c % nx_) + 0.5f) * cell_;
  oz = z0_ + (float(c / nx_) + 0.5f) * cell_;
  return true;
}

}  // namespace lm
