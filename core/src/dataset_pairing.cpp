// Scene pairing (replaces PROX): seeded recipes of boxes that fit a clip, the recipe's
// triangle scene, and the fit metrics measured with the scene's SDF. Contracts in dataset.h.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "longmotion/dataset.h"
#include "longmotion/rotations.h"
#include "longmotion/scene_sdf.h"

namespace lm {

namespace {
constexpr float kPi = 3.14159265358979f;
constexpr float kDeg = 180.0f / kPi;
constexpr float kCell = 0.05f;  // floor occupancy grid
constexpr float kWallT = 0.10f, kWallH = 2.6f, kFloorT = 0.10f;

/// Portable seeded uniform numbers (same bits on every platform).
struct Rng {
  std::mt19937_64 r;
  explicit Rng(std::uint64_t s) : r(s * 0x9E3779B97F4A7C15ull + 0x5eed) {}
  float u() { return float(double(r() >> 11) * (1.0 / 9007199254740992.0)); }
  float range(float a, float b) { return a + (b - a) * u(); }
  int below(int n) { return std::min(n - 1, int(u() * float(n))); }
};

/// Floor-plane occupancy grid over a world rectangle.
struct Grid {
  float x0 = 0, z0 = 0;
  int nx = 0, nz = 0;
  std::vector<unsigned char> c;
  void init(float ax, float az, float bx, float bz) {
    x0 = ax; z0 = az;
    nx = std::max(1, int(std::ceil((bx - ax) / kCell)));
    nz = std::max(1, int(std::ceil((bz - az) / kCell)));
    c.assign(size_t(nx) * nz, 0);
  }
  int ix(float x) const { return int(std::floor((x - x0) / kCell)); }
  int iz(float z) const { return int(std::floor((z - z0) / kCell)); }
  bool in(int i, int k) const { return i >= 0 && k >= 0 && i < nx && k < nz; }
  unsigned char& at(int i, int k) { return c[size_t(k) * nx + i]; }
  unsigned char get(int i, int k) const { return in(i, k) ? c[size_t(k) * nx + i] : 0; }
  void mark(float x, float z) {
    int i = ix(x), k = iz(z);
    if (in(i, k)) at(i, k) = 1;
  }
  Grid dilated(int r) const {
    Grid g = *this;
    for (int k = 0; k < nz; ++k)
      for (int i = 0; i < nx; ++i) {
        if (!c[size_t(k) * nx + i]) continue;
        for (int dk = -r; dk <= r; ++dk)
          for (int di = -r; di <= r; ++di)
            if (di * di + dk * dk <= r * r && g.in(i + di, k + dk)) g.at(i + di, k + dk) = 1;
      }
    return g;
  }
};

/// Footprint corners-based test: does the rotated rectangle of an object touch marked cells?
bool rectHits(const Grid& g, const RecipeObject& o, float grow) {
  Mat3 R = rotationY<float>(o.headingDeg / kDeg);
  float hx = o.dims.x() / 2 + grow, hz = o.dims.z() / 2 + grow;
  for (float lz = -hz; lz <= hz + 1e-4f; lz += kCell / 2)
    for (float lx = -hx; lx <= hx + 1e-4f; lx += kCell / 2) {
      Vec3 w = R * Vec3(lx, 0, lz);
      if (g.get(g.ix(o.pos.x() + w.x()), g.iz(o.pos.z() + w.z()))) return true;
    }
  return false;
}
void rectMark(Grid& g, const RecipeObject& o, float grow) {
  Mat3 R = rotationY<float>(o.headingDeg / kDeg);
  float hx = o.dims.x() / 2 + grow, hz = o.dims.z() / 2 + grow;
  for (float lz = -hz; lz <= hz + 1e-4f; lz += kCell / 2)
    for (float lx = -hx; lx <= hx + 1e-4f; lx += kCell / 2) {
      Vec3 w = R * Vec3(lx, 0, lz);
      int i = g.ix(o.pos.x() + w.x()), k = g.iz(o.pos.z() + w.z());
      if (g.in(i, k)) g.at(i, k) = 1;
    }
}

float circularMeanDeg(const std::vector<float>& h, int a, int b) {
  double s = 0, c = 0;
  for (int i = a; i < b; ++i) { s += std::sin(h[i] / kDeg); c += std::cos(h[i] / kDeg); }
  return float(std::atan2(s, c)) * kDeg;
}

struct SeatSize { float w, d, back; };
SeatSize seatSize(const std::string& type, Rng& rng) {
  if (type == "stool") return {rng.range(0.32f, 0.42f), rng.range(0.32f, 0.40f), 0.f};
  if (type == "bench") return {rng.range(1.1f, 1.6f), rng.range(0.36f, 0.44f), 0.f};
  if (type == "sofa") return {rng.range(1.6f, 2.1f), rng.range(0.55f, 0.65f), rng.range(0.35f, 0.45f)};
  return {rng.range(0.44f, 0.52f), rng.range(0.42f, 0.48f), rng.range(0.40f, 0.50f)};  // chair
}

/// Posed vertices of every `step`-th frame (cached once per pairing call).
std::vector<Points> posedFrames(const BodyModel& model, const Motion& m, int step) {
  std::vector<Points> out;
  BodyWorkspace ws = makeWorkspace(model);
  for (int f = 0; f < m.numFrames(); f += step) {
    bodyForward(model, m.frames[f], ws);
    out.push_back(ws.vertices);
  }
  return out;
}

/// Box triangles (outward CCW) into a scene as one object.
void addBox(Scene& s, Vec3 lo, Vec3 hi, const Mat3& R, const Vec3& t, const std::string& name, const std::string& cat,
            float headingDeg) {
  const int v0 = int(s.vertices.rows()), f0 = int(s.faces.rows());
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  appendBoxMesh(lo, hi, v, f);
  s.vertices.conservativeResize(v0 + int(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) s.vertices.row(v0 + int(i)) = (R * v[i] + t).transpose();
  s.faces.conservativeResize(f0 + int(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) s.faces.row(f0 + int(i)) = (f[i].array() + v0).transpose();
  SceneObject o;
  o.name = name;
  o.category = cat;
  o.firstTriangle = f0;
  o.triangleCount = int(f.size());
  o.headingDeg = headingDeg;
  s.objects.push_back(o);
  s.faceObject.resize(s.faces.rows(), int(s.objects.size()) - 1);
}
}  // namespace

SceneRecipe pairScene(const BodyModel& model, const Motion& motion, const MotionTrack& track,
                      const std::string& seatType, std::uint64_t seed, const PairingOptions& opts) {
  SceneRecipe rec;
  rec.seed = seed;
  rec.seatType = seatType;
  Rng rng(seed);
  const int n = motion.numFrames();
  const int step = 2;
  const std::vector<Points> frames = posedFrames(model, motion, step);

  // Swept floor region.
  float ax = 1e9f, az = 1e9f, bx = -1e9f, bz = -1e9f;
  for (const Points& v : frames)
    for (int i = 0; i < v.rows(); ++i) {
      ax = std::min(ax, v(i, 0)); bx = std::max(bx, v(i, 0));
      az = std::min(az, v(i, 2)); bz = std::max(bz, v(i, 2));
    }
  const float pad = 3.0f;
  Grid occ;
  occ.init(ax - pad, az - pad, bx + pad, bz + pad);
  for (const Points& v : frames)
    for (int i = 0; i < v.rows(); ++i) occ.mark(v(i, 0), v(i, 2));
  Grid blocked = occ.dilated(int(std::ceil(opts.clearance / kCell)));

  std::vector<RecipeObject> furniture;
  // Seats. Seated runs of ≥ 0.5 s whose mean pelvis positions lie within 0.35 m of each other
  // sat on one object (14_31 sits on the same stepstool twice, turned 60° apart): one seat per
  // such group, fitted to all of its runs (two overlapping seats would each cut into the body
  // sitting on the other).
  struct Run { int a, b; Vec3 c; };
  std::vector<std::vector<Run>> groups;
  const int minSeat = int(std::lround(0.5 * motion.fps));
  for (int i = 0; i < n && !seatType.empty();) {
    int j = i;
    while (j < n && track.state[j] == track.state[i]) ++j;
    if (track.state[i] == BodyState::Seated && j - i >= minSeat) {
      Vec3 c = Vec3::Zero();
      for (int k = i; k < j; ++k) c += track.pelvis[k];
      c /= float(j - i);
      c.y() = 0;
      bool joined = false;
      for (auto& g : groups)
        if (!joined && (g.front().c - c).norm() < 0.35f) { g.push_back({i, j, c}); joined = true; }
      if (!joined) groups.push_back({{i, j, c}});
    }
    i = j;
  }
  const int ext = int(motion.fps * 1.5f);
  for (const auto& g : groups) {
    // Heading of the longest run; centre and resting gluteus heights over all runs.
    const Run* longest = &g.front();
    for (const Run& r : g)
      if (r.b - r.a > longest->b - longest->a) longest = &r;
    const float hs = circularMeanDeg(track.headingDeg, longest->a, longest->b);
    Vec3 c = Vec3::Zero();
    std::vector<float> gy;
    for (const Run& r : g)
      for (int k = r.a; k < r.b; ++k) {
        c += track.pelvis[k];
        gy.push_back(track.gluteusMinY[k]);
      }
    c /= float(gy.size());
    c.y() = 0;
    std::sort(gy.begin(), gy.end());
    // Frames around the runs (±1.5 s): sitting down and standing up.
    std::vector<char> around(n, 0);
    for (const Run& r : g)
      for (int k = std::max(0, r.a - ext); k < std::min(n, r.b + ext); ++k) around[k] = 1;
    // Seat top: the median resting gluteus height, lowered to the 5th percentile of the gluteus
    // height over the frames around the runs whose pelvis is over the seat (the body dips lower
    // while sitting down or standing up than while seated), but never more than 2 cm below the
    // highest resting gluteus (jitter included): no seated frame hovers more than 2 cm above
    // the top, and the dips sink into it instead (≤ ~3 cm, like a cushion).
    float H = gy[gy.size() / 2];
    {
      std::vector<float> near;
      for (int k = 0; k < n; ++k) {
        if (!around[k]) continue;
        Vec3 d = track.pelvis[k] - c;
        if (std::hypot(d.x(), d.z()) < 0.12f && track.pelvis[k].y() < 0.9f * track.standingPelvisY)
          near.push_back(track.gluteusMinY[k]);
      }
      if (!near.empty()) {
        std::sort(near.begin(), near.end());
        H = std::min(H, near[near.size() / 20]);
      }
    }
    H = std::max(H + rng.range(-0.005f, 0.005f), gy.back() - 0.02f);
    SeatSize sz = seatSize(seatType, rng);
    const Mat3 Rt = rotationY<float>(-hs / kDeg);
    // Conflicting vertices (below the top, within the width): histogram of local z. Search
    // front edge, then depth, then width (narrower seats for motions that pass beside it).
    // Around the runs a vertex conflicts only 3 cm below the top (the accepted sit-down dips).
    const float zlo = -1.5f, bin = 0.01f;
    const int nb = 300;
    std::vector<int> hist(nb + 1);
    float bestF = 0.10f, bestD = sz.d, bestW = sz.w;
    int bestCount = 1 << 30;
    bool found = false;
    // Down to a single seat's width: a sofa or bench end in the way of the feet while the body
    // walks up to it at another heading (14_31's second sit) is narrowed like any other seat.
    const float minW = std::min(sz.w, 0.40f);
    for (float w = sz.w; w >= minW - 1e-4f && !found; w -= 0.15f) {
      std::fill(hist.begin(), hist.end(), 0);
      for (size_t fi = 0; fi < frames.size(); ++fi) {
        const Points& v = frames[fi];
        const float below = H - (around[fi * step] ? 0.03f : 0.01f);
        for (int q = 0; q < v.rows(); ++q) {
          if (v(q, 1) >= below) continue;
          Vec3 l = Rt * (Vec3(v.row(q).transpose()) - c);
          if (std::abs(l.x()) > w / 2) continue;
          int bb = int(std::floor((l.z() - zlo) / bin));
          if (bb >= 0 && bb < nb) hist[bb + 1]++;
        }
      }
      for (int bb = 1; bb <= nb; ++bb) hist[bb] += hist[bb - 1];
      auto count = [&](float z0, float z1) {
        int b0 = std::clamp(int(std::floor((z0 - zlo) / bin)), 0, nb), b1 = std::clamp(int(std::ceil((z1 - zlo) / bin)), 0, nb);
        return hist[b1] - hist[b0];
      };
      for (float d = sz.d; d >= 0.30f - 1e-4f && !found; d -= 0.02f)
        for (float zf = 0.14f; zf >= -0.04f - 1e-4f; zf -= 0.01f) {
          int k = count(zf - d, zf);
          if (k < bestCount) { bestCount = k; bestF = zf; bestD = d; bestW = w; }
          if (k <= 20) { found = true; break; }
        }
    }
    sz.w = bestW;
    RecipeObject seat;
    seat.type = seatType;
    seat.dims = Vec3(sz.w, std::max(0.05f, H), bestD);
    seat.headingDeg = hs;
    Vec3 cz = rotationY<float>(hs / kDeg) * Vec3(0, 0, bestF - bestD / 2);
    seat.pos = Vec3(c.x() + cz.x(), 0.f, c.z() + cz.z());
    // Backrest slab behind the seat when it clears the body.
    if (sz.back > 0) {
      int hits = 0;
      const float zb = bestF - bestD;
      for (const Points& v : frames)
        for (int q = 0; q < v.rows(); ++q) {
          Vec3 l = Rt * (Vec3(v.row(q).transpose()) - c);
          if (std::abs(l.x()) <= sz.w / 2 && l.z() >= zb - 0.08f && l.z() <= zb && l.y() >= H && l.y() <= H + sz.back)
            ++hits;
        }
      seat.backHeight = hits <= 5 ? sz.back : 0.f;
    }
    bool overlaps = false;
    for (const RecipeObject& o : furniture)
      if ((o.pos - seat.pos).norm() < 0.3f) overlaps = true;
    if (!overlaps) furniture.push_back(seat);
  }
  // Platforms under raised, still feet (not while seated).
  for (int side = 0; side < 2; ++side) {
    const std::vector<float>& sy = side ? track.rightSoleY : track.leftSoleY;
    const int ankle = side ? 8 : 7;
    BodyWorkspace ws = makeWorkspace(model);
    std::vector<char> still(n, 0);
    std::vector<Vec3> ank(n);
    for (int f = 0; f < n; ++f) {
      bodyForward(model, motion.frames[f], ws, ForwardOptions{false});
      ank[f] = ws.joints.row(ankle).transpose();
    }
    for (int f = 0; f < n; ++f) {
      int a = std::max(0, f - 2), b = std::min(n - 1, f + 2);
      float sp = b > a ? (ank[b] - ank[a]).norm() * motion.fps / float(b - a) : 0;
      still[f] = sy[f] > 0.08f && sp < 0.25f && track.state[f] != BodyState::Seated;
    }
    const auto& sole = model.contactParts.at(side ? "right_foot_sole" : "left_foot_sole");
    for (int i = 0; i < n;) {
      int j = i;
      while (j < n && still[j] == still[i]) ++j;
      if (still[i] && j - i >= 10) {
        std::vector<float> ys(sy.begin() + i, sy.begin() + j);
        std::nth_element(ys.begin(), ys.begin() + ys.size() / 2, ys.end());
        float top = ys[ys.size() / 2] - 0.005f;
        float lx = 1e9f, lz = 1e9f, hx = -1e9f, hz = -1e9f;
        for (int f = i; f < j; ++f) {
          bodyForward(model, motion.frames[f], ws);
          for (int q : sole) {
            lx = std::min(lx, ws.vertices(q, 0)); hx = std::max(hx, ws.vertices(q, 0));
            lz = std::min(lz, ws.vertices(q, 2)); hz = std::max(hz, ws.vertices(q, 2));
          }
        }
        RecipeObject p;
        p.type = "platform";
        p.dims = Vec3(hx - lx + 0.06f, top, hz - lz + 0.06f);
        p.pos = Vec3((lx + hx) / 2, 0.f, (lz + hz) / 2);
        // Keep it only if the rest of the motion stays clear of it.
        int hits = 0;
        for (const Points& v : frames)
          for (int q = 0; q < v.rows(); ++q)
            hits += v(q, 1) < top - 0.01f && std::abs(v(q, 0) - p.pos.x()) < p.dims.x() / 2 &&
                    std::abs(v(q, 2) - p.pos.z()) < p.dims.z() / 2;
        bool dup = hits > 20;
        for (RecipeObject& o : furniture)
          if (o.type == "platform" && (o.pos - p.pos).norm() < 0.15f && std::abs(o.dims.y() - p.dims.y()) < 0.05f) dup = true;
        if (!dup) furniture.push_back(p);
      }
      i = j;
    }
  }
  // Room: floor slab + walls around the swept region with a random margin.
  const float rx0 = ax - opts.clearance - rng.range(0.3f, 1.2f), rx1 = bx + opts.clearance + rng.range(0.3f, 1.2f);
  const float rz0 = az - opts.clearance - rng.range(0.3f, 1.2f), rz1 = bz + opts.clearance + rng.range(0.3f, 1.2f);
  const float cx = (rx0 + rx1) / 2, cz = (rz0 + rz1) / 2, W = rx1 - rx0, D = rz1 - rz0;
  rec.objects.push_back({"floor", Vec3(W + 2 * kWallT, kFloorT, D + 2 * kWallT), Vec3(cx, -kFloorT, cz), 0, 0});
  rec.objects.push_back({"wall", Vec3(W + 2 * kWallT, kWallH, kWallT), Vec3(cx, 0, rz0 - kWallT / 2), 0, 0});
  rec.objects.push_back({"wall", Vec3(W + 2 * kWallT, kWallH, kWallT), Vec3(cx, 0, rz1 + kWallT / 2), 0, 0});
  rec.objects.push_back({"wall", Vec3(kWallT, kWallH, D), Vec3(rx0 - kWallT / 2, 0, cz), 0, 0});
  rec.objects.push_back({"wall", Vec3(kWallT, kWallH, D), Vec3(rx1 + kWallT / 2, 0, cz), 0, 0});
  for (const RecipeObject& o : furniture) {
    rec.objects.push_back(o);
    rectMark(blocked, o, 0.05f);
  }
  // Distractors.
  static const char* kTypes[] = {"table", "cabinet", "shelf", "chair", "stool", "sofa"};
  const int nd = opts.distractorsMin + rng.below(opts.distractorsMax - opts.distractorsMin + 1);
  for (int k = 0; k < nd; ++k) {
    for (int attempt = 0; attempt < 60; ++attempt) {
      RecipeObject o;
      o.type = kTypes[rng.below(6)];
      if (o.type == "table") o.dims = Vec3(rng.range(0.8f, 1.6f), rng.range(0.7f, 0.78f), rng.range(0.6f, 0.9f));
      else if (o.type == "cabinet") o.dims = Vec3(rng.range(0.6f, 1.2f), rng.range(0.6f, 1.0f), rng.range(0.4f, 0.55f));
      else if (o.type == "shelf") o.dims = Vec3(rng.range(0.6f, 1.0f), rng.range(1.4f, 2.0f), rng.range(0.3f, 0.4f));
      else if (o.type == "sofa") { o.dims = Vec3(rng.range(1.6f, 2.1f), rng.range(0.40f, 0.46f), rng.range(0.55f, 0.65f)); o.backHeight = 0.4f; }
      else if (o.type == "chair") { o.dims = Vec3(0.48f, rng.range(0.42f, 0.48f), 0.46f); o.backHeight = 0.45f; }
      else o.dims = Vec3(0.38f, rng.range(0.45f, 0.65f), 0.38f);
      o.headingDeg = 90.f * float(rng.below(4)) + rng.range(-10.f, 10.f);
      const float m = std::max(o.dims.x(), o.dims.z()) / 2 + 0.05f;
      if (rx1 - rx0 < 2 * m || rz1 - rz0 < 2 * m) break;
      o.pos = Vec3(rng.range(rx0 + m, rx1 - m), 0.f, rng.range(rz0 + m, rz1 - m));
      RecipeObject foot = o;
      foot.dims.z() += o.backHeight > 0 ? 0.16f : 0.f;  // backrest slab behind
      if (rectHits(blocked, foot, 0.f)) continue;
      rectMark(blocked, foot, 0.05f);
      o.type = "distractor_" + o.type;
      rec.objects.push_back(o);
      break;
    }
  }
  return rec;
}

Scene recipeScene(const SceneRecipe& recipe, const std::string& name) {
  Scene s;
  s.source = name;
  s.vertices.resize(0, 3);
  s.faces.resize(0, 3);
  int idx = 0;
  for (const RecipeObject& o : recipe.objects) {
    const Mat3 R = rotationY<float>(o.headingDeg / kDeg);
    const Vec3 lo(-o.dims.x() / 2, 0, -o.dims.z() / 2), hi(o.dims.x() / 2, o.dims.y(), o.dims.z() / 2);
    std::string cat = o.type.rfind("distractor_", 0) == 0 ? o.type.substr(11) : o.type;
    const std::string nm = o.type + "_" + std::to_string(idx++);
    addBox(s, lo, hi, R, o.pos, nm, cat, o.headingDeg);
    const bool seat = cat == "chair" || cat == "sofa" || cat == "bench" || cat == "stool";
    if (seat) {
      Affordance a;
      a.kind = Affordance::Kind::Seat;
      a.center = o.pos + Vec3(0, o.dims.y(), 0);
      a.halfWidth = o.dims.x() / 2;
      a.halfDepth = o.dims.z() / 2;
      a.headingDeg = o.headingDeg;
      s.objects.back().affordances.push_back(a);
    }
    if (o.backHeight > 0) {
      // Slab behind the seat block from the floor to seat top + backHeight (touching it).
      const Vec3 blo(-o.dims.x() / 2, 0, -o.dims.z() / 2 - 0.08f), bhi(o.dims.x() / 2, o.dims.y() + o.backHeight, -o.dims.z() / 2);
      addBox(s, blo, bhi, R, o.pos, nm + "_back", cat, o.headingDeg);
    }
  }
  s.updateObjectBounds();
  return s;
}

std::string recipeToJson(const SceneRecipe& r) {
  nlohmann::json j;
  j["seed"] = r.seed;
  j["seat_type"] = r.seatType;
  nlohmann::json objs = nlohmann::json::array();
  for (const RecipeObject& o : r.objects) {
    nlohmann::json x;
    x["type"] = o.type;
    x["dims"] = {o.dims.x(), o.dims.y(), o.dims.z()};
    x["pos"] = {o.pos.x(), o.pos.y(), o.pos.z()};
    x["heading"] = o.headingDeg;
    if (o.backHeight > 0) x["back_height"] = o.backHeight;
    objs.push_back(x);
  }
  j["objects"] = objs;
  return j.dump();
}

PairingMetrics measurePairing(const BodyModel& model, const Motion& motion, const MotionTrack& track,
                              const Scene& scene, const std::vector<char>& walkFrame, int frameStep) {
  PairingMetrics m;
  SdfOptions so;
  so.voxel = 0.02f;
  so.threads = 1;
  const SceneSDF sdf = SceneSDF::build(scene, so);
  const auto& glute = model.contactParts.at("gluteus");
  BodyWorkspace ws = makeWorkspace(model);
  const int V = model.numVertices();
  std::vector<float> d(V);
  int all = 0;
  for (int f = 0; f < motion.numFrames(); f += std::max(1, frameStep)) {
    bodyForward(model, motion.frames[f], ws);
    int below2 = 0, below0 = 0, above = 0;
    for (int i = 0; i < V; ++i) {
      d[i] = sdf.distance(Vec3(ws.vertices.row(i).transpose()));
      below2 += d[i] < -0.02f;
      below0 += d[i] < 0.f;
      above += d[i] < 0.f && ws.vertices(i, 1) > 0.005f;
    }
    m.allPenetrationMean += double(below2) / V;
    ++all;
    if (track.state[f] == BodyState::Seated) {
      float g = 1e9f;
      for (int i : glute) g = std::min(g, std::abs(d[i]));
      ++m.seatedFrames;
      m.seatedFramesInContact += g <= 0.03f;
      m.gluteusDistMeanM += g;
      m.gluteusDistMaxM = std::max(m.gluteusDistMaxM, double(g));
      m.seatedPenetrationMean += double(below2) / V;
      m.seatedPenetrationMax = std::max(m.seatedPenetrationMax, double(below2) / V);
    }
    if (f < int(walkFrame.size()) && walkFrame[f]) {
      ++m.walkFrames;
      m.walkPenetrationMean += double(below0) / V;
      m.walkPenetrationMax = std::max(m.walkPenetrationMax, double(below0) / V);
      m.walkFurniturePenetrationMean += double(above) / V;
      m.walkFurniturePenetrationMax = std::max(m.walkFurniturePenetrationMax, double(above) / V);
    }
  }
  if (m.seatedFrames) { m.gluteusDistMeanM /= m.seatedFrames; m.seatedPenetrationMean /= m.seatedFrames; }
  if (m.walkFrames) { m.walkPenetrationMean /= m.walkFrames; m.walkFurniturePenetrationMean /= m.walkFrames; }
  if (all) m.allPenetrationMean /= all;
  return m;
}

}  // namespace lm
