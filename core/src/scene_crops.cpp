// Point crops in the canonical frame (see scene_crops.h).
#include "longmotion/scene_crops.h"
#include "longmotion/portable_math.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace lm {

namespace {
constexpr float kDeg = 3.14159265358979f / 180.0f;
}

namespace {
// R_y(−h) with c = cos h, s = sin h: x' = x cos h − z sin h, z' = x sin h + z cos h.
Vec3 rotateToCanonical(const Vec3& p, const Vec3& o, float c, float s) {
  const Vec3 d = p - o;
  return Vec3(d.x() * c - d.z() * s, d.y(), d.x() * s + d.z() * c);
}
}  // namespace

Vec3 toCanonical(const Vec3& p, const Vec3& o, float hDeg) {
  const float h = hDeg * kDeg;
  return rotateToCanonical(p, o, pm::cos(h), pm::sin(h));
}

Vec3 fromCanonical(const Vec3& q, const Vec3& o, float hDeg) {
  const float h = hDeg * kDeg, c = pm::cos(h), s = pm::sin(h);
  return o + Vec3(q.x() * c + q.z() * s, q.y(), -q.x() * s + q.z() * c);
}

CropSpec cropForSegment(const Vec3& start, float hDeg, const Vec3& end, float margin, int count) {
  CropSpec s;
  s.origin = start;
  s.headingDeg = hDeg;
  s.count = count;
  const Vec3 e = toCanonical(end, start, hDeg);
  s.boxMin = Vec3(std::min(0.0f, e.x()) - margin, -0.1f, std::min(0.0f, e.z()) - margin);
  s.boxMax = Vec3(std::max(0.0f, e.x()) + margin, 2.0f, std::max(0.0f, e.z()) + margin);
  return s;
}

int cropPoints(const ContactIndex& index, const CropSpec& spec, std::uint64_t seed, CropWorkspace& ws, Points& out) {
  if (spec.count <= 0) throw Error("point crop: count must be positive");
  if (out.rows() != spec.count) out.resize(spec.count, 3);
  // Candidates: samples within the box's circumscribed sphere, filtered in the canonical frame.
  const Vec3 cc = 0.5f * (spec.boxMin + spec.boxMax);
  const float r = 0.5f * (spec.boxMax - spec.boxMin).norm() + 1e-4f;
  // A bitmap instead of a sorted hit list: the same samples in index order, without sorting
  // the sphere's ~10⁵ hits (which cost more than the search itself).
  index.radiusMarks(fromCanonical(cc, spec.origin, spec.headingDeg), r, ws.marks);
  ws.inside.clear();
  const Points& P = index.points();
  // toCanonical with its cos/sin computed once (the same floats: identical results)
  const float h = spec.headingDeg * kDeg, ch = pm::cos(h), sh = pm::sin(h);
  auto canon = [&](std::uint32_t i) { return rotateToCanonical(P.row(i).transpose(), spec.origin, ch, sh); };
  for (std::size_t w = 0; w < ws.marks.size(); ++w)
    for (std::uint64_t m = ws.marks[w]; m; m &= m - 1) {
      const std::uint32_t i = std::uint32_t(w * 64 + unsigned(__builtin_ctzll(m)));
      const Vec3 q = canon(i);
      if ((q.array() >= spec.boxMin.array()).all() && (q.array() <= spec.boxMax.array()).all()) ws.inside.push_back(i);
    }
  const int n = int(ws.inside.size());
  if (n == 0) { out.setZero(); return 0; }
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull);
  auto below = [&](std::uint64_t m) { return std::uint64_t(double(rng() >> 11) * (1.0 / 9007199254740992.0) * double(m)); };
  if (n >= spec.count) {
    // Partial Fisher–Yates: the first `count` entries become a uniform subset.
    for (int i = 0; i < spec.count; ++i) {
      const int j = i + int(below(std::uint64_t(n - i)));
      std::swap(ws.inside[size_t(i)], ws.inside[size_t(j)]);
      out.row(i) = canon(ws.inside[size_t(i)]).transpose();
    }
  } else {
    for (int i = 0; i < spec.count; ++i) {
      const std::uint32_t s = i < n ? ws.inside[size_t(i)] : ws.inside[size_t(below(std::uint64_t(n)))];
      out.row(i) = canon(s).transpose();
    }
  }
  return n;
}

}  // namespace lm
