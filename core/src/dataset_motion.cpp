// Motion analysis for the datasets: per-frame body state, segment windows and their classes,
// canonicalization to a segment start. Contracts in dataset.h.
#include <algorithm>
#include <cmath>

#include "longmotion/dataset.h"
#include "longmotion/rotations.h"

namespace lm {

namespace {
constexpr float kPi = 3.14159265358979f;
constexpr float kDeg = 180.0f / kPi;

float wrapDeg(float d) {
  while (d > 180.f) d -= 360.f;
  while (d <= -180.f) d += 360.f;
  return d;
}

float minY(const Points& v, const std::vector<int>& idx) {
  float m = 1e9f;
  for (int i : idx) m = std::min(m, v(i, 1));
  return m;
}

float percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t k = size_t(std::clamp(q, 0.0, 1.0) * double(v.size() - 1) + 0.5);
  return v[k];
}
}  // namespace

const char* bodyStateName(BodyState s) {
  switch (s) {
    case BodyState::Standing: return "standing";
    case BodyState::Seated: return "seated";
    case BodyState::Floor: return "floor";
    case BodyState::Lying: return "lying";
  }
  return "?";
}

const char* segmentClassName(SegmentClass c) {
  static const char* names[kSegmentClasses] = {"walk", "turn", "jump", "other", "sit_down", "stand_up", "lie_down", "get_up"};
  return names[int(c)];
}

MotionTrack analyzeMotion(const BodyModel& model, const Motion& motion, const std::string& what) {
  const int n = motion.numFrames();
  if (n == 0) throw Error(what + ": motion has no frames");
  auto part = [&](const char* name) -> const std::vector<int>& {
    auto it = model.contactParts.find(name);
    if (it == model.contactParts.end() || it->second.empty())
      throw Error(what + ": body model '" + model.name + "' lacks the contact part '" + name + "'");
    return it->second;
  };
  const auto& glute = part("gluteus");
  const auto& lsole = part("left_foot_sole");
  const auto& rsole = part("right_foot_sole");
  MotionTrack tr;
  tr.pelvis.resize(n);
  tr.headingDeg.resize(n);
  tr.gluteusMinY.resize(n);
  tr.leftSoleY.resize(n);
  tr.rightSoleY.resize(n);
  tr.trunkTiltDeg.resize(n);
  tr.thighTiltDeg.resize(n);
  tr.kneeMinY.resize(n);
  tr.state.assign(n, BodyState::Standing);
  BodyWorkspace ws = makeWorkspace(model);
  for (int f = 0; f < n; ++f) {
    const BodyParams& p = motion.frames[f];
    bodyForward(model, p, ws);
    auto J = [&](int j) { return Vec3(ws.joints.row(j).transpose()); };
    tr.pelvis[f] = J(0);
    tr.headingDeg[f] = headingOf<float>(rot6dToMatrix<float>(p.r.data())) * kDeg;
    tr.gluteusMinY[f] = minY(ws.vertices, glute);
    tr.leftSoleY[f] = minY(ws.vertices, lsole);
    tr.rightSoleY[f] = minY(ws.vertices, rsole);
    Vec3 trunk = J(12) - J(0);
    tr.trunkTiltDeg[f] = std::acos(std::clamp(trunk.normalized().y(), -1.f, 1.f)) * kDeg;
    float tilt = 0;
    for (int s = 0; s < 2; ++s) {
      Vec3 th = J(4 + s) - J(1 + s);
      tilt += std::asin(std::clamp(std::abs(th.normalized().y()), 0.f, 1.f)) * kDeg;
    }
    tr.thighTiltDeg[f] = tilt / 2;
    tr.kneeMinY[f] = std::min(J(4).y(), J(5).y());
  }
  std::vector<float> py(n);
  for (int f = 0; f < n; ++f) py[f] = tr.pelvis[f].y();
  tr.standingPelvisY = percentile(py, 0.9);
  const float hs = tr.standingPelvisY;
  std::vector<BodyState> raw(n);
  for (int f = 0; f < n; ++f) {
    int a = std::max(0, f - 5), b = std::min(n - 1, f + 5);
    float speed = b > a ? (tr.pelvis[b] - tr.pelvis[a]).norm() * motion.fps / float(b - a) : 0.f;
    float y = py[f];
    BodyState s = BodyState::Standing;
    if (y < 0.35f && tr.trunkTiltDeg[f] > 60.f) s = BodyState::Lying;
    else if (y < 0.45f * hs && (tr.kneeMinY[f] < 0.15f || tr.gluteusMinY[f] < 0.15f)) s = BodyState::Floor;
    // Seated means resting on the seat: a pelvis still moving faster than 0.2 m/s is settling
    // down or already rising (75_17, 14_31: the gluteus dips or hovers 3–5 cm off its resting
    // height at 0.2–0.35 m/s), which no single seat top can fit.
    else if (y < 0.82f * hs && tr.thighTiltDeg[f] < 45.f && tr.gluteusMinY[f] > 0.2f && speed < 0.2f)
      s = BodyState::Seated;
    raw[f] = s;
  }
  // Absorb runs shorter than 0.3 s into the preceding state (the first run into the next).
  const int minRun = std::max(1, int(std::lround(0.3 * motion.fps)));
  std::vector<BodyState> st = raw;
  for (int pass = 0; pass < 2; ++pass) {
    int i = 0;
    while (i < n) {
      int j = i;
      while (j < n && st[j] == st[i]) ++j;
      if (j - i < minRun && !(i == 0 && j == n)) {
        BodyState fill = i > 0 ? st[i - 1] : st[j];
        for (int k = i; k < j; ++k) st[k] = fill;
      }
      i = j;
    }
  }
  tr.state = st;
  return tr;
}

