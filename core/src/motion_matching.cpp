// Motion matching along a route. Contract in motion_matching.h.
#include "longmotion/motion_matching.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "longmotion/nn/safetensors.h"
#include "longmotion/portable_math.h"
#include "longmotion/rotations.h"

namespace lm {

namespace {

constexpr float kFps = 30.f;
constexpr float kPi = 3.14159265358979f;

float wrapAngle(float a) {
  while (a > kPi) a -= 2.f * kPi;
  while (a < -kPi) a += 2.f * kPi;
  return a;
}

/// The route as an arc-length parameterized polyline.
class Route {
 public:
  explicit Route(const std::vector<FloorXZ>& pts) {
    for (const FloorXZ& p : pts)
      if (pts_.empty() || (p - pts_.back()).norm() > 1e-4f) pts_.push_back(p);
    if (pts_.size() == 1) pts_.push_back(pts_.front());
    arc_.assign(pts_.size(), 0.f);
    for (size_t i = 1; i < pts_.size(); ++i) arc_[i] = arc_[i - 1] + (pts_[i] - pts_[i - 1]).norm();
  }
  float length() const { return arc_.back(); }
  FloorXZ at(float s) const {
    s = std::clamp(s, 0.f, length());
    size_t i = segmentOf(s);
    const float len = arc_[i + 1] - arc_[i];
    const float u = len > 0 ? (s - arc_[i]) / len : 0.f;
    return pts_[i] + u * (pts_[i + 1] - pts_[i]);
  }
  /// Unit direction of travel averaged over [s − w, s + w] (chord), so corners turn gradually.
  FloorXZ tangent(float s, float w) const {
    FloorXZ d = at(s + w) - at(s - w);
    if (d.norm() < 1e-5f) {
      const size_t i = segmentOf(std::clamp(s, 0.f, length()));
      d = pts_[i + 1] - pts_[i];
    }
    const float n = d.norm();
    return n > 1e-6f ? FloorXZ(d / n) : FloorXZ(0.f, 1.f);
  }
  /// Arc length of the point of the route nearest p, searched within [lo, hi].
  float project(const FloorXZ& p, float lo, float hi) const {
    lo = std::max(0.f, lo), hi = std::min(length(), hi);
    float best = lo, bestD = 1e30f;
    for (size_t i = 0; i + 1 < pts_.size(); ++i) {
      if (arc_[i + 1] < lo || arc_[i] > hi) continue;
      const FloorXZ a = pts_[i], ab = pts_[i + 1] - a;
      const float len2 = ab.squaredNorm();
      float u = len2 > 0 ? (p - a).dot(ab) / len2 : 0.f;
      u = std::clamp(u, 0.f, 1.f);
      const float s = std::clamp(arc_[i] + u * std::sqrt(len2), lo, hi);
      const float d = (at(s) - p).squaredNorm();
      if (d < bestD) bestD = d, best = s;
    }
    return best;
  }

