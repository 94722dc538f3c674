// The procedural default body (see mannequin.h for the contract and design choices).
#include "longmotion/mannequin.h"
#include "longmotion/portable_math.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <functional>
#include <unordered_map>

#include "longmotion/rotations.h"

namespace lm {

const std::array<const char*, kBetas> kMannequinShapeNames = {
    "stature", "girth", "leg_length", "shoulder_width", "hip_width",
    "torso_length", "arm_length", "head_size", "belly", "limb_thickness"};

namespace {

// ------------------------------------------------------------------ skeleton

std::array<Vec3, kJoints> buildReferenceJoints() {
  std::array<Vec3, kJoints> J;
  auto at = [&](int j, int parent, float x, float y, float z) { J[j] = J[parent] + Vec3(x, y, z); };
  J[0] = Vec3(0, 0.95f, 0);
  // body joints: symmetrized SMPL-X neutral bone vectors, +x = left
  for (int s = 0; s < 2; ++s) {
    const float m = s == 0 ? 1.f : -1.f;
    const int hip = 1 + s, knee = 4 + s, ankle = 7 + s, foot = 10 + s;
    const int collar = 13 + s, shoulder = 16 + s, elbow = 18 + s, wrist = 20 + s;
    at(hip, 0, m * 0.061f, -0.098f, -0.024f);
    at(knee, hip, m * 0.050f, -0.370f, -0.013f);
    at(ankle, knee, -m * 0.029f, -0.407f, -0.026f);
    at(foot, ankle, m * 0.043f, -0.058f, 0.118f);
    (void)collar; (void)shoulder; (void)elbow; (void)wrist;
  }
  at(3, 0, 0, 0.110f, -0.028f);
  at(6, 3, 0, 0.132f, -0.006f);
  at(9, 6, 0, 0.052f, 0.028f);
  at(12, 9, 0, 0.165f, -0.032f);
  at(15, 12, 0, 0.160f, 0.021f);
  for (int s = 0; s < 2; ++s) {
    const float m = s == 0 ? 1.f : -1.f;
    at(13 + s, 9, m * 0.047f, 0.085f, -0.010f);
    at(16 + s, 13 + s, m * 0.111f, 0.056f, -0.015f);
    at(18 + s, 16 + s, m * 0.262f, -0.054f, -0.034f);
    at(20 + s, 18 + s, m * 0.251f, 0.009f, -0.009f);
  }
  at(22, 15, 0, -0.020f, 0.045f);           // jaw
  at(23, 15, 0.031f, 0.070f, 0.080f);       // left eye
  at(24, 15, -0.031f, 0.070f, 0.080f);      // right eye
  // fingers (our own offsets; palm down, fingers along ±x, thumb toward +z)
  struct F { float x, y, z; };
  const F first[5] = {{0.088f, -0.004f, 0.026f}, {0.092f, -0.002f, 0.004f}, {0.076f, -0.008f, -0.034f},
                      {0.086f, -0.004f, -0.016f}, {0.024f, -0.012f, 0.030f}};
  const F seg2[5] = {{0.033f, 0, 0.002f}, {0.035f, 0, 0}, {0.024f, 0, -0.003f}, {0.032f, 0, -0.002f},
                     {0.030f, -0.004f, 0.022f}};
  const F seg3[5] = {{0.022f, 0, 0}, {0.024f, 0, 0}, {0.018f, 0, 0}, {0.022f, 0, 0}, {0.028f, 0, 0.012f}};
  for (int s = 0; s < 2; ++s) {
    const float m = s == 0 ? 1.f : -1.f;
    const int base = s == 0 ? kLeftHandFirst : kRightHandFirst, wrist = 20 + s;
    for (int f = 0; f < 5; ++f) {  // order: index, middle, pinky, ring, thumb
      at(base + 3 * f, wrist, m * first[f].x, first[f].y, first[f].z);
      at(base + 3 * f + 1, base + 3 * f, m * seg2[f].x, seg2[f].y, seg2[f].z);
      at(base + 3 * f + 2, base + 3 * f + 1, m * seg3[f].x, seg3[f].y, seg3[f].z);
    }
  }
  return J;
}

// ------------------------------------------------------------------ implicit body

enum class PrimType { Ellipsoid, Capsule, RoundBox };

struct Prim {
  PrimType type;
  int joint;
  Vec3 a, b;        // ellipsoid/box: a = centre; capsule: segment a → b
  Vec3 radii;       // ellipsoid radii / box half extents
  float r0 = 0, r1 = 0, round = 0;
  Vec3 lo, hi;      // bounding box (without blend margin)
  bool torso = false;  // torso pieces blend with a wide radius so the trunk reads as one form
};

float sdPrim(const Prim& p, const Vec3& x) {
  switch (p.type) {
    case PrimType::Ellipsoid: {
      // Quilez's ellipsoid bound: k0 (k0 − 1) / k1, exact on the surface, good nearby.
      const Vec3 q = (x - p.a).cwiseQuotient(p.radii);
      const float k0 = q.norm();
      const float k1 = (x - p.a).cwiseQuotient(p.radii.cwiseProduct(p.radii)).norm();
      if (k1 < 1e-12f) return -p.radii.minCoeff();
      return k0 * (k0 - 1.0f) / k1;
    }
    case PrimType::Capsule: {
      const Vec3 ab = p.b - p.a;
      float t = (x - p.a).dot(ab) / ab.squaredNorm();
      t = std::clamp(t, 0.0f, 1.0f);
      return (x - (p.a + t * ab)).norm() - (p.r0 + t * (p.r1 - p.r0));
    }
    case PrimType::RoundBox: {
      const Vec3 q = (x - p.a).cwiseAbs() - p.radii + Vec3::Constant(p.round);
      return q.cwiseMax(0.0f).norm() + std::min(q.maxCoeff(), 0.0f) - p.round;
    }
  }
  return 1e9f;
}

float smin(float a, float b, float k) {
  const float h = std::max(k - std::abs(a - b), 0.0f) / k;
  return std::min(a, b) - h * h * h * k * (1.0f / 6.0f);
}

constexpr float kBlend = 0.025f;       // smooth-union radius between parts
constexpr float kTorsoBlend = 0.10f;   // within the trunk

struct Body {
  std::vector<Prim> prims;
  float field(const Vec3& x) const {
    float dt = 0.2f, d = 0.08f;  // beyond every primitive's margin: "far outside"
    for (const Prim& p : prims) {
      if (p.torso) {
        if ((x.array() < p.lo.array() - 0.15f).any() || (x.array() > p.hi.array() + 0.15f).any()) continue;
        dt = smin(dt, sdPrim(p, x), kTorsoBlend);
        continue;
      }
      if ((x.array() < p.lo.array() - 0.06f).any() || (x.array() > p.hi.array() + 0.06f).any()) continue;
      d = smin(d, sdPrim(p, x), kBlend);
    }
    return smin(std::min(dt, 0.08f), d, kBlend);
  }
  Vec3 gradient(const Vec3& x) const {
    const float e = 1e-4f;
    Vec3 g;
    for (int i = 0; i < 3; ++i) {
      Vec3 dx = Vec3::Zero();
      dx[i] = e;
      g[i] = (field(x + dx) - field(x - dx)) / (2 * e);
    }
    return g;
  }
};

Prim ellipsoid(int joint, Vec3 c, Vec3 r) {
  Prim p{PrimType::Ellipsoid, joint, c, c, r};
  p.lo = c - r; p.hi = c + r;
  return p;
}
Prim capsule(int joint, Vec3 a, Vec3 b, float r0, float r1) {
  Prim p{PrimType::Capsule, joint, a, b, Vec3::Zero()};
  p.r0 = r0; p.r1 = r1;
  const float r = std::max(r0, r1);
  p.lo = a.cwiseMin(b) - Vec3::Constant(r); p.hi = a.cwiseMax(b) + Vec3::Constant(r);
  return p;
}
Prim roundBox(int joint, Vec3 c, Vec3 half, float round) {
  Prim p{PrimType::RoundBox, joint, c, c, half};
  p.round = round;
  p.lo = c - half; p.hi = c + half;
  return p;
}

Body buildBody(const std::array<Vec3, kJoints>& J) {
  Body B;
  auto& P = B.prims;
  // torso, neck, head (the nose and the chin make the front readable)
  P.push_back(ellipsoid(0, Vec3(0, 0.915f, -0.012f), Vec3(0.150f, 0.10f, 0.105f)));
  P.push_back(ellipsoid(3, Vec3(0, 1.07f, 0.0f), Vec3(0.125f, 0.13f, 0.092f)));
  P.push_back(ellipsoid(6, Vec3(0, 1.20f, 0.006f), Vec3(0.135f, 0.12f, 0.10f)));
  P.push_back(ellipsoid(9, Vec3(0, 1.30f, -0.01f), Vec3(0.155f, 0.10f, 0.095f)));
  for (auto& p : P) p.torso = true;
  P.push_back(capsule(12, Vec3(0, 1.37f, -0.03f), J[15] + Vec3(0, 0.01f, 0), 0.052f, 0.048f));
  P.push_back(ellipsoid(15, J[15] + Vec3(0, 0.060f, 0.016f), Vec3(0.078f, 0.100f, 0.095f)));
  P.push_back(ellipsoid(22, J[15] + Vec3(0, 0.0f, 0.052f), Vec3(0.052f, 0.045f, 0.052f)));
  P.push_back(ellipsoid(15, J[15] + Vec3(0, 0.052f, 0.108f), Vec3(0.015f, 0.026f, 0.024f)));
  for (int s = 0; s < 2; ++s) {
    const float m = s == 0 ? 1.f : -1.f;
    const int hip = 1 + s, knee = 4 + s, ankle = 7 + s, foot = 10 + s;
    const int collar = 13 + s, shoulder = 16 + s, elbow = 18 + s, wrist = 20 + s;
    // leg
    P.push_back(capsule(hip, J[hip] + Vec3(m * 0.012f, 0.03f, 0.005f), J[knee], 0.082f, 0.056f));
    P.push_back(capsule(knee, J[knee], J[ankle] + Vec3(0, 0.02f, 0), 0.054f, 0.038f));
    P.push_back(ellipsoid(knee, J[knee] + 0.3f * (J[ankle] - J[knee]) + Vec3(0, 0, -0.018f),
                          Vec3(0.048f, 0.11f, 0.052f)));
    P.push_back(capsule(ankle, J[ankle] + Vec3(0, 0.0f, -0.005f), J[ankle] + Vec3(0, 0.03f, -0.01f), 0.042f, 0.04f));
    const float fx = 0.5f * (J[ankle].x() + J[foot].x());
    P.push_back(roundBox(ankle, Vec3(fx, 0.035f, J[ankle].z() + 0.035f), Vec3(0.045f, 0.035f, 0.085f), 0.022f));
    P.push_back(roundBox(foot, Vec3(J[foot].x() + m * 0.004f, 0.021f, J[foot].z() + 0.035f),
                         Vec3(0.046f, 0.021f, 0.045f), 0.016f));
    // arm
    P.push_back(capsule(collar, Vec3(m * 0.035f, 1.36f, -0.02f), J[shoulder], 0.055f, 0.052f));
    P.push_back(capsule(shoulder, J[shoulder], J[elbow], 0.054f, 0.041f));
    P.push_back(capsule(elbow, J[elbow], J[wrist], 0.041f, 0.030f));
    // mitten hand: palm box, fused finger paddle (one capsule per finger segment), thumb
    P.push_back(roundBox(wrist, J[wrist] + Vec3(m * 0.048f, -0.006f, -0.002f), Vec3(0.05f, 0.017f, 0.045f), 0.014f));
    const int base = s == 0 ? kLeftHandFirst : kRightHandFirst;
    for (int f = 0; f < 4; ++f) {
      const int j1 = base + 3 * f, j2 = j1 + 1, j3 = j1 + 2;
      const Vec3 tip = J[j3] + (J[j3] - J[j2]).normalized() * 0.02f;
      P.push_back(capsule(j1, J[j1], J[j2], 0.0165f, 0.0155f));
      P.push_back(capsule(j2, J[j2], J[j3], 0.0155f, 0.0145f));
      P.push_back(capsule(j3, J[j3], tip, 0.0145f, 0.0135f));
    }
    const int t1 = base + 12, t2 = t1 + 1, t3 = t1 + 2;
    const Vec3 ttip = J[t3] + (J[t3] - J[t2]).normalized() * 0.02f;
    P.push_back(capsule(t1, J[t1], J[t2], 0.018f, 0.016f));
    P.push_back(capsule(t2, J[t2], J[t3], 0.016f, 0.015f));
    P.push_back(capsule(t3, J[t3], ttip, 0.015f, 0.014f));
  }
  return B;
}

// ------------------------------------------------------------------ marching tetrahedra

struct RawMesh {
  std::vector<Vec3> v;
  std::vector<std::array<int, 3>> f;
};

RawMesh marchingTetrahedra(const Body& body, float h) {
  Vec3 lo = Vec3::Constant(1e9f), hi = Vec3::Constant(-1e9f);
  for (const Prim& p : body.prims) { lo = lo.cwiseMin(p.lo); hi = hi.cwiseMax(p.hi); }
  lo -= Vec3::Constant(2 * h + kBlend);
  hi += Vec3::Constant(2 * h + kBlend);
  const int nx = int(std::ceil((hi.x() - lo.x()) / h)) + 1;
  const int ny = int(std::ceil((hi.y() - lo.y()) / h)) + 1;
  const int nz = int(std::ceil((hi.z() - lo.z()) / h)) + 1;
  auto node = [&](int i, int j, int k) { return (int64_t(k) * ny + j) * nx + i; };
  std::vector<float> val(size_t(nx) * ny * nz);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        float f = body.field(lo + h * Vec3(float(i), float(j), float(k)));
        if (std::abs(f) < 1e-7f) f = 1e-7f;  // regular value: no node exactly on the surface
        val[node(i, j, k)] = f;
      }
  RawMesh m;
  std::unordered_map<int64_t, int> edgeVertex;
  const int64_t nn = int64_t(nx) * ny * nz;
  auto pos = [&](int64_t id) {
    const int i = int(id % nx), j = int((id / nx) % ny), k = int(id / (int64_t(nx) * ny));
    return Vec3(lo + h * Vec3(float(i), float(j), float(k)));
  };
  auto vertexOn = [&](int64_t a, int64_t b) {
    if (a > b) std::swap(a, b);
    const int64_t key = a * nn + b;
    auto it = edgeVertex.find(key);
    if (it != edgeVertex.end()) return it->second;
    float t = val[a] / (val[a] - val[b]);
    t = std::clamp(t, 0.02f, 0.98f);  // keeps vertices of different edges apart (no zero-area faces)
    m.v.push_back(pos(a) + t * (pos(b) - pos(a)));
    edgeVertex.emplace(key, int(m.v.size()) - 1);
    return int(m.v.size()) - 1;
  };
  auto emit = [&](int a, int b, int c, const Vec3& outward) {
    const Vec3 n = (m.v[b] - m.v[a]).cross(m.v[c] - m.v[a]);
    if (n.dot(outward) < 0) std::swap(b, c);
    m.f.push_back({a, b, c});
  };
  // Freudenthal (Kuhn) split of each cube into 6 tetrahedra along the 0–7 diagonal; the same
  // split in every cube makes the faces match, so the PL isosurface is a closed 2-manifold.
  static const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int k = 0; k + 1 < nz; ++k)
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) {
        bool anyIn = false, anyOut = false;
        for (int c = 0; c < 8; ++c) {
          const float f = val[node(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1))];
          (f < 0 ? anyIn : anyOut) = true;
        }
        if (!anyIn || !anyOut) continue;
        for (auto& pm : perms) {
          int o[3] = {0, 0, 0};
          int64_t t[4];
          t[0] = node(i, j, k);
          for (int s = 0; s < 3; ++s) {
            o[pm[s]] = 1;
            t[s + 1] = node(i + o[0], j + o[1], k + o[2]);
          }
          int in[4], out[4], ni = 0, no = 0;
          for (int s = 0; s < 4; ++s) (val[t[s]] < 0 ? in[ni++] : out[no++]) = s;
          if (ni == 0 || no == 0) continue;
          Vec3 cin = Vec3::Zero(), cout = Vec3::Zero();
          for (int s = 0; s < ni; ++s) cin += pos(t[in[s]]);
          for (int s = 0; s < no; ++s) cout += pos(t[out[s]]);
          const Vec3 outward = cout / float(no) - cin / float(ni);
          if (ni == 1 || no == 1) {
            const int lone = ni == 1 ? in[0] : out[0];
            const int* others = ni == 1 ? out : in;
            // vertices created last-to-first, in sequence: the order of evaluating a call's
            // arguments is unspecified (GCC and clang differ, which renumbered the mesh in wasm)
            const int v2 = vertexOn(t[lone], t[others[2]]), v1 = vertexOn(t[lone], t[others[1]]),
                      v0 = vertexOn(t[lone], t[others[0]]);
            emit(v0, v1, v2, outward);
          } else {
            const int a = in[0], b = in[1], c = out[0], d = out[1];
            const int ac = vertexOn(t[a], t[c]), ad = vertexOn(t[a], t[d]);
            const int bd = vertexOn(t[b], t[d]), bc = vertexOn(t[b], t[c]);
            emit(ac, ad, bd, outward);
            emit(ac, bd, bc, outward);
          }
        }
      }
  return m;
}

