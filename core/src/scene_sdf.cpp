// SceneSDF build and lookup. Algorithm in scene_sdf.h; the stages below follow it.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "longmotion/scene_sdf.h"
#include "scene_internal.h"

namespace lm {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

struct Grid {
  int n[3];
  float h;
  Vec3 o;
  size_t count() const { return size_t(n[0]) * size_t(n[1]) * size_t(n[2]); }
  size_t idx(int i, int j, int k) const { return size_t(i) + size_t(n[0]) * (size_t(j) + size_t(n[1]) * size_t(k)); }
  float c(int axis, int t) const { return o[axis] + (float(t) + 0.5f) * h; }
};

struct UnionFind {
  std::vector<int> p;
  int find(int x) {
    while (p[size_t(x)] != x) { p[size_t(x)] = p[size_t(p[size_t(x)])]; x = p[size_t(x)]; }
    return x;
  }
  void unite(int a, int b) {
    a = find(a); b = find(b);
    if (a == b) return;
    if (a < b) std::swap(a, b);
    p[size_t(a)] = b;
  }
};

std::string fmtBytes(double b) {
  char buf[64];
  if (b >= double(1u << 30)) std::snprintf(buf, sizeof buf, "%.2f GiB", b / double(1u << 30));
  else std::snprintf(buf, sizeof buf, "%.0f MiB", b / double(1u << 20));
  return buf;
}

void gridFor(const Vec3& lo, const Vec3& hi, const SdfOptions& o, Grid& g) {
  g.h = o.voxel;
  g.o = lo - Vec3::Constant(o.margin);
  for (int a = 0; a < 3; ++a) {
    double ext = double(hi[a] - lo[a]) + 2.0 * double(o.margin);
    g.n[a] = std::max(2, int(std::ceil(ext / double(o.voxel) - 1e-6)));
  }
}

}  // namespace

float pointTriangleDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* closest) {
  detail::PreparedTri t;
  t.set(a, b, c);
  float v, w;
  float d2 = t.dist2(p.x(), p.y(), p.z(), &v, &w);
  if (closest) *closest = a + v * (b - a) + w * (c - a);
  return std::sqrt(d2);
}

std::size_t SceneSDF::estimateBytes(const Vec3& lo, const Vec3& hi, const SdfOptions& options) {
  Grid g;
  gridFor(lo, hi, options, g);
  // D, closest triangle, EDT argmin/component, EDT distance, votes, flags; + column crossings.
  const double n = double(g.n[0]) * double(g.n[1]) * double(g.n[2]);
  const double bytes = n * 18.0 + 12.0 * (double(g.n[0]) * g.n[1] + double(g.n[1]) * g.n[2] + double(g.n[0]) * g.n[2]) * 4.0;
  return bytes > 1.8e19 ? std::size_t(-1) : std::size_t(bytes);
}