 private:
  size_t segmentOf(float s) const {
    size_t i = size_t(std::upper_bound(arc_.begin(), arc_.end(), s) - arc_.begin());
    i = i == 0 ? 0 : i - 1;
    return std::min(i, pts_.size() - 2);
  }
  std::vector<FloorXZ> pts_;
  std::vector<float> arc_;
};

float headingOfDir(const FloorXZ& d) { return float(pm::atan2(d.x(), d.y())); }

FloorXZ toLocal(const FloorXZ& v, float heading) {  // R_y(−heading) applied to (x, z)
  const float c = float(pm::cos(heading)), s = float(pm::sin(heading));
  return FloorXZ(c * v.x() - s * v.y(), s * v.x() + c * v.y());
}
FloorXZ toWorld(const FloorXZ& v, float heading) {
  const float c = float(pm::cos(heading)), s = float(pm::sin(heading));
  return FloorXZ(c * v.x() + s * v.y(), -s * v.x() + c * v.y());
}

}  // namespace

// ------------------------------------------------------------------ the database file

const char* transitionKindName(TransitionKind k) { return k == TransitionKind::SitDown ? "sit_down" : "stand_up"; }

int MotionDatabase::clipOf(int f) const {
  const auto it = std::upper_bound(clipStart.begin(), clipStart.end(), f);
  return std::max(0, int(it - clipStart.begin()) - 1);
}

std::string MotionDatabase::toBytes() const {
  using nn::Shape;
  using nn::Tensor;
  const Tensor d = Tensor::from(Shape{frames, kMatchFrame}, data);
  const Tensor f = Tensor::from(Shape{frames, kMatchFeatures}, features);
  const Tensor m = Tensor::from(Shape{kMatchFeatures}, featureMean), s = Tensor::from(Shape{kMatchFeatures}, featureScale);
  // clip lengths (< 2048 frames each: exact in F16), not start indices (which are not)
  std::vector<float> lengths, search(searchable.begin(), searchable.end());
  for (int c = 0; c < clips(); ++c) lengths.push_back(float(clipStart[size_t(c + 1)] - clipStart[size_t(c)]));
  const Tensor c = Tensor::from(Shape{int(lengths.size())}, lengths), q = Tensor::from(Shape{frames}, search);
  std::string names;
  for (size_t i = 0; i < clipNames.size(); ++i) names += (i ? "\n" : "") + clipNames[i];
  // transitions: frames stacked, and per clip (kind, frames, seated height)
  std::vector<float> tf, ti;
  std::string tnames;
  for (size_t i = 0; i < transitions.size(); ++i) {
    const TransitionClip& t = transitions[i];
    tf.insert(tf.end(), t.data.begin(), t.data.end());
    ti.insert(ti.end(), {float(int(t.kind)), float(t.frames), t.seatedHeight});
    tnames += (i ? "\n" : "") + t.name;
  }
  const Tensor tF = Tensor::from(Shape{int(tf.size() / kTransitionFrame), kTransitionFrame}, tf);
  const Tensor tI = Tensor::from(Shape{int(transitions.size()), 3}, ti);
  std::string bytes = nn::encodeSafetensors({{"frames", &d}, {"features", &f}, {"feature_mean", &m}, {"feature_scale", &s},
                                             {"clip_frames", &c}, {"searchable", &q}, {"transition_frames", &tF},
                                             {"transition_info", &tI}},
                                            nn::Dtype::F16,
                                            {{"format", "longmotion-motion-database-1"}, {"clips", names}, {"transitions", tnames}});
  return bytes;
}

MotionDatabase MotionDatabase::fromBytes(const std::string& bytes, const std::string& source) {
  std::map<std::string, std::string> meta;
  const auto t = nn::decodeSafetensors(bytes, source, &meta);
  if (meta["format"] != "longmotion-motion-database-1")
    throw Error(source + ": not a longmotion motion database (metadata format '" + meta["format"] + "')");
  auto get = [&](const char* name, int rank, int cols) -> const nn::Tensor& {
    const auto it = t.find(name);
    if (it == t.end()) throw Error(source + ": tensor '" + name + "' is missing");
    if (it->second.shape.rank != rank || (cols > 0 && it->second.shape.cols() != cols))
      throw Error(source + ": tensor '" + name + "' has shape " + it->second.shape.str());
    if (!it->second.data.allFinite()) throw Error(source + ": tensor '" + name + "' has non-finite values");
    return it->second;
  };
  MotionDatabase db;
  db.source = source;
  const nn::Tensor& d = get("frames", 2, kMatchFrame);
  const nn::Tensor& f = get("features", 2, kMatchFeatures);
  db.frames = d.shape[0];
  if (f.shape[0] != db.frames) throw Error(source + ": frames and features disagree in length");
  auto values = [](const nn::Tensor& x) { return std::vector<float>(x.ptr(), x.ptr() + x.numel()); };
  db.data = values(d), db.features = values(f);
  db.featureMean = values(get("feature_mean", 1, kMatchFeatures));
  db.featureScale = values(get("feature_scale", 1, kMatchFeatures));
  for (float v : db.featureScale)
    if (!(v > 0)) throw Error(source + ": feature_scale must be positive");
  const nn::Tensor& c = get("clip_frames", 1, 0);
  db.clipStart = {0};
  for (float v : values(c)) {
    if (!(v >= 1 && v < 2048)) throw Error(source + ": clip_frames must be within [1, 2047]");
    db.clipStart.push_back(db.clipStart.back() + int(std::lround(v)));
  }
  if (db.clipStart.size() < 2 || db.clipStart.back() != db.frames)
    throw Error(source + ": clip_frames do not add up to the frame count");
  const nn::Tensor& q = get("searchable", 1, db.frames);
  for (float v : values(q)) db.searchable.push_back(v > 0.5f ? 1 : 0);
  std::istringstream names(meta["clips"]);
  for (std::string line; std::getline(names, line);) db.clipNames.push_back(line);
  const nn::Tensor& tF = get("transition_frames", 2, kTransitionFrame);
  const nn::Tensor& tI = get("transition_info", 2, 3);
  std::istringstream tnames(meta["transitions"]);
  int row = 0;
  for (int i = 0; i < tI.shape[0]; ++i) {
    const float* info = tI.ptr() + size_t(i) * 3;
    TransitionClip t;
    const int kind = int(std::lround(info[0]));
    t.frames = int(std::lround(info[1]));
    if (kind < 0 || kind >= kTransitionKinds || t.frames < 2 || t.frames > 2047 || row + t.frames > tF.shape[0])
      throw Error(source + ": transition " + std::to_string(i) + " has a bad kind or frame count");
    t.kind = TransitionKind(kind);
    t.seatedHeight = info[2];
    std::getline(tnames, t.name);
    t.data.assign(tF.ptr() + size_t(row) * kTransitionFrame, tF.ptr() + size_t(row + t.frames) * kTransitionFrame);
    row += t.frames;
    db.transitions.push_back(std::move(t));
  }
  if (row != tF.shape[0]) throw Error(source + ": transition frames do not add up");
  return db;
}

MotionDatabase MotionDatabase::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return fromBytes(ss.str(), path);
}