// keep the largest face-connected component (drops specks where thin parts pinch off)
void keepLargestComponent(RawMesh& m) {
  const int V = int(m.v.size());
  std::vector<int> parent(V);
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
  for (auto& f : m.f) {
    parent[find(f[1])] = find(f[0]);
    parent[find(f[2])] = find(f[0]);
  }
  std::vector<int> count(V, 0);
  for (int v = 0; v < V; ++v) count[find(v)]++;
  const int best = int(std::max_element(count.begin(), count.end()) - count.begin());
  std::vector<int> remap(V, -1);
  RawMesh out;
  for (int v = 0; v < V; ++v)
    if (find(v) == best) { remap[v] = int(out.v.size()); out.v.push_back(m.v[v]); }
  for (auto& f : m.f)
    if (remap[f[0]] >= 0) out.f.push_back({remap[f[0]], remap[f[1]], remap[f[2]]});
  m = std::move(out);
}

std::vector<std::vector<int>> vertexNeighbours(const RawMesh& m) {
  std::vector<std::vector<int>> nb(m.v.size());
  for (auto& f : m.f)
    for (int e = 0; e < 3; ++e) {
      nb[f[e]].push_back(f[(e + 1) % 3]);
      nb[f[e]].push_back(f[(e + 2) % 3]);
    }
  for (auto& n : nb) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
  return nb;
}

