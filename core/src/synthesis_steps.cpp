// Scripts: a request's steps (walk, sit for a while and stand up, …) as one continuous motion.
// Contract in synthesizer.h (SynthesisRequest::steps, parseSteps).
//
// Everything but the sits' seats comes from the motion database: walking is motion matching along
// each planned route, a sit is a captured sit-down placed on the seat, the seated hold moves
// slowly between the captured seated postures of that sit-down and of a captured stand-up, and
// standing up is the captured stand-up placed on the same seat. Each piece starts from where the
// previous one ended, its difference eased out over its first frames. The MotionOptimizer works on
// the sits (sit-down to stand-up) and on walking frames that enter furniture; the foot lock on all.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "longmotion/foot_contact.h"
#include "longmotion/portable_math.h"
#include "longmotion/rotations.h"
#include "longmotion/synthesizer.h"
#include "longmotion/training_data.h"
#include "synthesis_internal.h"

namespace lm {

namespace {

using Clock = std::chrono::steady_clock;
constexpr float kRadPerDeg = 3.14159265358979f / 180.f;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string pointText(const Eigen::Vector2f& p) {
  std::ostringstream s;
  s.precision(3);
  s << "(" << p.x() << ", " << p.y() << ")";
  return s.str();
}

float headingOfVec(const BodyVec& v) { return headingOf<float>(rot6dToMatrix<float>(v.data() + 3)); }
FloorXZ floorOf(const BodyVec& v, const Vec3& rest) { return FloorXZ(v[0] + rest.x(), v[2] + rest.z()); }

// a + w (b − a) for t, p, h; r by slerp.
BodyVec lerpBody(const BodyVec& a, const BodyVec& b, float w) {
  BodyVec v = a + w * (b - a);
  const Eigen::Quaternionf qa = matrixToQuaternion<float>(rot6dToMatrix<float>(a.data() + 3));
  const Eigen::Quaternionf qb = matrixToQuaternion<float>(rot6dToMatrix<float>(b.data() + 3));
  matrixToRot6d<float>(Mat3(slerp<float>(qa, qb, w).normalized().toRotationMatrix()), v.data() + 3);
  return v;
}

// Appends seg after the motion so far: seg[0] stands for the motion's last frame (dropped), and
// the difference between them is eased out over the next n frames (smoothstep).
void appendEased(std::vector<BodyVec>& motion, const std::vector<BodyVec>& seg, int n) {
  if (seg.empty()) return;
  if (motion.empty()) {
    motion.insert(motion.end(), seg.begin(), seg.end());
    return;
  }
  const BodyVec from = motion.back();
  const BodyVec d = from - seg.front();
  const Eigen::Quaternionf q = matrixToQuaternion<float>(
      Mat3(rot6dToMatrix<float>(from.data() + 3) * rot6dToMatrix<float>(seg.front().data() + 3).transpose()));
  for (size_t k = 1; k < seg.size(); ++k) {
    const float u = std::min(1.f, float(k) / float(std::max(1, n))), w = 1.f - u * u * (3.f - 2.f * u);
    BodyVec v = seg[k] + w * d;
    const Mat3 R = slerp<float>(Eigen::Quaternionf::Identity(), q, w).normalized().toRotationMatrix() *
                   rot6dToMatrix<float>(seg[k].data() + 3);
    matrixToRot6d<float>(R, v.data() + 3);
    motion.push_back(v);
  }
}

}  // namespace

std::vector<SynthesisStep> parseSteps(const std::string& text, const std::string& what) {
  std::vector<SynthesisStep> steps;
  std::stringstream ss(text);
  std::string item;
  int n = 0;
  while (std::getline(ss, item, ';')) {
    ++n;
    item.erase(std::remove_if(item.begin(), item.end(), [](unsigned char c) { return std::isspace(c); }), item.end());
    if (item.empty()) continue;
    const std::string where = what + ": step " + std::to_string(n) + " '" + item.substr(0, 40) + "'";
    const size_t at = item.find('@');
    if (at == std::string::npos) throw Error(where + ": expected kind@x,z[:seconds] (walk, sit or lie)");
    SynthesisStep s;
    const std::string kind = item.substr(0, at);
    if (kind == "walk") s.kind = EndAction::Walk;
    else if (kind == "sit") s.kind = EndAction::Sit;
    else if (kind == "lie") s.kind = EndAction::Lie;
    else throw Error(where + ": unknown kind '" + kind.substr(0, 20) + "' (walk, sit or lie)");
    std::string rest = item.substr(at + 1), secs;
    const size_t colon = rest.find(':');
    if (colon != std::string::npos) secs = rest.substr(colon + 1), rest = rest.substr(0, colon);
    float x = 0, z = 0;
    char comma = 0, extra = 0;
    std::istringstream ps(rest);
    if (!(ps >> x >> comma >> z) || comma != ',' || (ps >> extra) || !std::isfinite(x) || !std::isfinite(z))
      throw Error(where + ": the point must be two finite numbers x,z");
    s.at = Eigen::Vector2f(x, z);
    if (colon != std::string::npos) {
      if (s.kind == EndAction::Walk) throw Error(where + ": a walk takes no seconds");
      std::istringstream qs(secs);
      float t = 0;
      if (!(qs >> t) || (qs >> extra) || !(t >= 0 && t <= 60)) throw Error(where + ": seconds must be a number within [0, 60]");
      s.seconds = t;
    }
    steps.push_back(s);
  }
  if (steps.empty()) throw Error(what + ": no steps given");
  if (steps.size() > 32) throw Error(what + ": " + std::to_string(steps.size()) + " steps, at most 32 allowed");
  return steps;
}

SynthesisResult synthesizeSteps(const SynthesisModels& models, const PreparedScene& ps, const BodyModel& body,
                                const SynthesisRequest& rq, const SynthesisProgress& progress) {
  const auto t0 = Clock::now();
  auto report = [&](const char* stage, double f) { if (progress) progress(stage, f); };
  if (!models.prior || !models.motion) throw Error("synthesize: steps need the pose prior and the motion database");
  if (rq.locomotion != Locomotion::Matching) throw Error("request: steps need locomotion matching");
  const PosePrior& prior = *models.prior;
  SynthesisResult res;
  BodyWorkspace ws = makeWorkspace(body);
  const Vec3 rest = restPelvis(body, rq.beta, ws);
  const float floorY = ps.sdf.floorY();
  const float standPelvis = rest.y();

  std::vector<BodyVec> motion;
  std::vector<std::pair<int, int>> sitRanges;  // sit-down start .. stand-up end (or the last frame)
  FloorXZ pos = detail::snapToWalkable(ps.walk, rq.start, rq.snap, "start", res);
  std::optional<float> heading;
  if (rq.startHeadingDeg) heading = *rq.startHeadingDeg * kRadPerDeg;
  res.walking = SynthesisResult::Walking{};

  // walks from pos to `to` (or to `extra` instead when that is walkable: where a sit-down starts),
  // facing endHeading there when given
  auto walk = [&](const FloorXZ& to, const std::string& name, const std::optional<FloorXZ>& extra,
                  std::optional<float> endHeading) {
    // after standing up the body is in front of the seat, often closer to it than the walkable
    // map's clearance: the route starts at the nearest walkable point (within 0.6 m)
    FloorXZ from = pos;
    if (!ps.walk.walkableAt(from.x(), from.y())) {
      float qx = 0, qz = 0;
      if (ps.walk.nearestWalkable(from.x(), from.y(), qx, qz) && (FloorXZ(qx, qz) - from).norm() <= 0.6f) from = FloorXZ(qx, qz);
    }
    PlannedPath p;
    try {
      p = planPath(ps.walk, from, to);
    } catch (const Error& e) {
      throw Error("request: " + name + ": " + e.what());
    }
    std::vector<FloorXZ> route = p.points;
    if ((from - pos).norm() > 1e-4f) route.insert(route.begin(), pos);
    if (extra && ps.walk.walkableAt(extra->x(), extra->y())) route.back() = *extra;
    if (res.path.points.empty()) res.path = p;
    else res.path.points.insert(res.path.points.end(), p.points.begin() + 1, p.points.end()), res.path.length += p.length;
    LocomotionOptions lo = rq.walking;
    lo.seed = rq.seed * 1000003u + res.steps.size();
    lo.startHeadingRad = heading;
    lo.endHeadingRad = endHeading;
    const LocomotionResult lr = matchLocomotion(*models.motion, route, floorY, rest, lo);
    res.walking->searches += lr.searches, res.walking->switches += lr.switches;
    res.walking->frames += int(lr.frames.size());
    res.walking->endCorrectionM = std::max(res.walking->endCorrectionM, lr.endCorrectionM);
    appendEased(motion, lr.frames, 10);
    pos = floorOf(motion.back(), rest);
    heading = headingOfVec(motion.back());
  };

  for (size_t i = 0; i < rq.steps.size(); ++i)
    if (rq.steps[i].kind == EndAction::Lie)
      throw Error("request: step " + std::to_string(i + 1) + " (lie): lying is not supported by the committed motion database "
                  "(no lie-down transitions yet); use walk or sit steps");
  report("walking", 0.05);
  for (size_t i = 0; i < rq.steps.size(); ++i) {
    const SynthesisStep& st = rq.steps[i];
    const std::string name = "step " + std::to_string(i + 1) + " (" + endActionName(st.kind) + ")";
    SynthesisResult::Step sr;
    sr.kind = st.kind;
    sr.first = motion.empty() ? 0 : int(motion.size()) - 1;
    sr.target = st.at;
    if (st.kind == EndAction::Walk) {
      const FloorXZ to = detail::snapToWalkable(ps.walk, st.at, rq.snap, name, res);
      sr.target = to;
      walk(to, name, std::nullopt, std::nullopt);
    } else {
      const Affordance* seat = nearestSeat(ps.scene, st.at);
      if (!seat) throw Error("request: " + name + ": no seat within 1.5 m of " + pointText(st.at));
      const SitTarget target = sitTarget(*seat, ps.walk);
      sr.seat = target;
      sr.target = target.seated;
      // the pelvis about 9 cm above the seat top to start with; placeOnSeat lands the gluteus on it
      float height = target.seatHeight - floorY + 0.09f;
      const std::vector<BodyVec> down = detail::placeOnSeat(*models.motion, TransitionKind::SitDown, body, prior, rq.beta,
                                                            target, target.seated, height, floorY, rest, ws);
      walk(target.approach, name, floorOf(down.front(), rest), headingOfVec(down.front()));
      const int sitStart = int(motion.size()) - 1;
      appendEased(motion, down, 15);
      const bool standUp = i + 1 < rq.steps.size();
      float h2 = height;
      const std::vector<BodyVec> up = detail::placeOnSeat(*models.motion, TransitionKind::StandUp, body, prior, rq.beta,
                                                          target, target.seated, h2, floorY, rest, ws);
      // seated hold: the sit-down's seated posture drifting slowly (up to 15 %) toward the
      // stand-up's and back, so the body is not frozen; before standing up, the last half second
      // blends into the stand-up's first frame
      const BodyVec a = motion.back(), b = up.front();
      const int hold = std::max(1, int(std::lround(st.seconds * 30.f)));
      const int ready = standUp ? std::min(hold, 15) : 0;
      for (int k = 1; k <= hold; ++k) {
        float w = float(0.075 - 0.075 * pm::cos(2.0 * 3.14159265358979 * double(k) / std::max(1, hold - ready)));
        if (k > hold - ready) {
          const float u = float(k - (hold - ready)) / float(ready);
          w = u * u * (3.f - 2.f * u);
        }
        motion.push_back(lerpBody(a, b, w));
      }
      sr.seatedFrame = int(motion.size()) - 1;
      if (standUp) {
        appendEased(motion, up, 10);
        pos = floorOf(motion.back(), rest);
        heading = headingOfVec(motion.back());
      }
      sitRanges.push_back({sitStart, int(motion.size()) - 1});
    }
    sr.last = int(motion.size()) - 1;
    res.steps.push_back(sr);
    report("walking", 0.05 + 0.15 * double(i + 1) / rq.steps.size());
  }
  if (motion.size() < 2) motion.push_back(motion.back());
  if (int(motion.size()) > rq.maxSegments * 61 + 1)
    throw Error("request: the script takes " + std::to_string(motion.size() / 30) + " s, more than the limit of " +
                std::to_string(rq.maxSegments * 2) + " s");
  res.seconds.walking = since(t0);

  // frames, anchors (every step's ends and seated frames), contact parts
  std::vector<MotionFrame> mf;
  for (const BodyVec& v : motion) {
    MotionFrame m;
    m.t = v.segment<3>(0);
    matrixToRot6d<float>(rot6dToMatrix<float>(v.data() + 3), m.r.data());
    m.p = v.segment<kPoseLatent>(9);
    mf.push_back(m);
  }
  res.subgoalFrames = {0};
  for (const SynthesisResult::Step& s : res.steps) {
    if (s.seatedFrame >= 0) res.subgoalFrames.push_back(s.seatedFrame);
    res.subgoalFrames.push_back(s.last);
  }
  std::sort(res.subgoalFrames.begin(), res.subgoalFrames.end());
  res.subgoalFrames.erase(std::unique(res.subgoalFrames.begin(), res.subgoalFrames.end()), res.subgoalFrames.end());
  const std::vector<BodyParams> init = decodeMotionFrames(prior, mf, rq.beta);
  res.contactParts.assign(mf.size(), kContactFeet);
  for (size_t f = 0; f < init.size(); ++f) {
    bodyForward(body, init[f], ws, ForwardOptions{false});
    res.contactParts[f] = ws.joints(0, 1) - floorY < 0.8f * standPelvis ? std::uint32_t(kContactSeated) : detail::stanceFeet(ws);
  }

  // the optimizer on the sits and on walking that enters furniture (from half a second before)
  const auto t3 = Clock::now();
  if (rq.optimize) {
    std::vector<std::pair<int, int>> ranges = sitRanges;
    // walking frames that enter furniture, each with half a second before and 1.5 s after
    for (int f = 0; f < int(mf.size()); ++f) {
      const bool inSit = std::any_of(sitRanges.begin(), sitRanges.end(), [&](const auto& r) { return f >= r.first && f <= r.second; });
      if (inSit) continue;
      if (detail::penetrates(init[size_t(f)], body, ps.sdf, ws)) {
        ranges.push_back({std::max(0, f - 15), std::min(int(mf.size()) - 1, f + 45)});
        f += 45;
      }
    }
    // merged, so that no frame is optimized twice
    std::sort(ranges.begin(), ranges.end());
    std::vector<std::pair<int, int>> merged;
    for (const auto& r : ranges) {
      if (!merged.empty() && r.first <= merged.back().second) merged.back().second = std::max(merged.back().second, r.second);
      else merged.push_back(r);
    }
    ranges = merged;
    for (size_t k = 0; k < ranges.size(); ++k) {
      const auto [a, b] = ranges[k];
      if (b - a < 3) continue;
      std::vector<int> anchors = res.subgoalFrames;
      anchors.push_back(a), anchors.push_back(b);
      report("optimize", 0.25 + 0.7 * double(k) / ranges.size());
      MotionOptimizerResult o = detail::optimizeRange(mf, a, b, anchors, res.contactParts, body, prior, ps, rq, {});
      if (k == 0) res.before = o.before;
      res.after = o.after;
      res.optimizerProfile = o.profile;
    }
  }
  res.seconds.optimize = since(t3);
  if (rq.optimize && rq.footLock) report("foot lock", 0.99);
  detail::finishMotion(mf, body, prior, rq, floorY, ws, res);
  for (const SynthesisResult::Step& s : res.steps)
    if (s.seat && s.last == int(mf.size()) - 1) res.sit = s.seat;  // the script ends seated
  res.seconds.total = since(t0);
  report("done", 1.0);
  return res;
}

}  // namespace lm