// ------------------------------------------------------------------ matching

namespace {

struct Playback {
  const MotionDatabase& db;
  const float* frame(int f) const { return db.data.data() + size_t(f) * kMatchFrame; }
  const float* feat(int f) const { return db.features.data() + size_t(f) * kMatchFeatures; }
};

/// The `rank`-th nearest searchable frame (0 = nearest; frames of one clip within 10 frames of a
/// better one do not count) to the query; the pose part with or without the ankle positions.
int nearestFrame(const MotionDatabase& db, const float* query, bool velocitiesOnly, int rank = 0) {
  std::array<std::pair<float, int>, 4> best;
  best.fill({1e30f, -1});
  const int keep = std::min(rank, 3) + 1;
  for (int f = 0; f < db.frames; ++f) {
    if (!db.searchable[size_t(f)]) continue;
    const float* x = db.features.data() + size_t(f) * kMatchFeatures;
    float d = 0;
    for (int k = 0; k < kMatchTrajectory; ++k) d += (x[k] - query[k]) * (x[k] - query[k]);
    for (int k = velocitiesOnly ? kMatchTrajectory + 6 : kMatchTrajectory; k < kMatchFeatures; ++k)
      d += (x[k] - query[k]) * (x[k] - query[k]);
    if (d >= best[size_t(keep - 1)].first) continue;
    bool near = false;  // the same moment of the same clip as a kept one
    for (int i = 0; i < keep && !near; ++i) {
      const int g = best[size_t(i)].second;
      if (g >= 0 && std::abs(g - f) <= 10 && db.clipOf(g) == db.clipOf(f)) {
        near = true;
        if (d < best[size_t(i)].first) best[size_t(i)] = {d, f};
      }
    }
    if (near) {
      std::sort(best.begin(), best.begin() + keep);
      continue;
    }
    best[size_t(keep - 1)] = {d, f};
    std::sort(best.begin(), best.begin() + keep);
  }
  for (int i = keep - 1; i >= 0; --i)
    if (best[size_t(i)].second >= 0) return best[size_t(i)].second;
  return -1;
}

// splitmix64: the seed's variation, the same on every platform
double unitOf(std::uint64_t& s) {
  s += 0x9E3779B97F4A7C15ull;
  std::uint64_t z = s;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return double(z >> 11) / 9007199254740992.0;
}

}  // namespace