FloorCleanup cleanFloorContact(const BodyModel& model, Motion& motion) {
  FloorCleanup out;
  const int n = motion.numFrames();
  if (n == 0) return out;
  constexpr float kMaxBend = 60.f / kDeg, kTolerance = 0.005f;
  // Vertices that follow each toe joint (weight ≥ 0.5): the ones a toe bend lifts.
  std::vector<int> toe[2];
  for (int v = 0; v < model.numVertices(); ++v)
    for (int k = 0; k < kMaxInfluences; ++k)
      for (int s = 0; s < 2; ++s)
        if (model.skinJoints(v, k) == 10 + s && model.skinWeights(v, k) >= 0.5f) toe[s].push_back(v);
  BodyWorkspace ws = makeWorkspace(model);
  std::vector<float> deficit(n, 0.f);
  for (int f = 0; f < n; ++f) {
    BodyParams& p = motion.frames[f];
    bodyForward(model, p, ws);
    bool bent = false;
    for (int s = 0; s < 2; ++s) {
      if (toe[s].empty() || minY(ws.vertices, toe[s]) >= 0.f) continue;
      // Toes up = negative rotation about the toe's own lateral (local x) axis; the lowest toe
      // vertex rises monotonically over this range: bisect for y = 0.
      float* x = p.pose.data() + 6 * (10 + s - 1);
      const Mat3 R0 = rot6dToMatrix<float>(x);
      auto lowest = [&](float a) {
        matrixToRot6d<float>(Mat3(R0 * Eigen::AngleAxisf(-a, Vec3::UnitX()).toRotationMatrix()), x);
        bodyForward(model, p, ws);
        return minY(ws.vertices, toe[s]);
      };
      float lo = 0.f, hi = kMaxBend;
      if (lowest(hi) < 0.f) lo = hi;
      for (int it = 0; it < 10 && lo < hi; ++it) {
        const float mid = 0.5f * (lo + hi);
        (lowest(mid) < 0.f ? lo : hi) = mid;
      }
      lowest(hi);
      bent = true;
    }
    out.toeFrames += bent;
    deficit[f] = std::max(0.f, -ws.vertices.col(1).minCoeff() - kTolerance);
  }
  // Residual: lift the body where anything is still more than the tolerance under the floor.
  // Max filter (±3 frames) then Gaussian (σ = 2 frames) so a lift fades in and out instead of
  // jumping, and never less than the frame's own deficit.
  std::vector<float> wide(n), lift(n);
  for (int f = 0; f < n; ++f) {
    float m = 0;
    for (int o = -3; o <= 3; ++o) m = std::max(m, deficit[std::clamp(f + o, 0, n - 1)]);
    wide[f] = m;
  }
  for (int f = 0; f < n; ++f) {
    double acc = 0, w = 0;
    for (int o = -4; o <= 4; ++o) {
      const double g = std::exp(-0.125 * o * o);
      acc += g * wide[std::clamp(f + o, 0, n - 1)];
      w += g;
    }
    lift[f] = std::max(deficit[f], float(acc / w));
  }
  for (int f = 0; f < n; ++f)
    if (lift[f] > 0.f) {
      motion.frames[f].t.y() += lift[f];
      ++out.liftedFrames;
      out.maxLiftM = std::max(out.maxLiftM, double(lift[f]));
    }
  return out;
}