SceneSDF SceneSDF::build(const Scene& scene, const SdfOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  if (scene.faces.rows() == 0) throw Error(scene.source + ": the scene has no triangles (cannot build an SDF)");
  if (!(opt.voxel > 0) || !std::isfinite(opt.voxel)) throw Error(scene.source + ": SDF voxel size must be positive");
  if (!(opt.margin >= 0)) throw Error(scene.source + ": SDF margin must be >= 0");
  Vec3 lo, hi;
  scene.bounds(lo, hi);
  if (!lo.allFinite() || !hi.allFinite()) throw Error(scene.source + ": the scene has non-finite vertices");
  Grid g;
  gridFor(lo, hi, opt, g);
  {
    const std::size_t need = estimateBytes(lo, hi, opt);
    if (need > opt.maxBytes) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%d x %d x %d voxels at %.3g m", g.n[0], g.n[1], g.n[2], double(opt.voxel));
      throw Error(scene.source + ": SDF grid of " + buf + " needs " + fmtBytes(double(need)) + ", over the budget of " +
                  fmtBytes(double(opt.maxBytes)) + " (use a larger voxel or raise the budget)");
    }
  }
  const int threads = std::max(1, opt.threads);
  const int nx = g.n[0], ny = g.n[1], nz = g.n[2];
  const size_t N = g.count();
  const float h = g.h;
  const int F = int(scene.faces.rows());
  const std::vector<detail::PreparedTri> tris = detail::prepareTriangles(scene);
  std::vector<Vec3> normal(static_cast<size_t>(F));  // unnormalized (ab × ac)
  std::vector<float> area(static_cast<size_t>(F));
  for (int f = 0; f < F; ++f) {
    const auto& t = tris[size_t(f)];
    Vec3 n = Vec3(t.bx, t.by, t.bz).cross(Vec3(t.cx, t.cy, t.cz));
    normal[size_t(f)] = n;
    area[size_t(f)] = 0.5f * n.norm();
  }

  SceneSDF out;
  out.voxel_ = h;
  out.origin_ = g.o;
  for (int a = 0; a < 3; ++a) out.dims_[a] = g.n[a];

  // ---------------------------------------------------------------- 1. exact narrow band
  std::vector<float> D(N, kInf);      // squared, then distance
  std::vector<int> T(N, -1);          // closest triangle
  const float band = float(opt.bandVoxels) * h;
  detail::parallelFor(nz, threads, [&](int kb, int ke, int) {
    for (int f = 0; f < F; ++f) {
      const auto& t = tris[size_t(f)];
      const float x0 = std::min({t.ax, t.ax + t.bx, t.ax + t.cx}), x1 = std::max({t.ax, t.ax + t.bx, t.ax + t.cx});
      const float y0 = std::min({t.ay, t.ay + t.by, t.ay + t.cy}), y1 = std::max({t.ay, t.ay + t.by, t.ay + t.cy});
      const float z0 = std::min({t.az, t.az + t.bz, t.az + t.cz}), z1 = std::max({t.az, t.az + t.bz, t.az + t.cz});
      auto lowIdx = [&](float v, int a) { return std::max(0, int(std::ceil((v - band - g.o[a]) / h - 0.5f))); };
      auto highIdx = [&](float v, int a) { return std::min(g.n[a] - 1, int(std::floor((v + band - g.o[a]) / h - 0.5f))); };
      const int k0 = std::max(kb, lowIdx(z0, 2)), k1 = std::min(ke - 1, highIdx(z1, 2));
      if (k0 > k1) continue;
      const int i0 = lowIdx(x0, 0), i1 = highIdx(x1, 0), j0 = lowIdx(y0, 1), j1 = highIdx(y1, 1);
      const Vec3 nrm = normal[size_t(f)] / (2.0f * std::max(area[size_t(f)], 1e-30f));
      const float band2 = band * band;
      for (int k = k0; k <= k1; ++k) {
        const float pz = g.c(2, k);
        for (int j = j0; j <= j1; ++j) {
          const float py = g.c(1, j);
          // Restrict i to the slab |n·(p − a)| ≤ band along the row.
          const float cst = nrm.y() * (py - t.ay) + nrm.z() * (pz - t.az) - nrm.x() * t.ax;
          int ia = i0, ib = i1;
          if (std::fabs(nrm.x()) > 1e-6f) {
            float xa = (-band - cst) / nrm.x(), xb = (band - cst) / nrm.x();
            if (xa > xb) std::swap(xa, xb);
            ia = std::max(ia, int(std::ceil((xa - g.o[0]) / h - 0.5f)));
            ib = std::min(ib, int(std::floor((xb - g.o[0]) / h - 0.5f)));
          } else if (std::fabs(cst + nrm.x() * t.ax) > band) {
            continue;
          }
          size_t id = g.idx(ia, j, k);
          for (int i = ia; i <= ib; ++i, ++id) {
            const float d2 = t.dist2(g.c(0, i), py, pz);
            if (d2 < D[id] && d2 <= band2) { D[id] = d2; T[id] = f; }
          }
        }
      }
    }
  });

  // ---------------------------------------------------------------- 2. far field (EDT of seeds)
  std::vector<float> G(N);
  std::vector<int> S(N);
  const float seedR = 0.87f * h;
  {
    const float seedR2 = seedR * seedR;
    // Pass x (binary seeds): nearest seed along the row.
    detail::parallelFor(ny * nz, threads, [&](int rb, int re, int) {
      for (int r = rb; r < re; ++r) {
        const size_t base = size_t(r) * size_t(nx);
        int last = -1;
        for (int i = 0; i < nx; ++i) {
          if (D[base + size_t(i)] <= seedR2) last = i;
          G[base + size_t(i)] = last < 0 ? kInf : float(i - last) * float(i - last);
          S[base + size_t(i)] = last < 0 ? -1 : int(base) + last;
        }
        last = -1;
        for (int i = nx - 1; i >= 0; --i) {
          if (D[base + size_t(i)] <= seedR2) last = i;
          if (last >= 0) {
            const float d = float(last - i) * float(last - i);
            if (d < G[base + size_t(i)]) { G[base + size_t(i)] = d; S[base + size_t(i)] = int(base) + last; }
          }
        }
      }
    });
    // Passes y and z: lower envelope of parabolas.
    auto pass = [&](int axis) {
      const int n = g.n[axis];
      const int o1 = axis == 1 ? 2 : 1;  // the outer non-x axis
      const size_t stride = axis == 1 ? size_t(nx) : size_t(nx) * size_t(ny);
      detail::parallelFor(g.n[o1], threads, [&](int b, int e, int) {
        std::vector<float> f(static_cast<size_t>(n)), d(static_cast<size_t>(n)), z(size_t(n) + 1);
        std::vector<int> arg(static_cast<size_t>(n)), v(static_cast<size_t>(n)), s(static_cast<size_t>(n));
        for (int q = b; q < e; ++q) {
          for (int i = 0; i < nx; ++i) {
            const size_t base = axis == 1 ? g.idx(i, 0, q) : g.idx(i, q, 0);
            bool any = false;
            for (int t = 0; t < n; ++t) {
              f[size_t(t)] = G[base + stride * size_t(t)];
              s[size_t(t)] = S[base + stride * size_t(t)];
              any |= f[size_t(t)] < kInf;
            }
            if (!any) continue;
            detail::edt1d(f.data(), n, d.data(), arg.data(), v.data(), z.data());
            for (int t = 0; t < n; ++t) {
              G[base + stride * size_t(t)] = d[size_t(t)];
              S[base + stride * size_t(t)] = arg[size_t(t)] < 0 ? -1 : s[size_t(arg[size_t(t)])];
            }
          }
        }
      });
    };
    pass(1);
    pass(2);
  }
  // Distances: band values are exact within `band`; elsewhere use the nearest seed's triangle.
  detail::parallelFor(nz, threads, [&](int kb, int ke, int) {
    for (int k = kb; k < ke; ++k)
      for (int j = 0; j < ny; ++j) {
        size_t id = g.idx(0, j, k);
        for (int i = 0; i < nx; ++i, ++id) {
          if (D[id] < kInf) { D[id] = std::sqrt(D[id]); continue; }
          const int s = S[id];
          const int f = s >= 0 ? T[size_t(s)] : -1;
          if (f < 0) continue;
          D[id] = std::sqrt(tris[size_t(f)].dist2(g.c(0, i), g.c(1, j), g.c(2, k)));
          T[id] = f;  // seeds (band voxels) are never written here, so readers see stable values
        }
      }
  });
  G.clear();
  G.shrink_to_fit();

  // ---------------------------------------------------------------- 3. room rule
  // Floor: the lowest level (within 0.15 m of the bottom) holding ≥ 50 % of a footprint of at
  // least 2 m² in upward-facing area.
  bool room = false;
  float floorY = lo.y();
  {
    const float bin = 0.01f;
    const int nb = 52;
    std::vector<double> up(nb, 0.0), upY(nb, 0.0);
    for (int f = 0; f < F; ++f) {
      if (area[size_t(f)] <= 0) continue;
      const float ny_ = normal[size_t(f)].y() / (2.0f * area[size_t(f)]);
      if (ny_ < 0.95f) continue;
      const auto& t = tris[size_t(f)];
      const float cy = t.ay + (t.by + t.cy) / 3.0f;
      const int b = int((cy - lo.y()) / bin);
      if (b < 0 || b >= nb) continue;
      up[size_t(b)] += area[size_t(f)];
      upY[size_t(b)] += double(area[size_t(f)]) * cy;
    }
    const double foot = double(hi.x() - lo.x()) * double(hi.z() - lo.z());
    for (int b = 0; b + 2 < nb && foot > 0; ++b) {
      const double a = up[size_t(b)] + up[size_t(b + 1)] + up[size_t(b + 2)];
      if (a >= 0.5 * foot && foot >= 2.0 && float(b) * bin <= 0.15f) {
        room = true;
        floorY = float((upY[size_t(b)] + upY[size_t(b + 1)] + upY[size_t(b + 2)]) / a);
        break;
      }
    }
  }
  if (opt.room == SdfOptions::Room::Yes) room = true;
  if (opt.room == SdfOptions::Room::No) room = false;
  std::vector<unsigned char> foot;
  if (room) {
    foot.assign(size_t(nx) * size_t(nz), 0);
    for (int f = 0; f < F; ++f) {
      if (area[size_t(f)] <= 0) continue;
      if (normal[size_t(f)].y() / (2.0f * area[size_t(f)]) < 0.95f) continue;
      const auto& t = tris[size_t(f)];
      const float ys[3] = {t.ay, t.ay + t.by, t.ay + t.cy};
      if (std::fabs(ys[0] - floorY) > 0.03f || std::fabs(ys[1] - floorY) > 0.03f || std::fabs(ys[2] - floorY) > 0.03f) continue;
      const float X[3] = {t.ax, t.ax + t.bx, t.ax + t.cx}, Z[3] = {t.az, t.az + t.bz, t.az + t.cz};
      const int i0 = std::max(0, int(std::ceil((std::min({X[0], X[1], X[2]}) - g.o.x()) / h - 0.5f)));
      const int i1 = std::min(nx - 1, int(std::floor((std::max({X[0], X[1], X[2]}) - g.o.x()) / h - 0.5f)));
      const int k0 = std::max(0, int(std::ceil((std::min({Z[0], Z[1], Z[2]}) - g.o.z()) / h - 0.5f)));
      const int k1 = std::min(nz - 1, int(std::floor((std::max({Z[0], Z[1], Z[2]}) - g.o.z()) / h - 0.5f)));
      for (int k = k0; k <= k1; ++k)
        for (int i = i0; i <= i1; ++i) {
          const float px = g.c(0, i), pz = g.c(2, k);
          float e[3];
          for (int q = 0; q < 3; ++q) {
            const int r = (q + 1) % 3;
            e[q] = (X[r] - X[q]) * (pz - Z[q]) - (Z[r] - Z[q]) * (px - X[q]);
          }
          if ((e[0] >= 0 && e[1] >= 0 && e[2] >= 0) || (e[0] <= 0 && e[1] <= 0 && e[2] <= 0))
            foot[size_t(i) + size_t(nx) * size_t(k)] = 1;
        }
    }
    // Fill holes: everything not reachable from the border over non-floor columns is footprint.
    std::vector<unsigned char> outside(foot.size(), 0);
    std::vector<int> stack;
    auto push = [&](int i, int k) {
      const size_t c = size_t(i) + size_t(nx) * size_t(k);
      if (foot[c] || outside[c]) return;
      outside[c] = 1;
      stack.push_back(int(c));
    };
    for (int i = 0; i < nx; ++i) { push(i, 0); push(i, nz - 1); }
    for (int k = 0; k < nz; ++k) { push(0, k); push(nx - 1, k); }
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      const int i = c % nx, k = c / nx;
      if (i > 0) push(i - 1, k);
      if (i + 1 < nx) push(i + 1, k);
      if (k > 0) push(i, k - 1);
      if (k + 1 < nz) push(i, k + 1);
    }
    for (size_t c = 0; c < foot.size(); ++c) foot[c] = outside[c] ? 0 : 1;
  }
  // Voxel classes: 0 free, 1 barrier (within half a voxel of the surface), 2 rule-solid.
  std::vector<unsigned char> cls(N, 0);
  const float barrier = 0.5f * h * 1.0001f;
  detail::parallelFor(nz, threads, [&](int kb, int ke, int) {
    for (int k = kb; k < ke; ++k)
      for (int j = 0; j < ny; ++j) {
        const bool below = room && g.c(1, j) < floorY;
        size_t id = g.idx(0, j, k);
        for (int i = 0; i < nx; ++i, ++id) {
          if (room && (below || !foot[size_t(i) + size_t(nx) * size_t(k)])) cls[id] = 2;
          else if (D[id] <= barrier) cls[id] = 1;
        }
      }
  });

  // ---------------------------------------------------------------- 4. regions (runs along x + union-find)
  struct Run { int row, i0, i1; };
  std::vector<Run> runs;
  std::vector<int> rowStart(size_t(ny) * size_t(nz) + 1, 0);
  for (int r = 0; r < ny * nz; ++r) {
    rowStart[size_t(r)] = int(runs.size());
    const size_t base = size_t(r) * size_t(nx);
    int i = 0;
    while (i < nx) {
      while (i < nx && cls[base + size_t(i)] != 0) ++i;
      if (i >= nx) break;
      const int s = i;
      while (i < nx && cls[base + size_t(i)] == 0) ++i;
      runs.push_back({r, s, i});
    }
  }
  rowStart[size_t(ny) * size_t(nz)] = int(runs.size());
  UnionFind uf;
  uf.p.resize(runs.size());
  std::iota(uf.p.begin(), uf.p.end(), 0);
  auto link = [&](int ra, int rb) {  // overlapping runs of two rows
    int a = rowStart[size_t(ra)], ae = rowStart[size_t(ra) + 1];
    int b = rowStart[size_t(rb)], be = rowStart[size_t(rb) + 1];
    while (a < ae && b < be) {
      const Run& A = runs[size_t(a)];
      const Run& B = runs[size_t(b)];
      if (A.i0 < B.i1 && B.i0 < A.i1) uf.unite(a, b);
      if (A.i1 < B.i1) ++a; else ++b;
    }
  };
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j) {
      const int r = j + ny * k;
      if (j > 0) link(r, r - 1);
      if (k > 0) link(r, r - ny);
    }
  std::vector<int> compOfRun(runs.size());
  int ncomp = 0;
  {
    std::vector<int> rootId(runs.size(), -1);
    for (size_t r = 0; r < runs.size(); ++r) {
      const int root = uf.find(int(r));
      if (rootId[size_t(root)] < 0) rootId[size_t(root)] = ncomp++;
      compOfRun[r] = rootId[size_t(root)];
    }
  }
  // S now holds the region id of free voxels, -1 otherwise.
  std::fill(S.begin(), S.end(), -1);
  std::vector<char> compBoundary(static_cast<size_t>(ncomp), 0);
  for (size_t r = 0; r < runs.size(); ++r) {
    const Run& R = runs[r];
    const int j = R.row % ny, k = R.row / ny;
    const size_t base = size_t(R.row) * size_t(nx);
    for (int i = R.i0; i < R.i1; ++i) S[base + size_t(i)] = compOfRun[r];
    if (R.i0 == 0 || R.i1 == nx || j == 0 || j == ny - 1 || k == 0 || k == nz - 1) compBoundary[size_t(compOfRun[r])] = 1;
  }

  // ---------------------------------------------------------------- 5. axis-ray votes
  std::vector<unsigned char> votes(N, 0);  // low nibble: inside votes, high nibble: outside votes
  for (int axis = 0; axis < 3; ++axis) {
    const int ua = axis == 0 ? 1 : 0, va = axis == 2 ? 1 : 2;  // line coordinates
    const int nu = g.n[ua], nv = g.n[va], nl = nu * nv;
    struct Hit { int line; float depth; float facing; };
    std::vector<Hit> hits;
    for (int f = 0; f < F; ++f) {
      const float na = normal[size_t(f)][axis];
      if (std::fabs(na) <= 1e-12f) continue;
      const auto& t = tris[size_t(f)];
      const Vec3 A(t.ax, t.ay, t.az), B = A + Vec3(t.bx, t.by, t.bz), C = A + Vec3(t.cx, t.cy, t.cz);
      const float U[3] = {A[ua], B[ua], C[ua]}, V[3] = {A[va], B[va], C[va]};
      const int u0 = std::max(0, int(std::ceil((std::min({U[0], U[1], U[2]}) - g.o[ua]) / h - 0.5f)));
      const int u1 = std::min(nu - 1, int(std::floor((std::max({U[0], U[1], U[2]}) - g.o[ua]) / h - 0.5f)));
      const int v0 = std::max(0, int(std::ceil((std::min({V[0], V[1], V[2]}) - g.o[va]) / h - 0.5f)));
      const int v1 = std::min(nv - 1, int(std::floor((std::max({V[0], V[1], V[2]}) - g.o[va]) / h - 0.5f)));
      const Vec3& n = normal[size_t(f)];
      for (int vi = v0; vi <= v1; ++vi)
        for (int ui = u0; ui <= u1; ++ui) {
          const float pu = g.c(ua, ui), pv = g.c(va, vi);
          float e[3];
          for (int q = 0; q < 3; ++q) {
            const int r = (q + 1) % 3;
            e[q] = (U[r] - U[q]) * (pv - V[q]) - (V[r] - V[q]) * (pu - U[q]);
          }
          if (!((e[0] >= 0 && e[1] >= 0 && e[2] >= 0) || (e[0] <= 0 && e[1] <= 0 && e[2] <= 0))) continue;
          const float depth = A[axis] - (n[ua] * (pu - A[ua]) + n[va] * (pv - A[va])) / n[axis];
          hits.push_back({ui + nu * vi, depth, na});
        }
    }
    // Bucket by line.
    std::vector<int> start(size_t(nl) + 1, 0);
    for (auto& x : hits) start[size_t(x.line) + 1]++;
    for (int l = 0; l < nl; ++l) start[size_t(l) + 1] += start[size_t(l)];
    std::vector<std::pair<float, float>> sorted(hits.size());
    {
      std::vector<int> fill(start.begin(), start.end() - 1);
      for (auto& x : hits) sorted[size_t(fill[size_t(x.line)]++)] = {x.depth, x.facing};
    }
    hits.clear();
    hits.shrink_to_fit();
    const int na_ = g.n[axis];
    const size_t stride = axis == 0 ? 1 : axis == 1 ? size_t(nx) : size_t(nx) * size_t(ny);
    detail::parallelFor(nl, threads, [&](int lb, int le, int) {
      for (int l = lb; l < le; ++l) {
        const int ui = l % nu, vi = l / nu;
        int ijk[3];
        ijk[ua] = ui; ijk[va] = vi; ijk[axis] = 0;
        const size_t base = g.idx(ijk[0], ijk[1], ijk[2]);
        auto b = sorted.begin() + start[size_t(l)], e = sorted.begin() + start[size_t(l) + 1];
        std::sort(b, e);
        const int m = int(e - b);
        int p = 0;  // crossings with depth < position
        for (int t = 0; t < na_; ++t) {
          const size_t id = base + stride * size_t(t);
          const float pos = g.c(axis, t);
          while (p < m && (b + p)->first < pos) ++p;
          if (S[id] < 0) continue;
          int in = 0, outv = 0;
          if (p < m) { if ((b + p)->second > 0) ++in; else ++outv; }           // ray +axis
          if (p > 0) { if ((b + p - 1)->second < 0) ++in; else ++outv; }       // ray −axis
          votes[id] = static_cast<unsigned char>(votes[id] + in + (outv << 4));
        }
      }
    });
  }

  // ---------------------------------------------------------------- 6. labels
  std::vector<long long> cin(static_cast<size_t>(ncomp), 0), cout_(static_cast<size_t>(ncomp), 0);
  for (size_t id = 0; id < N; ++id)
    if (S[id] >= 0) { cin[size_t(S[id])] += votes[id] & 15; cout_[size_t(S[id])] += votes[id] >> 4; }
  std::vector<char> compInside(static_cast<size_t>(ncomp), 0);
  for (int c = 0; c < ncomp; ++c) {
    compInside[size_t(c)] = cin[size_t(c)] > cout_[size_t(c)];
    if (!room && compBoundary[size_t(c)]) compInside[size_t(c)] = 0;
  }
  // inside[id]: 1 inside, 0 outside (free voxels and rule voxels now; barrier voxels below).
  std::vector<unsigned char>& inside = votes;  // reuse: votes are consumed voxel by voxel
  // Per-triangle side tallies from labelled free voxels in the band.
  std::vector<int> tally(size_t(F) * 4, 0);  // [side+ out, side+ in, side- out, side- in]
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j) {
      size_t id = g.idx(0, j, k);
      for (int i = 0; i < nx; ++i, ++id) {
        if (cls[id] == 2) { inside[id] = 1; continue; }
        if (cls[id] == 1) { inside[id] = 0; continue; }
        const int vin = votes[id] & 15, vout = votes[id] >> 4;
        unsigned char lab = compInside[size_t(S[id])];
        if (vin >= 4 && vout <= 1) lab = 1;
        inside[id] = lab;
        if (D[id] <= band && T[id] >= 0) {
          const int f = T[id];
          const auto& t = tris[size_t(f)];
          const Vec3& n = normal[size_t(f)];
          const float side = n.x() * (g.c(0, i) - t.ax) + n.y() * (g.c(1, j) - t.ay) + n.z() * (g.c(2, k) - t.az);
          tally[size_t(f) * 4 + (side >= 0 ? 0 : 2) + lab]++;
        }
      }
    }
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j) {
      size_t id = g.idx(0, j, k);
      for (int i = 0; i < nx; ++i, ++id) {
        if (cls[id] != 1) continue;
        const int f = T[id];
        if (f < 0) continue;
        const auto& t = tris[size_t(f)];
        const Vec3& n = normal[size_t(f)];
        const float side = n.x() * (g.c(0, i) - t.ax) + n.y() * (g.c(1, j) - t.ay) + n.z() * (g.c(2, k) - t.az);
        const int* ty = &tally[size_t(f) * 4];
        const int so = side >= 0 ? 0 : 2, oo = 2 - so;
        unsigned char lab;
        if (ty[so] + ty[so + 1] > 0) lab = ty[so + 1] > ty[so];
        else if (ty[oo] + ty[oo + 1] > 0) lab = !(ty[oo + 1] > ty[oo]);
        else lab = side < 0;
        inside[id] = lab;
      }
    }
  for (size_t id = 0; id < N; ++id) if (inside[id]) D[id] = -D[id];

  out.data_ = std::move(D);
  out.room_ = room;
  out.floorY_ = floorY;
  out.footprint_ = std::move(foot);
  out.buildSeconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