std::vector<BodyVec> placeTransition(const MotionDatabase& db, TransitionKind kind, const FloorXZ& seated, float headingRad,
                                     float seatedPelvisHeight, float floorY, const Vec3& restPelvis, int* chosen) {
  if (!seated.allFinite() || !std::isfinite(headingRad) || !std::isfinite(seatedPelvisHeight) || !std::isfinite(floorY) ||
      !restPelvis.allFinite() || !(restPelvis.y() > 0.1f))
    throw Error("transition: a placement value is not finite");
  const float H = restPelvis.y();
  int best = -1;
  float bestD = 1e30f;
  for (size_t i = 0; i < db.transitions.size(); ++i) {
    if (db.transitions[i].kind != kind) continue;
    const float d = std::abs(db.transitions[i].seatedHeight * H - seatedPelvisHeight);
    if (d < bestD) bestD = d, best = int(i);
  }
  if (best < 0) throw Error(std::string("transition: the motion database has no ") + transitionKindName(kind) + " clip");
  if (chosen) *chosen = best;
  const TransitionClip& t = db.transitions[size_t(best)];
  // standing height: the frame farthest from the seated end
  const int standFrame = kind == TransitionKind::SitDown ? 0 : t.frames - 1;
  const float hStand = t.data[size_t(standFrame) * kTransitionFrame + 2], hSeat = t.seatedHeight;
  const float dy = seatedPelvisHeight / H - hSeat;  // pelvis heights
  const Mat3 Ry = rotationY<float>(headingRad);
  std::vector<BodyVec> out(size_t(t.frames), BodyVec::Zero());
  for (int f = 0; f < t.frames; ++f) {
    const float* x = t.data.data() + size_t(f) * kTransitionFrame;
    const float u = hStand - hSeat > 1e-3f ? std::clamp((hStand - x[2]) / (hStand - hSeat), 0.f, 1.f) : 1.f;
    const FloorXZ p = seated + toWorld(FloorXZ(x[0], x[1]) * H, headingRad);
    const Vec3 pelvis(p.x(), floorY + (x[2] + u * dy) * H, p.y());
    BodyVec& v = out[size_t(f)];
    v.segment<3>(0) = pelvis - restPelvis;
    matrixToRot6d<float>(Mat3(Ry * rot6dToMatrix<float>(x + 3)), v.data() + 3);
    v.segment<kPoseLatent>(9) = Eigen::Map<const Eigen::Matrix<float, kPoseLatent, 1>>(x + 9);
  }
  return out;
}

