// Floor path planning: A* with a clearance cost on the walkable map, clearance-keeping
// line-of-sight shortcuts, sub-goal placement, sit targets. Contracts in planner.h.
#include "longmotion/planner.h"
#include "longmotion/portable_math.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <queue>
#include <tuple>

#include "scene_internal.h"

namespace lm {

namespace {
constexpr float kPi = 3.14159265358979f;
constexpr float kDeg = 180.0f / kPi;

std::string pt(const FloorXZ& p) {
  char b[64];
  std::snprintf(b, sizeof b, "(%.2f, %.2f)", double(p.x()), double(p.y()));
  return b;
}
std::string num(double v, const char* fmt = "%.2f") {
  char b[32];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}

/// Distance (m) of every cell centre to the nearest non-walkable cell centre; cells outside the
/// map count as non-walkable (exact 2D EDT over the map padded by one blocked ring).
std::vector<float> clearanceField(const WalkableMap& m) {
  const int nx = m.nx() + 2, nz = m.nz() + 2;
  const float INF = std::numeric_limits<float>::infinity();
  std::vector<float> g(size_t(nx) * nz);
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nx; ++i) {
      const bool inside = i > 0 && k > 0 && i <= m.nx() && k <= m.nz() && m.walkable(i - 1, k - 1);
      g[size_t(i) + size_t(nx) * k] = inside ? INF : 0.f;
    }
  const int L = std::max(nx, nz);
  std::vector<float> f(static_cast<size_t>(L)), d(static_cast<size_t>(L)), z(static_cast<size_t>(L) + 1);
  std::vector<int> arg(static_cast<size_t>(L)), v(static_cast<size_t>(L));
  for (int k = 0; k < nz; ++k) {
    for (int i = 0; i < nx; ++i) f[size_t(i)] = g[size_t(i) + size_t(nx) * k];
    detail::edt1d(f.data(), nx, d.data(), arg.data(), v.data(), z.data());
    for (int i = 0; i < nx; ++i) g[size_t(i) + size_t(nx) * k] = d[size_t(i)];
  }
  for (int i = 0; i < nx; ++i) {
    for (int k = 0; k < nz; ++k) f[size_t(k)] = g[size_t(i) + size_t(nx) * k];
    detail::edt1d(f.data(), nz, d.data(), arg.data(), v.data(), z.data());
    for (int k = 0; k < nz; ++k) g[size_t(i) + size_t(nx) * k] = d[size_t(k)];
  }
  std::vector<float> out(size_t(m.nx()) * m.nz());
  for (int k = 0; k < m.nz(); ++k)
    for (int i = 0; i < m.nx(); ++i)
      out[size_t(i) + size_t(m.nx()) * k] = std::sqrt(g[size_t(i + 1) + size_t(nx) * (k + 1)]) * m.cell();
  return out;
}

struct Cells {
  const WalkableMap& m;
  int index(const FloorXZ& p) const {
    const int i = int(std::floor((p.x() - m.x0()) / m.cell())), k = int(std::floor((p.y() - m.z0()) / m.cell()));
    if (i < 0 || k < 0 || i >= m.nx() || k >= m.nz()) return -1;
    return i + m.nx() * k;
  }
  FloorXZ centre(int c) const {
    return FloorXZ(m.x0() + (float(c % m.nx()) + 0.5f) * m.cell(), m.z0() + (float(c / m.nx()) + 0.5f) * m.cell());
  }
};

void requireWalkable(const WalkableMap& m, const FloorXZ& p, const char* what) {
  if (m.walkableAt(p.x(), p.y())) return;
  float qx = 0, qz = 0;
  if (!m.nearestWalkable(p.x(), p.y(), qx, qz))
    throw Error(std::string(what) + " " + pt(p) + " is not walkable: the walkable map has no walkable cell");
  const FloorXZ q(qx, qz);
  throw Error(std::string(what) + " " + pt(p) +
              " is not walkable (inside or within the body radius of an obstacle, or off the floor); the nearest "
              "walkable point " + pt(q) + " is " + num((q - p).norm()) + " m away");
}
}  // namespace