// Taubin λ|μ smoothing (no shrinkage), then Newton steps back onto the implicit surface.
void smoothAndProject(RawMesh& m, const Body& body, int iterations) {
  const auto nb = vertexNeighbours(m);
  std::vector<Vec3> tmp(m.v.size());
  for (int it = 0; it < iterations; ++it)
    for (float w : {0.5f, -0.53f}) {
      for (size_t v = 0; v < m.v.size(); ++v) {
        Vec3 c = Vec3::Zero();
        for (int u : nb[v]) c += m.v[u];
        c /= float(nb[v].size());
        tmp[v] = m.v[v] + w * (c - m.v[v]);
      }
      m.v.swap(tmp);
    }
  for (auto& p : m.v)
    for (int s = 0; s < 3; ++s) {
      const float f = body.field(p);
      const Vec3 g = body.gradient(p);
      const float g2 = g.squaredNorm();
      if (g2 < 1e-8f) break;
      const Vec3 step = f * g / g2;
      if (step.norm() > 0.01f) break;  // stay local: never jump to another part
      p -= step;
    }
}

// ------------------------------------------------------------------ weights and regressor

int skeletonDistance(int a, int b) {
  std::vector<int> pa;
  for (int x = a; x >= 0; x = kJointParents[x]) pa.push_back(x);
  int db = 0;
  for (int x = b; x >= 0; x = kJointParents[x], ++db) {
    auto it = std::find(pa.begin(), pa.end(), x);
    if (it != pa.end()) return int(it - pa.begin()) + db;
  }
  return 99;
}