LocomotionResult matchLocomotion(const MotionDatabase& db, const std::vector<FloorXZ>& route, float floorY,
                                 const Vec3& restPelvis, const LocomotionOptions& o) {
  if (db.frames <= 0 || db.clips() < 1) throw Error("motion matching: the motion database is empty");
  if (route.size() < 2) throw Error("motion matching: the route needs at least 2 points");
  for (const FloorXZ& p : route)
    if (!p.allFinite()) throw Error("motion matching: the route has a non-finite point");
  if (!std::isfinite(floorY) || !restPelvis.allFinite() || !(restPelvis.y() > 0.1f))
    throw Error("motion matching: floor or rest pelvis is not finite");
  if (!(o.cruiseSpeed > 0.1f) || !(o.accel > 0.1f) || o.searchInterval < 1 || !(o.blendHalflife > 0))
    throw Error("motion matching: options out of range");
  const Route path(route);
  const float L = path.length(), H = restPelvis.y();
  std::uint64_t rng = o.seed;
  const float cruise = o.seed ? o.cruiseSpeed * float(0.92 + 0.16 * unitOf(rng)) : o.cruiseSpeed;
  const int startRank = o.seed ? int(unitOf(rng) * 4.0) : 0;
  const Playback pb{db};
  LocomotionResult res;

  FloorXZ P = path.at(0.f);
  float heading = o.startHeadingRad ? *o.startHeadingRad : headingOfDir(path.tangent(0.f, 0.3f));
  float s = 0.f;          // arc length of the root's projection
  float vd = 0.f;         // the speed the route is walked at now (desired)
  int cur = -1;           // database frame playing
  // inertialization offsets: latent, height ratio, tilt (as a quaternion), and their age
  Eigen::Matrix<float, kPoseLatent, 1> offP = Eigen::Matrix<float, kPoseLatent, 1>::Zero();
  float offH = 0.f;
  Eigen::Quaternionf offR = Eigen::Quaternionf::Identity();
  const float decayPerFrame = float(pm::exp(-0.69314718 / (double(o.blendHalflife) * kFps)));
  float decay = 0.f;
  // a walk that has not settled by then ends (and is moved onto the end): at least 0.4 m/s plus
  // 6 s for starting, stopping and turning
  const int maxFrames = std::max(2, int(std::min(o.maxSeconds, L / 0.4f + 6.f) * kFps));
  int settled = 0, near = 0;

  // the output of the frame playing now, offsets applied
  auto outputOf = [&](int f, float w, Eigen::Matrix<float, kPoseLatent, 1>& lat, float& hr, Mat3& tilt) {
    const float* x = pb.frame(f);
    hr = x[0] + w * offH;
    lat = Eigen::Map<const Eigen::Matrix<float, kPoseLatent, 1>>(x + 7) + w * offP;
    const Mat3 T = rot6dToMatrix<float>(x + 1);
    tilt = slerp<float>(Eigen::Quaternionf::Identity(), offR, w).normalized().toRotationMatrix() * T;
  };

  float query[kMatchFeatures];
  for (int i = 0; i < maxFrames; ++i) {
    // ---- the route ahead: speed profile (accelerate, cruise, stop at the end) and future points
    const float remaining = std::max(0.f, L - s);
    const bool mustSearch = cur < 0 || cur + 1 >= db.clipStart[size_t(db.clipOf(cur) + 1)];
    if (i % o.searchInterval == 0 || mustSearch) {
      float sk = s, v = vd;
      int k = 0;
      for (size_t j = 0; j < kMatchTrajectoryFrames.size(); ++j) {
        for (; k < kMatchTrajectoryFrames[j]; ++k) {
          const float vStop = float(std::sqrt(std::max(0.0, 2.0 * o.accel * double(L - sk))));
          v = std::min({cruise, v + o.accel / kFps, vStop});
          sk = std::min(L, sk + v / kFps);
        }
        const FloorXZ d = toLocal(path.at(sk) - P, heading) / H;
        float dirH;
        if (L - sk < 0.6f && o.endHeadingRad) {
          const float u = std::clamp((0.6f - (L - sk)) / 0.6f, 0.f, 1.f);
          const float ht = headingOfDir(path.tangent(sk, 0.3f));
          dirH = ht + u * wrapAngle(*o.endHeadingRad - ht);
        } else {
          dirH = headingOfDir(path.tangent(sk, 0.3f));
        }
        const FloorXZ dir = toLocal(FloorXZ(float(pm::sin(dirH)), float(pm::cos(dirH))), heading);
        query[2 * j] = d.x(), query[2 * j + 1] = d.y();
        query[6 + 2 * j] = dir.x(), query[6 + 2 * j + 1] = dir.y();
      }
      for (int q = 0; q < kMatchTrajectory; ++q) query[q] = (query[q] - db.featureMean[size_t(q)]) / db.featureScale[size_t(q)];
      int best;
      if (cur < 0) {
        // standing start: feet and pelvis at rest (velocities zero), the trajectory as above
        for (int q = kMatchTrajectory; q < kMatchFeatures; ++q) query[q] = -db.featureMean[size_t(q)] / db.featureScale[size_t(q)];
        best = nearestFrame(db, query, true, startRank);
      } else {
        const float* x = pb.feat(mustSearch ? cur : cur + 1);
        for (int q = kMatchTrajectory; q < kMatchFeatures; ++q) query[q] = x[q];
        best = nearestFrame(db, query, false);
      }
      ++res.searches;
      const int next = mustSearch ? -1 : cur + 1;
      if (best >= 0 && !(next >= 0 && db.clipOf(best) == db.clipOf(next) && std::abs(best - next) <= 3)) {
        if (cur >= 0) {  // inertialize: the new frame plus the offset to what would have played
          Eigen::Matrix<float, kPoseLatent, 1> lat;
          float hr;
          Mat3 tilt;
          outputOf(next >= 0 ? next : cur, decay * decayPerFrame, lat, hr, tilt);
          const float* x = pb.frame(best);
          offP = lat - Eigen::Map<const Eigen::Matrix<float, kPoseLatent, 1>>(x + 7);
          offH = hr - x[0];
          offR = matrixToQuaternion<float>(Mat3(tilt * rot6dToMatrix<float>(x + 1).transpose()));
          decay = 1.f;
          ++res.switches;
        }
        cur = best;
      } else if (next >= 0) {
        cur = next;
        decay *= decayPerFrame;
      }
    } else {
      cur += 1;
      decay *= decayPerFrame;
    }

    // ---- output this frame
    Eigen::Matrix<float, kPoseLatent, 1> lat;
    float hr;
    Mat3 tilt;
    outputOf(cur, decay, lat, hr, tilt);
    BodyVec v = BodyVec::Zero();
    const Mat3 R = rotationY<float>(heading) * tilt;
    const Vec3 pelvis(P.x(), floorY + hr * H, P.y());
    v.segment<3>(0) = pelvis - restPelvis;
    matrixToRot6d<float>(R, v.data() + 3);
    v.segment<kPoseLatent>(9) = lat;
    res.frames.push_back(v);

    // ---- advance the root by the captured root motion, then pull it toward the route
    const float* x = pb.frame(cur);
    P += toWorld(FloorXZ(x[1 + 6 + kPoseLatent], x[2 + 6 + kPoseLatent]), heading) * H;
    heading = wrapAngle(heading + x[3 + 6 + kPoseLatent]);
    const float vStop = float(std::sqrt(std::max(0.0, 2.0 * o.accel * double(remaining))));
    vd = std::min({cruise, vd + o.accel / kFps, vStop});
    s = path.project(P, s - 0.2f, s + 1.0f);
    const FloorXZ onRoute = path.at(s), t = path.tangent(s, 0.3f);
    const FloorXZ off = P - onRoute;
    const FloorXZ lateral = off - off.dot(t) * t;
    P -= o.lateralPull * lateral;
    if (vd > 0.3f) heading = wrapAngle(heading + o.headingPull * wrapAngle(headingOfDir(path.tangent(s + 0.2f, 0.3f)) - heading));
    if (L - s < 0.3f) P += 0.1f * (path.at(L) - P) * (1.f - (L - s) / 0.3f);
    // arrived: at the end and the captured root (nearly) still for a third of a second
    const float rootSpeed = FloorXZ(x[1 + 6 + kPoseLatent], x[2 + 6 + kPoseLatent]).norm() * H * kFps;
    settled = (L - s < 0.05f && (P - path.at(L)).norm() < 0.08f && rootSpeed < 0.25f) ? settled + 1 : 0;
    if (settled >= 10 && int(res.frames.size()) >= 2) break;
    // within 15 cm of the end: at most 2.5 s more to stop and turn (stepping on the spot ends)
    near = (P - path.at(L)).norm() < 0.15f ? near + 1 : near;
    if (near >= 75) break;
  }
  // end exactly at the route's end (and its end heading, when given): the residual is eased in
  // over the last second
  const FloorXZ endP = path.at(L);
  BodyVec& last = res.frames.back();
  const FloorXZ lastP(last[0] + restPelvis.x(), last[2] + restPelvis.z());
  const FloorXZ err = endP - lastP;
  res.endCorrectionM = err.norm();
  const int n = std::min<int>(int(res.frames.size()) - 1, 30);
  for (int k = 0; k < n; ++k) {
    const float u = float(k + 1) / float(n), w = u * u * (3.f - 2.f * u);
    BodyVec& f = res.frames[res.frames.size() - size_t(n) + size_t(k)];
    f[0] += w * err.x(), f[2] += w * err.y();
  }
  return res;
}

}  // namespace lm
