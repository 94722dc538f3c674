// Internal helpers shared by the scene_*.cpp files (not part of the public API).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <thread>
#include <vector>

#include "longmotion/scene.h"

namespace lm::detail {

/// Runs f(begin, end, worker) over [0, n) split into `threads` contiguous chunks (single-threaded
/// under emscripten or when threads <= 1). Chunks are fixed by n and threads: results that depend
/// only on the chunk are deterministic.
template <class F>
void parallelFor(int n, int threads, F&& f) {
#ifdef __EMSCRIPTEN__
  threads = 1;
#endif
  if (threads <= 1 || n < 2) { f(0, n, 0); return; }
  threads = std::min(threads, n);
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) {
    int b = int(int64_t(n) * t / threads), e = int(int64_t(n) * (t + 1) / threads);
    pool.emplace_back([&f, b, e, t] { f(b, e, t); });
  }
  f(0, int(int64_t(n) / threads), 0);
  for (auto& th : pool) th.join();
}

/// A triangle prepared for fast closest-point queries (Ericson, Real-Time Collision Detection 5.1.5).
struct PreparedTri {
  float ax, ay, az, bx, by, bz, cx, cy, cz;  // a, ab, ac
  float abab, abac, acac;
  void set(const Vec3& a, const Vec3& b, const Vec3& c) {
    ax = a.x(); ay = a.y(); az = a.z();
    bx = b.x() - ax; by = b.y() - ay; bz = b.z() - az;
    cx = c.x() - ax; cy = c.y() - ay; cz = c.z() - az;
    abab = bx * bx + by * by + bz * bz;
    abac = bx * cx + by * cy + bz * cz;
    acac = cx * cx + cy * cy + cz * cz;
  }
  /// Squared distance from (px, py, pz); barycentric (v, w) of the closest point a + v·ab + w·ac.
  inline float dist2(float px, float py, float pz, float* vOut = nullptr, float* wOut = nullptr) const {
    const float apx = px - ax, apy = py - ay, apz = pz - az;
    const float d1 = bx * apx + by * apy + bz * apz;
    const float d2 = cx * apx + cy * apy + cz * apz;
    float v, w;
    if (d1 <= 0 && d2 <= 0) { v = 0; w = 0; }
    else {
      const float d3 = d1 - abab, d4 = d2 - abac;
      if (d3 >= 0 && d4 <= d3) { v = 1; w = 0; }
      else {
        const float vc = d1 * d4 - d3 * d2;
        if (vc <= 0 && d1 >= 0 && d3 <= 0) { v = d1 / (d1 - d3); w = 0; }
        else {
          const float d5 = d1 - abac, d6 = d2 - acac;
          if (d6 >= 0 && d5 <= d6) { v = 0; w = 1; }
          else {
            const float vb = d5 * d2 - d1 * d6;
            if (vb <= 0 && d2 >= 0 && d6 <= 0) { v = 0; w = d2 / (d2 - d6); }
            else {
              const float va = d3 * d6 - d5 * d4;
              if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
                w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
                v = 1 - w;
              } else {
                const float denom = 1.0f / (va + vb + vc);
                v = vb * denom;
                w = vc * denom;
              }
            }
          }
        }
      }
    }
    const float qx = apx - v * bx - w * cx, qy = apy - v * by - w * cy, qz = apz - v * bz - w * cz;
    if (vOut) { *vOut = v; *wOut = w; }
    return qx * qx + qy * qy + qz * qz;
  }
};

inline std::vector<PreparedTri> prepareTriangles(const Scene& s) {
  std::vector<PreparedTri> t(size_t(s.faces.rows()));
  for (Eigen::Index f = 0; f < s.faces.rows(); ++f)
    t[size_t(f)].set(s.vertices.row(s.faces(f, 0)).transpose(), s.vertices.row(s.faces(f, 1)).transpose(),
                     s.vertices.row(s.faces(f, 2)).transpose());
  return t;
}

/// 1D squared Euclidean distance transform (Felzenszwalb & Huttenlocher) with argmin.
/// f: n input values (INF = no seed), out d: n outputs, arg: index of the minimizing input.
/// Work buffers v (n ints) and z (n + 1 floats).
inline void edt1d(const float* f, int n, float* d, int* arg, int* v, float* z) {
  const float INF = std::numeric_limits<float>::infinity();
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (!(f[q] < INF)) continue;
    if (k < 0) { k = 0; v[0] = q; z[0] = -INF; z[1] = INF; continue; }
    float s;
    while (true) {  // z[0] = -inf, so k never drops below 0
      const int p = v[k];
      s = ((f[q] + float(q) * float(q)) - (f[p] + float(p) * float(p))) / (2.0f * float(q - p));
      if (s <= z[k]) --k; else break;
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = INF;
  }
  if (k < 0) {
    for (int q = 0; q < n; ++q) { d[q] = INF; arg[q] = -1; }
    return;
  }
  int j = 0;
  for (int q = 0; q < n; ++q) {
    while (z[j + 1] < float(q)) ++j;
    const float dq = float(q - v[j]);
    d[q] = dq * dq + f[v[j]];
    arg[q] = v[j];
  }
}

/// edt1d's lower envelope without the distances: out[q · stride] = pay[argmin] (the payload of
/// the minimizing input; `none` when there is no seed). Same envelope, same argmin as edt1d.
/// fq: f[q] + q² (INF = no seed); exact in float for integer f below 2^24 − n², where it gives
/// the same parabola intersections as edt1d.
template <class Payload>
inline void edt1dPayload(const float* fq, int n, const Payload* pay, Payload none, Payload* out, size_t stride, int* v,
                         float* z) {
  const float INF = std::numeric_limits<float>::infinity();
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (!(fq[q] < INF)) continue;
    if (k < 0) { k = 0; v[0] = q; z[0] = -INF; z[1] = INF; continue; }
    float s;
    const float gq = fq[q];
    while (true) {
      const int p = v[k];
      s = (gq - fq[p]) / (2.0f * float(q - p));
      if (s <= z[k]) --k; else break;
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = INF;
  }
  if (k < 0) {
    for (int q = 0; q < n; ++q) out[size_t(q) * stride] = none;
    return;
  }
  int j = 0;
  for (int q = 0; q < n; ++q) {
    while (z[j + 1] < float(q)) ++j;
    out[size_t(q) * stride] = pay[v[j]];
  }
}

}  // namespace lm::detail