int handOf(int j) {
  if (j == 20 || (j >= kLeftHandFirst && j < kRightHandFirst)) return 1;
  if (j == 21 || j >= kRightHandFirst) return 2;
  return 0;
}

}  // namespace

const std::array<Vec3, kJoints>& mannequinReferenceJoints() {
  static const std::array<Vec3, kJoints> J = buildReferenceJoints();
  return J;
}

MeshTopology meshTopology(const Points& vertices, const Faces& faces) {
  MeshTopology t;
  std::map<std::pair<int, int>, int> directed, undirected;
  for (int f = 0; f < faces.rows(); ++f)
    for (int e = 0; e < 3; ++e) {
      const int a = faces(f, e), b = faces(f, (e + 1) % 3);
      directed[{a, b}]++;
      undirected[{std::min(a, b), std::max(a, b)}]++;
    }
  t.oriented = true;
  for (auto& [e, n] : directed)
    if (n != 1) t.oriented = false;
  for (auto& [e, n] : undirected) {
    if (n == 1) t.boundaryEdges++;
    if (n > 2) t.nonManifoldEdges++;
  }
  t.closed = t.boundaryEdges == 0 && t.nonManifoldEdges == 0 && !undirected.empty();
  const int V = int(vertices.rows());
  std::vector<int> parent(V);
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
  std::vector<char> used(V, 0);
  for (int f = 0; f < faces.rows(); ++f) {
    for (int e = 0; e < 3; ++e) used[faces(f, e)] = 1;
    parent[find(faces(f, 1))] = find(faces(f, 0));
    parent[find(faces(f, 2))] = find(faces(f, 0));
  }
  for (int v = 0; v < V; ++v)
    if (used[v] && find(v) == v) t.components++;
  for (int f = 0; f < faces.rows(); ++f) {
    const Vec3d a = vertices.row(faces(f, 0)).cast<double>(), b = vertices.row(faces(f, 1)).cast<double>(),
                c = vertices.row(faces(f, 2)).cast<double>();
    t.volume += a.dot(b.cross(c)) / 6.0;
  }
  return t;
}