PlannedPath planPath(const WalkableMap& map, const FloorXZ& start, const FloorXZ& end, const PlannerOptions& o) {
  if (!(o.clearanceWeight >= 0) || !(o.clearanceRange > 0))
    throw Error("planner: clearanceWeight must be ≥ 0 and clearanceRange > 0");
  requireWalkable(map, start, "start");
  requireWalkable(map, end, "end");
  const int ca = map.componentAt(start.x(), start.y()), cb = map.componentAt(end.x(), end.y());
  if (ca != cb) {
    const double a = map.cell() * map.cell();
    throw Error("end " + pt(end) + " is not reachable from start " + pt(start) +
                ": no walkable route connects them (separate walkable regions of " +
                num(a * map.componentCells(ca), "%.1f") + " m² and " + num(a * map.componentCells(cb), "%.1f") +
                " m²; furniture or walls close the way for the body radius)");
  }
  const Cells cells{map};
  const std::vector<float> clear = clearanceField(map);
  const int nx = map.nx(), nz = map.nz();
  const int s = cells.index(start), t = cells.index(end);
  auto factor = [&](int c) {
    const float d = clear[size_t(c)];
    if (d >= o.clearanceRange) return 1.0;
    const double u = 1.0 - double(d) / o.clearanceRange;
    return 1.0 + o.clearanceWeight * u * u;
  };
  // A*: (f, cell) min-heap; equal f pops the smaller cell index first (deterministic).
  const double INF = std::numeric_limits<double>::infinity();
  std::vector<double> g(size_t(nx) * nz, INF);
  std::vector<int> parent(size_t(nx) * nz, -1);
  std::vector<char> closed(size_t(nx) * nz, 0);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  const FloorXZ goal = cells.centre(t);
  auto h = [&](int c) { return double((cells.centre(c) - goal).norm()); };
  g[size_t(s)] = 0;
  open.push({h(s), s});
  static const int di[8] = {1, -1, 0, 0, 1, 1, -1, -1}, dk[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!open.empty()) {
    const int c = open.top().second;
    open.pop();
    if (closed[size_t(c)]) continue;
    closed[size_t(c)] = 1;
    if (c == t) break;
    const int i = c % nx, k = c / nx;
    for (int q = 0; q < 8; ++q) {
      const int ni = i + di[q], nk = k + dk[q];
      if (ni < 0 || nk < 0 || ni >= nx || nk >= nz || !map.walkable(ni, nk)) continue;
      // No corner cutting: a diagonal step needs both side cells (keeps 4-connected reachability).
      if (q >= 4 && (!map.walkable(i + di[q], k) || !map.walkable(i, k + dk[q]))) continue;
      const int n = ni + nx * nk;
      if (closed[size_t(n)]) continue;
      const double step = (q >= 4 ? std::sqrt(2.0) : 1.0) * map.cell();
      const double gn = g[size_t(c)] + step * factor(n);
      if (gn < g[size_t(n)]) {
        g[size_t(n)] = gn;
        parent[size_t(n)] = c;
        open.push({gn + h(n), n});
      }
    }
  }
  if (!closed[size_t(t)])  // same component, so this would be a bug, not bad input
    throw Error("end " + pt(end) + " is not reachable from start " + pt(start) + ": the search found no route");
  std::vector<int> route;
  for (int c = t; c >= 0; c = parent[size_t(c)]) route.push_back(c);
  std::reverse(route.begin(), route.end());
  // Grid polyline: the exact start, the inner cell centres, the exact end.
  std::vector<FloorXZ> grid;
  std::vector<float> gridClear;
  grid.push_back(start);
  gridClear.push_back(clear[size_t(s)]);
  for (size_t r = 1; r + 1 < route.size(); ++r) {
    grid.push_back(cells.centre(route[r]));
    gridClear.push_back(clear[size_t(route[r])]);
  }
  grid.push_back(end);
  gridClear.push_back(clear[size_t(t)]);

  // Samples along a segment: walkable and no closer to obstacles than `need`.
  const float sampleStep = 0.25f * map.cell();
  auto clearAlong = [&](const FloorXZ& a, const FloorXZ& b, float need) {
    const float len = (b - a).norm();
    const int ns = std::max(1, int(std::ceil(len / sampleStep)));
    for (int q = 0; q <= ns; ++q) {
      const FloorXZ p = a + (b - a) * (float(q) / float(ns));
      const int c = cells.index(p);
      if (c < 0 || !map.walkable(c % nx, c / nx) || clear[size_t(c)] < need) return false;
    }
    return true;
  };
  PlannedPath out;
  if (!o.shortcut || grid.size() <= 2) {
    out.points = grid;
  } else {
    out.points.push_back(grid.front());
    size_t i = 0;
    while (i + 1 < grid.size()) {
      size_t best = i + 1;
      float minC = std::min(gridClear[i], gridClear[i + 1]);
      for (size_t j = i + 2; j < grid.size(); ++j) {
        minC = std::min(minC, gridClear[j]);
        // Half a cell of slack: the grid path's own cells are sampled at their centres only.
        if (!clearAlong(grid[i], grid[j], minC - 0.5f * map.cell())) break;
        best = j;
      }
      out.points.push_back(grid[best]);
      i = best;
    }
  }
  out.minClearance = std::numeric_limits<float>::infinity();
  for (size_t q = 0; q + 1 < out.points.size(); ++q) {
    const FloorXZ a = out.points[q], b = out.points[q + 1];
    out.length += (b - a).norm();
    const int ns = std::max(1, int(std::ceil((b - a).norm() / sampleStep)));
    for (int u = 0; u <= ns; ++u) {
      const int c = cells.index(a + (b - a) * (float(u) / float(ns)));
      if (c >= 0) out.minClearance = std::min(out.minClearance, clear[size_t(c)]);
    }
  }
  if (out.points.size() < 2) out.points.push_back(end);
  if (!std::isfinite(out.minClearance)) out.minClearance = clear[size_t(s)];
  return out;
}

