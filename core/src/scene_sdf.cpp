// SceneSDF build and lookup. Algorithm in scene_sdf.h; the stages below follow it.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <numeric>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#if defined(__linux__) && !defined(__EMSCRIPTEN__)
#include <sys/mman.h>
#endif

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

/// Uninitialized big array; on Linux 2 MiB-aligned with transparent huge pages requested (page
/// faults dominate first touch of ~100 MB buffers on VMs).
template <class V>
struct Buf {
  V* p = nullptr;
  explicit Buf(size_t n) {
    size_t bytes = std::max<size_t>(1, n * sizeof(V));
    void* q = nullptr;
#if defined(__linux__) && !defined(__EMSCRIPTEN__)
    const size_t A = size_t(2) << 20;
    if (bytes >= A) {
      bytes = (bytes + A - 1) / A * A;
      if (posix_memalign(&q, A, bytes) != 0) q = nullptr;
      if (q) madvise(q, bytes, MADV_HUGEPAGE);
    } else {
      q = std::malloc(bytes);
    }
#else
    q = std::malloc(bytes);
#endif
    if (!q) throw std::bad_alloc();
    p = static_cast<V*>(q);
  }
  ~Buf() { std::free(p); }
  Buf(const Buf&) = delete;
  Buf& operator=(const Buf&) = delete;
  V& operator[](size_t i) { return p[i]; }
  const V& operator[](size_t i) const { return p[i]; }
  V* release() { V* q = p; p = nullptr; return q; }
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
  // D, closest triangle, nearest seed / region id, votes, classes; + column crossings.
  const double n = double(g.n[0]) * double(g.n[1]) * double(g.n[2]);
  const double bytes = n * 14.0 + 12.0 * (double(g.n[0]) * g.n[1] + double(g.n[1]) * g.n[2] + double(g.n[0]) * g.n[2]) * 4.0;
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
  if (g.n[0] > 2047 || g.n[1] > 1023 || g.n[2] > 2047) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%d x %d x %d voxels", g.n[0], g.n[1], g.n[2]);
    throw Error(scene.source + ": SDF grid of " + buf + " exceeds 2047 x 1023 x 2047 (use a larger voxel)");
  }
  const int threads = std::max(1, opt.threads);
  const bool profile = std::getenv("LM_SDF_PROFILE") != nullptr;
  auto cpuNow = [] { return double(std::clock()) / CLOCKS_PER_SEC; };
  auto tick = [&, last = t0, lastCpu = cpuNow()](const char* what) mutable {
    if (!profile) return;
    auto now = std::chrono::steady_clock::now();
    const double c = cpuNow();
    std::fprintf(stderr, "sdf %-10s wall %.3f s  cpu %.3f s\n", what, std::chrono::duration<double>(now - last).count(), c - lastCpu);
    last = now;
    lastCpu = c;
  };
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

  // Voxel-centre coordinates (the values g.c() gives; hoisted out of the inner loops).
  std::vector<float> cxs(static_cast<size_t>(nx));
  for (int i = 0; i < nx; ++i) cxs[size_t(i)] = g.c(0, i);
  const float* cx = cxs.data();

  // ---------------------------------------------------------------- 1. exact narrow band
  Buf<float> D(N);  // squared, then distance
  Buf<int> T(N);    // closest triangle
  detail::parallelFor(nz, threads, [&](int kb, int ke, int) {
    const size_t a = size_t(kb) * size_t(nx) * size_t(ny), b = size_t(ke) * size_t(nx) * size_t(ny);
    std::fill(D.p + a, D.p + b, kInf);
    std::fill(T.p + a, T.p + b, -1);
  });
  const float band = std::max(1.0f, opt.bandVoxels) * h;
  tick("alloc");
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
      // Bounding sphere (centroid) grown by the band: trims the box corners for small triangles.
      const float scx = t.ax + (t.bx + t.cx) / 3.0f, scy = t.ay + (t.by + t.cy) / 3.0f, scz = t.az + (t.bz + t.cz) / 3.0f;
      float sr2 = 0;
      for (int q = 0; q < 3; ++q) {
        const float vx = t.ax + (q == 1 ? t.bx : q == 2 ? t.cx : 0) - scx;
        const float vy = t.ay + (q == 1 ? t.by : q == 2 ? t.cy : 0) - scy;
        const float vz = t.az + (q == 1 ? t.bz : q == 2 ? t.cz : 0) - scz;
        sr2 = std::max(sr2, vx * vx + vy * vy + vz * vz);
      }
      const float sR = std::sqrt(sr2) + band, sR2 = sR * sR;
      for (int k = k0; k <= k1; ++k) {
        const float pz = g.c(2, k);
        for (int j = j0; j <= j1; ++j) {
          const float py = g.c(1, j);
          const float ryz = (py - scy) * (py - scy) + (pz - scz) * (pz - scz);
          if (ryz > sR2) continue;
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
          {
            const float half = std::sqrt(sR2 - ryz);
            ia = std::max(ia, int(std::ceil((scx - half - g.o[0]) / h - 0.5f)));
            ib = std::min(ib, int(std::floor((scx + half - g.o[0]) / h - 0.5f)));
          }
          if (ia > ib) continue;
          size_t id = g.idx(ia, j, k);
          for (int i = ia; i <= ib; ++i, ++id) {
            const float d2 = t.dist2(cx[i], py, pz);
            if (d2 < D[id] && d2 <= band2) { D[id] = d2; T[id] = f; }
          }
        }
      }
    }
  });

  tick("band");
  // ---------------------------------------------------------------- 2. far field (EDT of seeds)
  // S holds, per voxel, the grid coordinates of its nearest seed packed as i | j << 11 | k << 21
  // (kNoSeed when none yet); squared distances are recomputed from them, so no distance buffer.
  constexpr uint32_t kNoSeed = 0xffffffffu;
  Buf<int> S(N);
  uint32_t* P = reinterpret_cast<uint32_t*>(S.p);
  const float seedR = 0.87f * h;
  {
    const float seedR2 = seedR * seedR;
    // Pass x (binary seeds): nearest seed along the row.
    detail::parallelFor(ny * nz, threads, [&](int rb, int re, int) {
      for (int r = rb; r < re; ++r) {
        const size_t base = size_t(r) * size_t(nx);
        const uint32_t jk = uint32_t(r % ny) << 11 | uint32_t(r / ny) << 21;
        int last = -1;
        for (int i = 0; i < nx; ++i) {
          if (D[base + size_t(i)] <= seedR2) last = i;
          P[base + size_t(i)] = last < 0 ? kNoSeed : (jk | uint32_t(last));
        }
        last = -1;
        for (int i = nx - 1; i >= 0; --i) {
          if (D[base + size_t(i)] <= seedR2) last = i;
          if (last < 0) continue;
          const uint32_t cur = P[base + size_t(i)];
          if (cur == kNoSeed || (last - i) < (i - int(cur & 2047u))) P[base + size_t(i)] = jk | uint32_t(last);
        }
      }
    });
    // Passes y and z: lower envelope of parabolas (Felzenszwalb & Huttenlocher).
    auto pass = [&](int axis) {
      const int n = g.n[axis];
      const int o1 = axis == 1 ? 2 : 1;  // the outer non-x axis
      const size_t stride = axis == 1 ? size_t(nx) : size_t(nx) * size_t(ny);
      detail::parallelFor(g.n[o1], threads, [&](int b, int e, int) {
        std::vector<float> f(static_cast<size_t>(n)), z(static_cast<size_t>(n) + 1);
        std::vector<int> v(static_cast<size_t>(n));
        std::vector<uint32_t> sv(static_cast<size_t>(n));
        for (int q = b; q < e; ++q) {
          for (int i = 0; i < nx; ++i) {
            const size_t base = axis == 1 ? g.idx(i, 0, q) : g.idx(i, q, 0);
            bool any = false;
            for (int t = 0; t < n; ++t) {
              const uint32_t c = P[base + stride * size_t(t)];
              sv[size_t(t)] = c;
              if (c == kNoSeed) { f[size_t(t)] = kInf; continue; }
              const float dx = float(i - int(c & 2047u)), ft = float(t) * float(t);
              if (axis == 1) f[size_t(t)] = dx * dx + ft;
              else { const float dy = float(q - int((c >> 11) & 1023u)); f[size_t(t)] = (dx * dx + dy * dy) + ft; }
              any = true;
            }
            if (!any) continue;
            detail::edt1dPayload(f.data(), n, sv.data(), kNoSeed, P + base, stride, v.data(), z.data());
          }
        }
      });
    };
    tick("edt-x");
    pass(1);
    tick("edt-y");
    pass(2);
  }
  tick("edt");
  // Distances: band values are exact within `band`; elsewhere use the nearest seed's triangle.
  detail::parallelFor(nz, threads, [&](int kb, int ke, int) {
    float* const Dp = D.p;
    const int* const Tp = T.p;
    const detail::PreparedTri* const tp = tris.data();
    const size_t sy = size_t(nx), sz = size_t(nx) * size_t(ny);
    for (int k = kb; k < ke; ++k) {
      const float pz = g.c(2, k);
      for (int j = 0; j < ny; ++j) {
        const float py = g.c(1, j);
        size_t id = g.idx(0, j, k);
        for (int i = 0; i < nx; ++i, ++id) {
          if (Dp[id] < kInf) { Dp[id] = std::sqrt(Dp[id]); continue; }
          const uint32_t c = P[id];
          if (c == kNoSeed) continue;
          const int f = Tp[size_t(c & 2047u) + sy * size_t((c >> 11) & 1023u) + sz * size_t(c >> 21)];
          if (f < 0) continue;
          Dp[id] = std::sqrt(tp[size_t(f)].dist2(cx[i], py, pz));
          // T stays −1 here: only band voxels (seeds among them) need their closest triangle.
        }
      }
    }
  });
  tick("farfield");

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
    // The footprint's edge is a wall even where the mesh has none (doorways, windows, open tops):
    // above the floor, distances are capped by the horizontal distance to that edge, so the field
    // stays continuous where the room rule flips the sign.
    std::vector<float> edge(foot.size(), kInf);
    {
      const int L = std::max(nx, nz);
      std::vector<float> f(static_cast<size_t>(L)), d(static_cast<size_t>(L)), z(static_cast<size_t>(L) + 1);
      std::vector<int> arg(static_cast<size_t>(L)), v(static_cast<size_t>(L));
      for (int cls2 = 0; cls2 < 2; ++cls2) {  // distance to the nearest column of the other class
        std::vector<float> G(foot.size());
        for (int k = 0; k < nz; ++k) {
          for (int i = 0; i < nx; ++i) f[size_t(i)] = foot[size_t(i) + size_t(nx) * size_t(k)] != cls2 ? 0.0f : kInf;
          detail::edt1d(f.data(), nx, d.data(), arg.data(), v.data(), z.data());
          for (int i = 0; i < nx; ++i) G[size_t(i) + size_t(nx) * size_t(k)] = d[size_t(i)];
        }
        for (int i = 0; i < nx; ++i) {
          for (int k = 0; k < nz; ++k) f[size_t(k)] = G[size_t(i) + size_t(nx) * size_t(k)];
          detail::edt1d(f.data(), nz, d.data(), arg.data(), v.data(), z.data());
          for (int k = 0; k < nz; ++k) {
            const size_t c = size_t(i) + size_t(nx) * size_t(k);
            if (foot[c] == cls2 && d[size_t(k)] < kInf) edge[c] = std::max(0.0f, std::sqrt(d[size_t(k)]) - 0.5f) * h;
          }
        }
      }
    }
    detail::parallelFor(nz, threads, [&](int kb, int ke, int) {
      for (int k = kb; k < ke; ++k)
        for (int j = 0; j < ny; ++j) {
          if (g.c(1, j) < floorY) continue;
          size_t id = g.idx(0, j, k);
          for (int i = 0; i < nx; ++i, ++id) {
            const float e = edge[size_t(i) + size_t(nx) * size_t(k)];
            if (e < D[id]) {  // never a barrier voxel, and no mesh triangle is the closest
              D[id] = std::max(e, 0.5f * h * 1.001f);
              T[id] = -1;
            }
          }
        }
    });
  }
  // Voxel classes: 0 free, 1 barrier (within half a voxel of the surface), 2 rule-solid.
  Buf<unsigned char> cls(N);
  std::memset(cls.p, 0, N);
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

  tick("room");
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
  std::fill(S.p, S.p + N, -1);
  std::vector<char> compBoundary(static_cast<size_t>(ncomp), 0);
  for (size_t r = 0; r < runs.size(); ++r) {
    const Run& R = runs[r];
    const int j = R.row % ny, k = R.row / ny;
    const size_t base = size_t(R.row) * size_t(nx);
    for (int i = R.i0; i < R.i1; ++i) S[base + size_t(i)] = compOfRun[r];
    if (R.i0 == 0 || R.i1 == nx || j == 0 || j == ny - 1 || k == 0 || k == nz - 1) compBoundary[size_t(compOfRun[r])] = 1;
  }

  tick("regions");
  // ---------------------------------------------------------------- 5. axis-ray votes
  Buf<unsigned char> votes(N);  // low nibble: inside votes, high nibble: outside votes
  std::memset(votes.p, 0, N);
  for (int axis = 0; axis < 3; ++axis) {
    const int ua = axis == 0 ? 1 : 0, va = axis == 2 ? 1 : 2;  // line coordinates
    const int nu = g.n[ua], nv = g.n[va], nl = nu * nv;
    struct Hit { int line; float depth; float facing; };
    // Hits per worker over contiguous triangle chunks, concatenated in worker order: the same
    // sequence as one pass over all triangles.
    const int hw = std::max(1, std::min(threads, F));
    std::vector<std::vector<Hit>> parts(static_cast<size_t>(hw));
    detail::parallelFor(F, hw, [&](int fb, int fe, int w) {
    std::vector<Hit>& hits = parts[size_t(w)];
    for (int f = fb; f < fe; ++f) {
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
    });
    std::vector<Hit> hits = std::move(parts[0]);
    for (int w = 1; w < hw; ++w) hits.insert(hits.end(), parts[size_t(w)].begin(), parts[size_t(w)].end());
    parts.clear();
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
        // Merge crossings at the same depth (shared faces of touching parts, duplicate hits on
        // shared edges): keep one with the net facing, drop pairs that cancel (the ray leaves one
        // solid and enters another, or grazes).
        {
          auto w = b;
          for (auto r = b; r != e;) {
            auto q = r;
            int net = 0;
            bool dupSame = true;
            while (q != e && q->first - r->first <= 1e-5f) {
              net += q->second > 0 ? 1 : -1;
              dupSame = dupSame && ((q->second > 0) == (r->second > 0));
              ++q;
            }
            if (dupSame) { *w++ = {r->first, r->second > 0 ? 1.0f : -1.0f}; }
            else if (net != 0) { *w++ = {r->first, net > 0 ? 1.0f : -1.0f}; }
            r = q;
          }
          e = w;
        }
        const int m = int(e - b);
        if (m == 0) continue;  // every ray of this line escapes: no votes
        // Voxel t sees the p crossings with depth < its position below it; p only grows with t,
        // so the line splits into runs of constant p (constant votes).
        int t = 0;
        for (int p = 0; p <= m && t < na_; ++p) {
          int tEnd = na_;  // first voxel with crossing p below it
          if (p < m) {
            const float dep = (b + p)->first;
            const float x = (dep - g.o[axis]) / h - 0.5f;  // estimate, then exact by g.c()
            tEnd = !(x > float(t)) ? t : x >= float(na_) ? na_ : int(x);
            while (tEnd > t && dep < g.c(axis, tEnd - 1)) --tEnd;
            while (tEnd < na_ && !(dep < g.c(axis, tEnd))) ++tEnd;
          }
          int in = 0, outv = 0;
          if (p < m) { if ((b + p)->second > 0) ++in; else ++outv; }           // ray +axis
          if (p > 0) { if ((b + p - 1)->second < 0) ++in; else ++outv; }       // ray −axis
          const unsigned char inc = static_cast<unsigned char>(in + (outv << 4));
          for (; t < tEnd; ++t) {
            const size_t id = base + stride * size_t(t);
            if (cls[id] == 0) votes[id] = static_cast<unsigned char>(votes[id] + inc);  // free voxels only
          }
        }
      }
    });
  }

  tick("votes");
  // ---------------------------------------------------------------- 6. labels
  // Vote totals per region: per worker over z slabs, then summed (integers: order-independent).
  const int vw = std::max(1, std::min(threads, nz));
  // (sized here: under emscripten parallelFor runs worker 0 only)
  std::vector<std::vector<long long>> cinW(static_cast<size_t>(vw), std::vector<long long>(size_t(ncomp), 0)),
      coutW(static_cast<size_t>(vw), std::vector<long long>(size_t(ncomp), 0));
  detail::parallelFor(nz, vw, [&](int kb, int ke, int w) {
    std::vector<long long>& ci = cinW[size_t(w)];
    std::vector<long long>& co = coutW[size_t(w)];
    const int* const Sp = S.p;
    const unsigned char* const vp = votes.p;
    const size_t a = size_t(kb) * size_t(nx) * size_t(ny), b = size_t(ke) * size_t(nx) * size_t(ny);
    for (size_t id = a; id < b; ++id)
      if (Sp[id] >= 0) { ci[size_t(Sp[id])] += vp[id] & 15; co[size_t(Sp[id])] += vp[id] >> 4; }
  });
  std::vector<long long>& cin = cinW[0];
  std::vector<long long>& cout_ = coutW[0];
  for (int w = 1; w < vw; ++w)
    for (int c = 0; c < ncomp; ++c) { cin[size_t(c)] += cinW[size_t(w)][size_t(c)]; cout_[size_t(c)] += coutW[size_t(w)][size_t(c)]; }
  std::vector<char> compInside(static_cast<size_t>(ncomp), 0);
  for (int c = 0; c < ncomp; ++c) {
    compInside[size_t(c)] = cin[size_t(c)] > cout_[size_t(c)];
    if (!room && compBoundary[size_t(c)]) compInside[size_t(c)] = 0;
  }
  // inside[id]: 1 inside, 0 outside (free voxels and rule voxels now; barrier voxels below).
  Buf<unsigned char>& inside = votes;  // reuse: votes are consumed voxel by voxel
  // Per-triangle side tallies from labelled free voxels in the band (per worker, then summed).
  const int workers = std::max(1, std::min(threads, nz));
  // [side+ out, side+ in, side- out, side- in]; sized here: under emscripten only worker 0 runs.
  std::vector<std::vector<int>> tallies(static_cast<size_t>(workers), std::vector<int>(size_t(F) * 4, 0));
  detail::parallelFor(nz, workers, [&](int kb, int ke, int w) {
    std::vector<int>& tally = tallies[size_t(w)];
    for (int k = kb; k < ke; ++k)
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
  });
  std::vector<int>& tally = tallies[0];
  for (int w = 1; w < workers; ++w)
    for (size_t q = 0; q < tally.size(); ++q) tally[q] += tallies[size_t(w)][q];
  detail::parallelFor(nz, threads, [&](int kb, int ke, int) {
    for (int k = kb; k < ke; ++k)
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
  });
  detail::parallelFor(nz, threads, [&](int kb, int ke, int) {
    const size_t a = size_t(kb) * size_t(nx) * size_t(ny), b = size_t(ke) * size_t(nx) * size_t(ny);
    for (size_t id = a; id < b; ++id) if (inside[id]) D[id] = -D[id];
  });

  tick("labels");
  out.data_ = std::shared_ptr<const float>(D.release(), [](const float* q) { std::free(const_cast<float*>(q)); });
  out.count_ = N;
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
  if (!data_) { grad.setZero(); return std::numeric_limits<float>::infinity(); }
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
  const float* d = data_.get();
  const float c000 = d[b], c100 = d[b + sx], c010 = d[b + sy], c110 = d[b + sx + sy];
  const float c001 = d[b + sz], c101 = d[b + sx + sz], c011 = d[b + sy + sz], c111 = d[b + sx + sy + sz];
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