BodyModel buildMannequin() {
  const auto& J = mannequinReferenceJoints();
  const Body body = buildBody(J);
  RawMesh mesh = marchingTetrahedra(body, 0.026f);
  keepLargestComponent(mesh);
  smoothAndProject(mesh, body, 6);

  BodyModel M;
  M.name = "mannequin";
  const int V = int(mesh.v.size());
  M.vTemplate.resize(V, 3);
  for (int v = 0; v < V; ++v) M.vTemplate.row(v) = mesh.v[v].transpose();
  M.faces.resize(int(mesh.f.size()), 3);
  for (size_t f = 0; f < mesh.f.size(); ++f)
    for (int k = 0; k < 3; ++k) M.faces(int(f), k) = mesh.f[f][k];

  // --- skinning weights: soft assignment to the primitives' joints by surface distance,
  // restricted to joints near the dominant one on the skeleton, smoothed over the mesh.
  const auto nb = vertexNeighbours(mesh);
  Eigen::MatrixXf W = Eigen::MatrixXf::Zero(V, kJoints);
  std::vector<int> dominant(V, 0);
  for (int v = 0; v < V; ++v) {
    const Vec3 x = mesh.v[v];
    std::vector<float> d(body.prims.size());
    int best = 0;
    for (size_t p = 0; p < body.prims.size(); ++p) {
      d[p] = sdPrim(body.prims[p], x);
      if (d[p] < d[best]) best = int(p);
    }
    const int dj = body.prims[best].joint;
    dominant[v] = dj;
    for (size_t p = 0; p < body.prims.size(); ++p) {
      const int j = body.prims[p].joint;
      const bool near = skeletonDistance(dj, j) <= 1 || (handOf(dj) != 0 && handOf(dj) == handOf(j));
      if (!near) continue;
      const float e = (d[p] - d[best]) / 0.012f;
      if (e < 6.0f) W(v, j) += pm::exp(-e * e);
    }
  }
  for (int it = 0; it < 4; ++it) {  // Laplacian smoothing of the weight field
    Eigen::MatrixXf S = W;
    for (int v = 0; v < V; ++v) {
      Eigen::RowVectorXf c = Eigen::RowVectorXf::Zero(kJoints);
      for (int u : nb[v]) c += W.row(u);
      S.row(v) = 0.5f * W.row(v) + 0.5f * c / float(nb[v].size());
    }
    W = S;
  }
  M.skinJoints.resize(V, kMaxInfluences);
  M.skinWeights.resize(V, kMaxInfluences);
  for (int v = 0; v < V; ++v) {
    std::array<int, kJoints> idx;
    std::iota(idx.begin(), idx.end(), 0);
    std::partial_sort(idx.begin(), idx.begin() + kMaxInfluences, idx.end(),
                      [&](int a, int b) { return W(v, a) > W(v, b) || (W(v, a) == W(v, b) && a < b); });
    float s = 0;
    for (int k = 0; k < kMaxInfluences; ++k) s += W(v, idx[k]);
    for (int k = 0; k < kMaxInfluences; ++k) {
      const float w = s > 0 ? W(v, idx[k]) / s : (k == 0 ? 1.f : 0.f);
      M.skinJoints(v, k) = w > 1e-3f ? idx[k] : (k == 0 ? dominant[v] : 0);
      M.skinWeights(v, k) = w > 1e-3f ? w : (k == 0 && s <= 0 ? 1.f : 0.f);
    }
    const float t = M.skinWeights.row(v).sum();
    M.skinWeights.row(v) /= t;
  }

  // --- joint regressor: for each joint, a ring of surface vertices in the slab through the
  // joint across its bone; affine weights w (Σw = 1, Σ w v = J) closest to uniform, so the
  // regressor reproduces the skeleton exactly at β = 0 and follows the surface under shape.
  std::vector<Eigen::Triplet<float>> trip;
  for (int j = 0; j < kJoints; ++j) {
    Vec3 axis(0, 1, 0);
    int child = -1;
    for (int c = 0; c < kJoints; ++c)
      if (kJointParents[c] == j) { child = c; break; }
    if (child >= 0 && j != 0 && j != 9 && j != 15) axis = (J[child] - J[j]).normalized();
    else if (j > 0) axis = (J[j] - J[kJointParents[j]]).normalized();
    std::vector<std::pair<float, int>> cand;
    for (float slab = 0.008f; slab < 0.1f && cand.size() < 12; slab *= 1.6f) {
      cand.clear();
      for (int v = 0; v < V; ++v) {
        const Vec3 r = mesh.v[v] - J[j];
        if (std::abs(r.dot(axis)) > slab || r.norm() > 0.25f) continue;
        if (skeletonDistance(dominant[v], j) > 2 && !(handOf(j) && handOf(j) == handOf(dominant[v]))) continue;
        cand.push_back({r.norm(), v});
      }
    }
    std::sort(cand.begin(), cand.end());
    if (cand.size() > 48) cand.resize(48);
    const int n = int(cand.size());
    if (n < 4) throw Error("mannequin: no surface ring around joint " + std::string(kJointNames[j]));
    Eigen::MatrixXd A(4, n);
    for (int c = 0; c < n; ++c) {
      A.block<3, 1>(0, c) = mesh.v[cand[c].second].cast<double>();
      A(3, c) = 1.0;
    }
    Eigen::VectorXd w0 = Eigen::VectorXd::Constant(n, 1.0 / n);
    Eigen::Vector4d b;
    b << J[j].cast<double>(), 1.0;
    Eigen::Matrix4d AAt = A * A.transpose() + 1e-12 * Eigen::Matrix4d::Identity();
    Eigen::VectorXd w = w0 + A.transpose() * AAt.ldlt().solve(b - A * w0);
    for (int c = 0; c < n; ++c) trip.emplace_back(j, cand[c].second, float(w[c]));
  }
  M.jointRegressor.resize(kJoints, V);
  M.jointRegressor.setFromTriplets(trip.begin(), trip.end());

  // --- shape components: displacement fields per unit β, blended through the skinning
  // weights where they act per body part, so every component is smooth over the skin.
  M.shapeDirs = Eigen::MatrixXf::Zero(3 * V, kBetas);
  auto segmentPoint = [&](int j, const Vec3& x) {  // closest point on joint j's bone (to its first child)
    int child = -1;
    for (int c = 0; c < kJoints; ++c)
      if (kJointParents[c] == j) { child = c; break; }
    if (child < 0) return Vec3(J[j]);
    const Vec3 ab = J[child] - J[j];
    const float t = std::clamp((x - J[j]).dot(ab) / ab.squaredNorm(), 0.0f, 1.0f);
    return Vec3(J[j] + t * ab);
  };
  auto smoothstep = [](float a, float b, float x) {
    const float t = std::clamp((x - a) / (b - a), 0.0f, 1.0f);
    return t * t * (3 - 2 * t);
  };
  const float yAnkle = J[7].y(), yHip = J[1].y();
  for (int v = 0; v < V; ++v) {
    const Vec3 x = mesh.v[v];
    Vec3 d[kBetas];
    for (auto& e : d) e.setZero();
    const float side = x.x() >= 0 ? 1.f : -1.f;
    for (int k = 0; k < kMaxInfluences; ++k) {
      const int j = M.skinJoints(v, k);
      const float w = M.skinWeights(v, k);
      if (w == 0) continue;
      const bool torso = j == 0 || j == 3 || j == 6 || j == 9;
      const bool leg = (j >= 1 && j <= 2) || (j >= 4 && j <= 5) || (j >= 7 && j <= 8) || (j >= 10 && j <= 11);
      const bool arm = j == 16 || j == 17 || j == 18 || j == 19 || handOf(j) != 0;
      const bool head = j == 15 || j == 22 || j == 23 || j == 24;
      const Vec3 radial = torso ? Vec3(x.x(), 0, x.z() + 0.01f) : Vec3(x - segmentPoint(j, x));
      // 1 girth: torso and proximal limbs inflate about their axes
      if (torso) d[1] += w * 0.09f * radial;
      else if (j == 1 || j == 2) d[1] += w * 0.07f * radial;
      else if (j == 16 || j == 17 || j == 12) d[1] += w * 0.05f * radial;
      else if (j == 4 || j == 5 || j == 18 || j == 19) d[1] += w * 0.03f * radial;
      // 3 shoulder width: arms move outward, collars half-way
      if (arm) d[3] += w * Vec3(side * 0.022f, 0, 0);
      if (j == 13 || j == 14) d[3] += w * Vec3(side * 0.011f, 0, 0);
      // 4 hip width: pelvis scales in x, legs move outward
      if (j == 0) d[4] += w * Vec3(0.12f * x.x(), 0, 0);
      if (leg) d[4] += w * Vec3(side * 0.0075f, 0, 0);
      // 5 torso length: the upper body rises with the spine
      float up = 0;
      if (j == 6) up = 0.01f;
      else if (j == 9) up = 0.02f;
      else if (!torso && !leg && j != 0) up = 0.03f;
      d[5] += w * Vec3(0, up, 0);
      // 6 arm length: elbow, wrist and hand move along the arm
      if (j == 18 || j == 19) d[6] += w * Vec3(side * 0.012f, 0, 0);
      if (handOf(j)) d[6] += w * Vec3(side * 0.025f, 0, 0);
      // 7 head size: scale about the head joint
      if (head) d[7] += w * 0.08f * (x - J[15]);
      // 8 belly: abdomen and lower chest push forward
      if (j == 3 || j == 6 || j == 0) d[8] += w * Vec3(0.1f * x.x(), 0, 0.25f * std::max(x.z() + 0.01f, 0.0f));
      // 9 limb thickness: every limb segment inflates about its bone
      if ((leg || arm) && !handOf(j)) d[9] += w * 0.08f * radial;
    }
    // 0 stature: uniform scale about the floor point under the pelvis
    d[0] = 0.05f * x;
    // 2 leg length: legs stretch between ankle and hip; everything above rises with them
    d[2] = Vec3(0, 0.045f * smoothstep(yAnkle, yHip, x.y()), 0);
    for (int b = 0; b < kBetas; ++b) M.shapeDirs.block<3, 1>(3 * v, b) = d[b];
  }

  // --- hands: 12 components per hand; h = 0 is the relaxed mean (fingers slightly curled).
  // Left hand in T-pose: fingers along +x, palm down (−y): curling is a rotation about −z.
  // The right hand is the mirror image: (ax, ay, az) → (ax, −ay, −az).
  HandBasis L = HandBasis::Zero();
  HandPose meanL = HandPose::Zero();
  const Vec3 curl(0, 0, -1);
  const Vec3 thumbCurl = Vec3(0.6f, 0, -0.8f).normalized();
  const int fingers[4] = {0, 1, 3, 2};  // index, middle, ring, pinky (joint-block order 0,1,3,2)
  for (int f = 0; f < 4; ++f) {
    const int b = 3 * fingers[f];
    for (int s = 0; s < 3; ++s) meanL.segment<3>(3 * (b + s)) = curl * (0.22f + 0.06f * s);
  }
  meanL.segment<3>(3 * 12) = Vec3(-0.35f, 0, 0);
  meanL.segment<3>(3 * 13) = thumbCurl * 0.2f;
  meanL.segment<3>(3 * 14) = thumbCurl * 0.15f;
  for (int f = 0; f < 4; ++f) {  // components 0-3: curl of one finger
    const int b = 3 * fingers[f];
    for (int s = 0; s < 3; ++s) L.row(f).segment<3>(3 * (b + s)) = (curl * (0.45f + 0.1f * s)).transpose();
  }
  for (int s = 1; s < 3; ++s) L.row(4).segment<3>(3 * (12 + s)) = (thumbCurl * 0.5f).transpose();  // 4 thumb curl
  L.row(5).segment<3>(3 * 12) = Vec3(-0.5f, 0, 0).transpose();                                   // 5 thumb opposition
  L.row(6).segment<3>(3 * 0) = Vec3(0, -0.15f, 0).transpose();                                   // 6 spread
  L.row(6).segment<3>(3 * 9) = Vec3(0, 0.08f, 0).transpose();
  L.row(6).segment<3>(3 * 6) = Vec3(0, 0.2f, 0).transpose();
  for (int f = 0; f < 4; ++f) L.row(7).segment<3>(3 * (3 * fingers[f])) = (curl * 0.5f).transpose();  // 7 knuckles
  for (int f = 0; f < 4; ++f)                                                                          // 8 distal curl
    for (int s = 1; s < 3; ++s) L.row(8).segment<3>(3 * (3 * fingers[f] + s)) = (curl * 0.4f).transpose();
  L.row(9).segment<3>(3 * 12) = Vec3(0, -0.35f, 0).transpose();                                 // 9 thumb abduction
  for (int f = 0; f < 4; ++f)                                                                          // 10 point
    for (int s = 0; s < 3; ++s)
      L.row(10).segment<3>(3 * (3 * fingers[f] + s)) = (curl * (f == 0 ? -0.3f : 0.35f)).transpose();
  L.row(11).segment<3>(3 * 6) = Vec3(0.3f, 0, 0).transpose();                                   // 11 cupping
  L.row(11).segment<3>(3 * 9) = Vec3(0.15f, 0, 0).transpose();
  auto mirror = [](auto v) {
    for (int k = 0; k < kHandJoints; ++k) { v(3 * k + 1) = -v(3 * k + 1); v(3 * k + 2) = -v(3 * k + 2); }
    return v;
  };
  M.handBasisLeft = L;
  M.handMeanLeft = meanL;
  for (int c = 0; c < kHandPca; ++c) M.handBasisRight.row(c) = mirror(Eigen::RowVectorXf(L.row(c)));
  M.handMeanRight = mirror(HandPose(meanL));

  M.contactParts = deriveContactParts(M);
  validateBodyModel(M, "mannequin");
  return M;
}

}  // namespace lm