float SceneSDF::distance(const Vec3& p) const {
  Vec3 g;
  return distance(p, g);
}

float SceneSDF::distance(const Vec3& p, Vec3& grad) const {
  if (data_.empty()) { grad.setZero(); return std::numeric_limits<float>::infinity(); }
  const float inv = 1.0f / voxel_;
  float fr[3];
  int i0[3];
  float outside2 = 0;
  Vec3 outDir = Vec3::Zero();
  for (int a = 0; a < 3; ++a) {
    float x = (p[a] - origin_[a]) * inv - 0.5f;
    const float hiU = float(dims_[a] - 1);
    float c = x;
    if (c < 0) c = 0;
    if (c > hiU) c = hiU;
    if (c != x) { const float d = (x - c) * voxel_; outside2 += d * d; outDir[a] = d; }
    if (!(c == c)) c = 0;  // NaN guard
    int i = int(c);
    if (i > dims_[a] - 2) i = dims_[a] - 2;
    i0[a] = i;
    fr[a] = c - float(i);
  }
  const size_t sx = 1, sy = size_t(dims_[0]), sz = size_t(dims_[0]) * size_t(dims_[1]);
  const size_t b = size_t(i0[0]) + sy * size_t(i0[1]) + sz * size_t(i0[2]);
  const float c000 = data_[b], c100 = data_[b + sx], c010 = data_[b + sy], c110 = data_[b + sx + sy];
  const float c001 = data_[b + sz], c101 = data_[b + sx + sz], c011 = data_[b + sy + sz], c111 = data_[b + sx + sy + sz];
  const float fx = fr[0], fy = fr[1], fz = fr[2];
  const float c00 = c000 + (c100 - c000) * fx, c10 = c010 + (c110 - c010) * fx;
  const float c01 = c001 + (c101 - c001) * fx, c11 = c011 + (c111 - c011) * fx;
  const float c0 = c00 + (c10 - c00) * fy, c1 = c01 + (c11 - c01) * fy;
  float v = c0 + (c1 - c0) * fz;
  const float dx0 = (c100 - c000) + ((c110 - c010) - (c100 - c000)) * fy;
  const float dx1 = (c101 - c001) + ((c111 - c011) - (c101 - c001)) * fy;
  grad.x() = (dx0 + (dx1 - dx0) * fz) * inv;
  grad.y() = ((c10 - c00) + ((c11 - c01) - (c10 - c00)) * fz) * inv;
  grad.z() = (c1 - c0) * inv;
  if (outside2 > 0) {
    const float d = std::sqrt(outside2);
    const float s = v >= 0 ? 1.0f : -1.0f;
    v += s * d;
    for (int a = 0; a < 3; ++a) if (outDir[a] != 0) grad[a] = s * outDir[a] / d;
  }
  return v;
}

}  // namespace lm