std::vector<SegmentWindow> segmentWindows(const MotionTrack& track, const std::string& category, int stride,
                                          float minDistance) {
  std::vector<SegmentWindow> out;
  const int n = int(track.pelvis.size());
  if (stride < 1) stride = 1;
  for (int s = 0; s + kSegmentFrames <= n; s += stride) {
    const int e = s + kSegmentFrames - 1;
    SegmentWindow w;
    w.start = s;
    Vec3 d = track.pelvis[e] - track.pelvis[s];
    w.distance = std::hypot(d.x(), d.z());
    BodyState a = track.state[s], b = track.state[e];

    if (a != b && a == BodyState::Standing && b == BodyState::Seated) w.cls = SegmentClass::SitDown;
    else if (a != b && a == BodyState::Seated && b == BodyState::Standing) w.cls = SegmentClass::StandUp;
    else if (a != b && b == BodyState::Lying) w.cls = SegmentClass::LieDown;
    else if (a != b && (a == BodyState::Lying || a == BodyState::Floor) && b == BodyState::Standing)
      w.cls = SegmentClass::GetUp;
    else {
      if (w.distance < minDistance) continue;
      float turn = std::abs(wrapDeg(track.headingDeg[e] - track.headingDeg[s]));
      SegmentClass c = SegmentClass::Other;
      if (category == "walk" || category == "sit" || category == "get_up")
        c = turn > 45.f ? SegmentClass::Turn : SegmentClass::Walk;
      else if (category == "turn") c = SegmentClass::Turn;
      else if (category == "jump") c = SegmentClass::Jump;
      // Locomotion windows of sit / get_up clips must be upright at both ends, and walk / turn
      // windows upright throughout (pelvis ≥ 0.85 · standing height; else it is the start of a
      // sit-down or a squat, labelled Other).
      if ((category == "sit" || category == "get_up") && (a != BodyState::Standing || b != BodyState::Standing))
        c = SegmentClass::Other;
      if (c == SegmentClass::Walk || c == SegmentClass::Turn)
        for (int f = s; f <= e; ++f)
          if (track.pelvis[f].y() < 0.85f * track.standingPelvisY) { c = SegmentClass::Other; break; }
      w.cls = c;
    }
    out.push_back(w);
  }
  return out;
}

CanonicalFrame canonicalFrameOf(const BodyParams& start, const Vec3& restPelvis) {
  CanonicalFrame f;
  Vec3 pelvis = restPelvis + start.t;
  f.origin = Vec3(pelvis.x(), 0.f, pelvis.z());
  f.headingDeg = headingOf<float>(rot6dToMatrix<float>(start.r.data())) * kDeg;
  return f;
}

BodyParams toCanonicalParams(const BodyParams& p, const CanonicalFrame& f, const Vec3& restPelvis) {
  Mat3 Q = rotationY<float>(-f.headingDeg / kDeg);
  BodyParams q = p;
  Mat3 R = Q * rot6dToMatrix<float>(p.r.data());
  matrixToRot6d<float>(R, q.r.data());
  q.t = Q * (restPelvis + p.t - f.origin) - restPelvis;
  return q;
}

BodyParams fromCanonicalParams(const BodyParams& p, const CanonicalFrame& f, const Vec3& restPelvis) {
  Mat3 Q = rotationY<float>(f.headingDeg / kDeg);
  BodyParams q = p;
  Mat3 R = Q * rot6dToMatrix<float>(p.r.data());
  matrixToRot6d<float>(R, q.r.data());
  q.t = Q * (restPelvis + p.t) + f.origin - restPelvis;
  return q;
}

BodyParams bodyParamsOf(const float* v, const PosePrior& prior, const Eigen::Matrix<float, kBetas, 1>& beta) {
  BodyParams p;
  p.t = Eigen::Map<const Vec3>(v);
  p.r = Eigen::Map<const Vec6>(v + 3);
  p.pose = prior.decodePose(Eigen::Map<const Eigen::Matrix<float, kPoseLatent, 1>>(v + 9));
  p.hands = Eigen::Map<const Eigen::Matrix<float, 2 * kHandPca, 1>>(v + 9 + kPoseLatent);
  p.beta = beta;
  return p;
}

BodyVec bodyVector(const BodyParams& p, const PosePrior& prior) {
  BodyVec v;
  v.segment<3>(0) = p.t;
  v.segment<6>(3) = p.r;
  v.segment<kPoseLatent>(9) = prior.encodeMean(p.pose);
  v.segment<2 * kHandPca>(9 + kPoseLatent) = p.hands;
  return v;
}

}  // namespace lm