namespace {
/// Point at arc length `at` along a polyline with cumulative lengths `cum`.
FloorXZ pointAt(const std::vector<FloorXZ>& p, const std::vector<float>& cum, float at) {
  at = std::clamp(at, 0.f, cum.back());
  size_t q = size_t(std::upper_bound(cum.begin(), cum.end(), at) - cum.begin());
  q = std::clamp<size_t>(q, 1, p.size() - 1);
  const float seg = cum[q] - cum[q - 1];
  const float u = seg > 0 ? (at - cum[q - 1]) / seg : 0.f;
  return p[q - 1] + (p[q] - p[q - 1]) * u;
}
float headingOfDir(const FloorXZ& d) { return pm::atan2(d.x(), d.y()) * kDeg; }
}  // namespace

std::vector<Subgoal> placeSubgoals(const PlannedPath& path, const SubgoalOptions& o) {
  if (path.points.size() < 2) throw Error("sub-goals: the path needs at least 2 points (got " + std::to_string(path.points.size()) + ")");
  if (!(o.minSpacing > 0) || !(o.maxSpacing >= o.minSpacing))
    throw Error("sub-goals: spacings must satisfy 0 < min ≤ max (got " + num(o.minSpacing) + ", " + num(o.maxSpacing) + ")");
  const auto& p = path.points;
  std::vector<float> cum(p.size(), 0.f);
  for (size_t q = 1; q < p.size(); ++q) cum[q] = cum[q - 1] + (p[q] - p[q - 1]).norm();
  const float L = cum.back();
  // Direction of the last non-degenerate segment: the fallback where a window collapses.
  FloorXZ lastDir(0, 1);
  for (size_t q = p.size() - 1; q > 0; --q)
    if ((p[q] - p[q - 1]).norm() > 1e-6f) { lastDir = (p[q] - p[q - 1]).normalized(); break; }
  const int N = std::max(1, int(std::ceil(L / o.maxSpacing - 1e-5f)));
  std::vector<Subgoal> out;
  for (int i = 1; i <= N; ++i) {
    const float s = L * float(i) / float(N);
    Subgoal g;
    g.position = i == N ? p.back() : pointAt(p, cum, s);
    FloorXZ d = pointAt(p, cum, s + o.headingWindow) - pointAt(p, cum, s - o.headingWindow);
    if (d.norm() < 1e-6f) d = lastDir;
    g.headingDeg = headingOfDir(d);
    out.push_back(g);
  }
  return out;
}

SitTarget sitTarget(const Affordance& seat, const WalkableMap& map, const SitOptions& o) {
  const FloorXZ c(seat.center.x(), seat.center.z());
  if (seat.kind != Affordance::Kind::Seat)
    throw Error("sit target at " + pt(c) + ": the affordance is a bed top, not a seat");
  if (!(o.backFromFront >= 0) || !(o.approach >= 0) || !(o.maxApproach >= o.approach))
    throw Error("sit target: backFromFront and approach must be ≥ 0 and maxApproach ≥ approach");
  const float h = seat.headingDeg / kDeg;
  const FloorXZ fwd(pm::sin(h), pm::cos(h)), side(pm::cos(h), -pm::sin(h));
  const FloorXZ front = c + fwd * seat.halfDepth;
  SitTarget t;
  t.seated = front - fwd * std::min(o.backFromFront, seat.halfDepth);
  t.headingDeg = seat.headingDeg;
  t.seatHeight = seat.height();
  t.approachHeadingDeg = seat.headingDeg;
  // On the axis first, then sideways offsets (nearest first, alternating sides) up to the half width.
  std::vector<float> offsets = {0.f};
  for (float s = 0.05f; s <= seat.halfWidth + 1e-4f; s += 0.05f) {
    offsets.push_back(s);
    offsets.push_back(-s);
  }
  for (float off : offsets)
    for (float d = o.approach; d <= o.maxApproach + 1e-4f; d += 0.05f) {
      const FloorXZ q = front + fwd * d + side * off;
      if (map.walkableAt(q.x(), q.y())) {
        t.approach = q;
        return t;
      }
    }
  throw Error("sit target: the seat at " + pt(c) + " (facing " + num(seat.headingDeg, "%.0f") +
              "°) has no walkable standing point within " + num(o.maxApproach) + " m in front of it");
}

}  // namespace lm
