// LongTermSynthesizer: request → route → CVAE sub-goal bodies → RouteNet/PoseNet segments →
// chained sequence → MotionOptimizer. Contract in synthesizer.h.
#include "longmotion/synthesizer.h"

#include "longmotion/retrieval.h"
#include "synthesis_internal.h"
#include "longmotion/seated_pose.h"
#include "longmotion/portable_math.h"
#include "longmotion/trace.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include "longmotion/nn/safetensors.h"
#include "longmotion/rotations.h"
#include "longmotion/scene_crops.h"
#include "longmotion/subgoal_fit.h"
#include "longmotion/training.h"

namespace lm {

namespace {
constexpr float kPi = 3.14159265358979f;
constexpr float kRadPerDeg = kPi / 180.f;
using Clock = std::chrono::steady_clock;
// trace.h: the latent frames' bits (t, r, p, h of every frame)
void traceFrames(const char* stage, const std::vector<MotionFrame>& mf) {
  if (!traceEnabled()) return;
  std::vector<float> v;
  for (const MotionFrame& f : mf) {
    v.insert(v.end(), f.t.data(), f.t.data() + 3);
    v.insert(v.end(), f.r.data(), f.r.data() + 6);
    v.insert(v.end(), f.p.data(), f.p.data() + f.p.size());
    v.insert(v.end(), f.h.data(), f.h.data() + f.h.size());
  }
  trace(stage, v.data(), v.size());
}

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string readFile(const std::string& path) {
  if (!netFileExists(path)) throw Error(path + ": cannot open (run `longmotion train all` or check --models)");
  return readNetFile(path);
}


bool finite2(const Eigen::Vector2f& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }
std::string xz(const Eigen::Vector2f& p) {
  char b[64];
  std::snprintf(b, sizeof b, "(%.2f, %.2f)", p.x(), p.y());
  return b;
}
float headingOfStep(const FloorXZ& a, const FloorXZ& b) {
  return pm::atan2(b.x() - a.x(), b.y() - a.y()) / kRadPerDeg;
}

}  // namespace

MotionOptimizerOptions synthesisOptimizerDefaults() {
  MotionOptimizerOptions o;
  o.stages = {{20, 0.01f, 1.f, 2.f, 5.f, 0.f}, {50, 0.01f, 0.5f, 1.f, 5.f, 3.f}};
  o.pivotLabelsOnce = true;  // stage 1 has no foot term: labels from the networks' motion, not its rounding
  // Nearest contact samples re-queried every 4th iteration (ICP-style in between): the KD-tree
  // searches were the optimizer's largest cost after the decoder; the 20 runs of scripts/eval_synthesis.mjs
  // with 1 / 3 / 4: non-collision 0.995 / 0.995 / 0.995, foot skating 0.513 / 0.509 / 0.509 m/s,
  // contact 0.995 / 0.996 / 0.996 (docs/decisions.md).
  o.contactRefresh = 4;
  return o;
}

const char* endActionName(EndAction a) { return a == EndAction::Walk ? "walk" : a == EndAction::Sit ? "sit" : "lie"; }

EndAction parseEndAction(const std::string& s, const std::string& what) {
  if (s == "walk") return EndAction::Walk;
  if (s == "sit") return EndAction::Sit;
  if (s == "lie") return EndAction::Lie;
  throw Error(what + ": unknown action '" + s + "' (expected walk, sit or lie)");
}

PreparedScene prepareScene(Scene scene, const PrepareOptions& o) {
  if (scene.faces.rows() == 0) throw Error(scene.source + ": the scene has no triangles");
  PreparedScene p;
  SdfOptions so;
  so.voxel = o.voxel;
  so.threads = o.threads;
  auto t0 = Clock::now();
  p.sdf = SceneSDF::build(scene, so);
  p.sdfSeconds = since(t0);
  ContactOptions co;
  co.spacing = o.contactSpacing;
  co.threads = o.threads;
  t0 = Clock::now();
  p.contacts = ContactIndex::build(scene, co);
  p.contactSeconds = since(t0);
  WalkableOptions wo;
  wo.radius = o.bodyRadius;
  t0 = Clock::now();
  p.walk = WalkableMap::build(p.sdf, wo);
  p.walkSeconds = since(t0);
  p.scene = std::move(scene);
  return p;
}

const char* locomotionName(Locomotion l) { return l == Locomotion::Matching ? "matching" : "networks"; }

Locomotion parseLocomotion(const std::string& s, const std::string& what) {
  if (s == "matching") return Locomotion::Matching;
  if (s == "networks") return Locomotion::Networks;
  throw Error(what + ": unknown locomotion '" + s + "' (expected matching or networks)");
}

SynthesisModels SynthesisModels::fromBytes(const std::string& prior, const std::string& route, const std::string& pose,
                                           const std::string& cvae, const std::string& source, const std::string& motion) {
  SynthesisModels m;
  m.source = source;
  m.prior = std::make_unique<PosePrior>(1);
  m.prior->loadBytes(prior, source + "/pose_prior");
  m.routes = netMembersFromBytes<RouteNet>(route, "route", source + "/route");
  m.poses = netMembersFromBytes<PoseNet>(pose, "pose", source + "/pose");
  auto cvae1 = netMembersFromBytes<SubgoalCVAE>(cvae, "cvae", source + "/cvae");
  if (cvae1.size() != 1) throw Error(source + "/cvae: an ensemble of " + std::to_string(cvae1.size()) + " CVAEs (expected one network)");
  m.cvae = std::move(cvae1.front());
  checkSegmentPairs(m.routeMembers(), m.poseMembers(), source);
  if (!motion.empty()) m.motion = std::make_unique<MotionDatabase>(MotionDatabase::fromBytes(motion, source + "/motion_db"));
  return m;
}

std::vector<const RouteNet*> SynthesisModels::routeMembers() const {
  std::vector<const RouteNet*> v;
  for (const auto& r : routes) v.push_back(r.get());
  return v;
}
std::vector<const PoseNet*> SynthesisModels::poseMembers() const {
  std::vector<const PoseNet*> v;
  for (const auto& p : poses) v.push_back(p.get());
  return v;
}

SynthesisModels SynthesisModels::load(const std::string& dir, NetVariant v) {
  const std::string s = std::string("_") + netVariantName(v) + ".safetensors";
  return fromBytes(readFile(dir + "/pose_prior.safetensors"), readFile(dir + "/route" + s), readFile(dir + "/pose" + s),
                   readFile(dir + "/cvae" + s), dir, readFile(dir + "/motion_db.safetensors"));
}

void validateRequest(const SynthesisRequest& r) {
  auto bad = [](const std::string& f, const std::string& why) { throw Error("request: " + f + " " + why); };
  if (!finite2(r.start)) bad("start", "is not a finite (x, z)");
  if (!finite2(r.end)) bad("end", "is not a finite (x, z)");
  if (r.startHeadingDeg && !std::isfinite(*r.startHeadingDeg)) bad("start heading", "is not finite");
  if (r.endHeadingDeg && !std::isfinite(*r.endHeadingDeg)) bad("end heading", "is not finite");
  for (size_t i = 0; i < r.via.size(); ++i)
    if (!finite2(r.via[i])) bad("via point " + std::to_string(i + 1), "is not a finite (x, z)");
  if (r.via.size() > 64) bad("via", "has more than 64 points");
  for (int i = 0; i < kBetas; ++i)
    if (!std::isfinite(r.beta[i]) || std::abs(r.beta[i]) > 5) bad("beta", "must be finite and within [-5, 5]");
  if (r.candidates < 1 || r.candidates > 64) bad("candidates", "must be within 1..64");
  if (r.maxSegments < 1 || r.maxSegments > 1000) bad("maxSegments", "must be within 1..1000");
  if (!(r.snap >= 0 && r.snap <= 2)) bad("snap", "must be within [0, 2] m");
  if (r.steps.size() > 32) bad("steps", "has more than 32 steps");
  for (size_t i = 0; i < r.steps.size(); ++i) {
    if (!finite2(r.steps[i].at)) bad("step " + std::to_string(i + 1), "point is not a finite (x, z)");
    if (!(r.steps[i].seconds >= 0 && r.steps[i].seconds <= 60)) bad("step " + std::to_string(i + 1), "seconds must be within [0, 60]");
  }
}

const Affordance* nearestSeat(const Scene& scene, const Eigen::Vector2f& p, float maxDistance) {
  const Affordance* best = nullptr;
  float bd = maxDistance;
  for (const SceneObject& o : scene.objects)
    for (const Affordance& a : o.affordances) {
      if (a.kind != Affordance::Kind::Seat) continue;
      const float d = (Eigen::Vector2f(a.center.x(), a.center.z()) - p).norm();
      if (d <= bd) bd = d, best = &a;
    }
  return best;
}

SynthesisResult synthesize(const SynthesisModels& models, const PreparedScene& ps, const BodyModel& body,
                           const SynthesisRequest& rq, const SynthesisProgress& progress) {
  SegmentMethod m;
  if (rq.useNetworks) {
    if (models.routes.empty() || models.poses.size() != models.routes.size()) throw Error("synthesize: models are not loaded");
    m.name = "RouteNet + PoseNet";
    m.world = models.routes[0]->config().variant == NetVariant::Paper;
    m.points = models.routes[0]->config().points;
    const SynthesisModels* sm = &models;
    m.predict = [sm](const SegmentBatch& b) { return predictSegments(sm->routeMembers(), sm->poseMembers(), b); };
  } else {
    m.name = "linear interpolation";
    m.predict = [](const SegmentBatch& b) { return b.interp; };
  }
  return synthesizeWith(models, ps, body, rq, m, progress);
}

SynthesisResult synthesizeWith(const SynthesisModels& models, const PreparedScene& ps, const BodyModel& body,
                               const SynthesisRequest& rq, const SegmentMethod& method, const SynthesisProgress& progress) {
  validateRequest(rq);
  if (!rq.steps.empty()) return synthesizeSteps(models, ps, body, rq, progress);
  if (!models.prior || !models.cvae) throw Error("synthesize: models are not loaded");
  if (!method.predict) throw Error("synthesize: segment method '" + method.name + "' has no predictor");
  const auto t0 = Clock::now();
  auto report = [&](const char* stage, double f) { if (progress) progress(stage, f); };
  SynthesisResult res;
  const PosePrior& prior = *models.prior;
  if (rq.action == EndAction::Lie)
    throw Error("request: action lie is not supported by these weights: the training data has no lying motion "
                "(see models/README.md); use walk or sit");

  // ---------------------------------------------------------------- plan
  report("plan", 0.0);
  std::optional<SitTarget> sit;
  if (rq.action == EndAction::Sit) {
    const Affordance* seat = nearestSeat(ps.scene, rq.end);
    if (!seat) throw Error("request: action sit, but no seat within 1.5 m of end " + xz(rq.end));
    sit = sitTarget(*seat, ps.walk);
  }
  auto snapped = [&](const FloorXZ& p, const std::string& name) { return detail::snapToWalkable(ps.walk, p, rq.snap, name, res); };
  std::vector<FloorXZ> stops = {snapped(rq.start, "start")};
  for (size_t i = 0; i < rq.via.size(); ++i) stops.push_back(snapped(rq.via[i], "via " + std::to_string(i + 1)));
  stops.push_back(sit ? sit->approach : snapped(rq.end, "end"));
  std::vector<Subgoal> goals;
  for (size_t leg = 0; leg + 1 < stops.size(); ++leg) {
    PlannedPath p;
    try {
      p = planPath(ps.walk, stops[leg], stops[leg + 1]);
    } catch (const Error& e) {
      // the planner names the leg's own endpoints "start" / "end": say which request point it was
      std::string msg = e.what();
      const bool toVia = leg + 1 < stops.size() - 1, fromVia = leg > 0;
      const std::string endName = toVia ? "via point " + std::to_string(leg + 1) : (sit ? "the seat's approach point" : "end");
      const std::string startName = fromVia ? "via point " + std::to_string(leg) : "start";
      if (msg.rfind("end ", 0) == 0) msg = endName + msg.substr(3);
      else if (msg.rfind("start ", 0) == 0) msg = startName + msg.substr(5);
      throw Error("request: " + msg);
    }
    const std::vector<Subgoal> g = placeSubgoals(p, rq.spacing);
    goals.insert(goals.end(), g.begin(), g.end());
    if (res.path.points.empty()) res.path = p;
    else {
      res.path.points.insert(res.path.points.end(), p.points.begin() + 1, p.points.end());
      res.path.length += p.length;
      res.path.minClearance = std::min(res.path.minClearance, p.minClearance);
    }
  }
  Subgoal first;
  first.position = stops.front();
  first.headingDeg = rq.startHeadingDeg ? *rq.startHeadingDeg
                                        : (goals.empty() ? 0.f : headingOfStep(stops.front(), res.path.points.size() > 1 ? res.path.points[1] : goals[0].position));
  goals.insert(goals.begin(), first);
  if (sit) {
    goals.back().headingDeg = sit->approachHeadingDeg;  // arrive with the back to the seat
    Subgoal s;
    s.position = sit->seated;
    s.headingDeg = sit->headingDeg;
    goals.push_back(s);
  } else if (rq.endHeadingDeg) {
    goals.back().headingDeg = *rq.endHeadingDeg;
  }
  if (goals.size() < 2) {  // start == end: one segment standing in place
    goals.push_back(goals[0]);
  }
  const int N = int(goals.size()), S = N - 1;
  if (S > rq.maxSegments)
    throw Error("request: the route needs " + std::to_string(S) + " segments (" + std::to_string(2 * S) +
                " s), more than the limit of " + std::to_string(rq.maxSegments));
  res.seconds.plan = since(t0);
  if (traceEnabled()) {
    trace("body.template", body.vTemplate.data(), size_t(body.vTemplate.size()));
    trace("body.skin_weights", body.skinWeights.data(), size_t(body.skinWeights.size()));
    trace("body.shape_dirs", body.shapeDirs.data(), size_t(body.shapeDirs.size()));
    trace("scene.sdf", ps.sdf.data(), ps.sdf.size());
    trace("scene.contact_samples", ps.contacts.points().data(), size_t(ps.contacts.points().size()));
    std::vector<float> g;
    for (const auto& q : goals) g.insert(g.end(), {q.position.x(), q.position.y(), q.headingDeg});
    trace("plan.subgoals", g.data(), g.size());
  }

  // ---------------------------------------------------------------- sub-goal bodies (CVAE, best of K)
  report("sub-goal bodies", 0.05);
  auto t1 = Clock::now();
  BodyWorkspace ws = makeWorkspace(body);
  const Vec3 rest = restPelvis(body, rq.beta, ws);
  const float standPelvis = rest.y();
  const NetConfig& cc = models.cvae->config();
  const bool cvaePaper = cc.variant == NetVariant::Paper;
  // Sitting needs more candidates: a seated sample that fits the seat is rarer than a standing one.
  const int K = sit ? std::max(rq.candidates, 24) : rq.candidates;
  SubgoalBatch sb;
  const int B = N, P = cc.points;  // one row per sub-goal; its K samples share the condition
  sb.body = nn::Tensor::zeros(nn::Shape{B, kBodyVec});
  sb.beta.resize(nn::Shape{B, kBetas});
  sb.points.resize(nn::Shape{B, P, 3});
  sb.cond.resize(nn::Shape{B, kCvaeCondDim});
  sb.state.assign(size_t(B), BodyState::Standing);
  sb.boxes.assign(size_t(B), {});
  sb.index.assign(size_t(B), 0);
  CropWorkspace cw;
  Points pts;
  std::vector<CanonicalFrame> frames(static_cast<size_t>(N));
  for (int i = 0; i < N; ++i) {
    CanonicalFrame f;
    f.origin = Vec3(goals[size_t(i)].position.x(), ps.sdf.floorY(), goals[size_t(i)].position.y());
    f.headingDeg = goals[size_t(i)].headingDeg;
    frames[size_t(i)] = f;
    CropSpec spec;
    spec.origin = f.origin;
    spec.headingDeg = f.headingDeg;
    spec.count = P;
    cropPoints(ps.contacts, spec, rq.seed * 7919u + uint64_t(i), cw, pts);
    {
      const int row = i;
      std::copy_n(rq.beta.data(), kBetas, sb.beta.ptr() + size_t(row) * kBetas);
      float* dst = sb.points.ptr() + size_t(row) * P * 3;
      for (int q = 0; q < P; ++q) {
        Vec3 c = pts.row(q).transpose();
        if (cvaePaper) c = fromCanonical(c, f.origin, f.headingDeg);
        dst[3 * q] = c.x(), dst[3 * q + 1] = c.y(), dst[3 * q + 2] = c.z();
      }
      // at the crop origin, facing +Z, in the state the request asks for there
      cvaeCondition(sb.cond.ptr() + size_t(row) * kCvaeCondDim, 0.f, 0.f, 0.f,
                    sit && i == N - 1 ? BodyState::Seated : BodyState::Standing);
      if (cvaePaper) {  // the reference conditions on the body's t and 6D r in the world
        float* b = sb.body.ptr() + size_t(row) * kBodyVec;
        const Vec3 t = f.origin - Vec3(rest.x(), ps.sdf.floorY(), rest.z());
        b[0] = t.x(), b[1] = t.y(), b[2] = t.z();
        matrixToRot6d<float>(rotationY<float>(f.headingDeg * kRadPerDeg), b + 3);
      }
    }
  }
  nn::Rng rng(rq.seed);
  trace("subgoals.crop_points", sb.points.ptr(), size_t(sb.points.numel()));
  const nn::Tensor samples = sampleSubgoalsTiled(*models.cvae, sb, K, rng);
  trace("subgoals.cvae_samples", samples.ptr(), size_t(samples.numel()));
  const auto& soles = body.contactParts.at("left_foot_sole");
  const auto& soles2 = body.contactParts.at("right_foot_sole");
  const auto& glute = body.contactParts.at("gluteus");
  const float floorY = ps.sdf.floorY();
  const FootRest footRestHeights = footRest(body, rq.beta, ws);
  std::vector<BodyVec> goalBodies(static_cast<size_t>(N));
  for (int i = 0; i < N; ++i) {
    const bool seatedGoal = sit && i == N - 1;
    double bestScore = 1e30;
    for (int k = 0; k < K; ++k) {
      BodyVec v = Eigen::Map<const BodyVec>(samples.ptr() + size_t(i * K + k) * kBodyVec);
      if (!cvaePaper) v = bodyVecToWorld(v, frames[size_t(i)], rest);
      // The planner decides where the pelvis is and where the body faces: snap the sample's
      // floor position and heading to them (its height, tilt and posture stay the CVAE's).
      {
        const Mat3 R = rot6dToMatrix<float>(v.data() + 3);
        const float h = headingOf<float>(R);
        matrixToRot6d<float>(Mat3(rotationY<float>(frames[size_t(i)].headingDeg * kRadPerDeg - h) * R), v.data() + 3);
      }
      BodyParams p = bodyParamsOf(v.data(), prior, rq.beta);
      p.t.x() = frames[size_t(i)].origin.x() - rest.x();
      p.t.z() = frames[size_t(i)].origin.z() - rest.z();
      bodyForward(body, p, ws, ForwardOptions{true});
      float soleMin = 1e9f, gluteMin = 1e9f;
      for (int q : soles) soleMin = std::min(soleMin, ws.vertices(q, 1));
      for (int q : soles2) soleMin = std::min(soleMin, ws.vertices(q, 1));
      for (int q : glute) gluteMin = std::min(gluteMin, ws.vertices(q, 1));
      // vertical placement: standing on the floor, or seated on the seat top
      const float dy = seatedGoal ? sit->seatHeight - gluteMin : floorY - soleMin;
      p.t.y() += dy;
      int inside = 0, n = 0;
      for (int q = 0; q < body.numVertices(); q += 4, ++n)
        if (ps.sdf.distance(ws.vertices.row(q).transpose() + Vec3(0, dy, 0)) < -0.01f) ++inside;
      const float pelvisH = ws.joints(0, 1) + dy - floorY;
      const bool standing = pelvisH > 0.8f * standPelvis;
      double score = 10.0 * inside / n + 2.0 * std::abs(dy);
      // seated: the feet should reach the floor with the gluteus on the seat (a posture for a
      // higher seat would put them through the floor, one for a lower seat in the air)
      // captured sits rest both feet flat on the floor (heel and toe at their rest heights) and
      // the hands low, on the thighs or the seat: the CVAE's seated samples also include legs
      // stretched out with the toes up and arms held out, which read as a kick and a flail
      if (seatedGoal) {
        score += (standing ? 1.0 : 0.0) + 5.0 * std::abs(soleMin + dy - floorY);
        const float py = ws.joints(0, 1);
        for (int k = 0; k < 2; ++k) {
          score += 5.0 * (std::abs(ws.joints(7 + k, 1) + dy - floorY - footRestHeights.heel) + std::abs(ws.joints(10 + k, 1) + dy - floorY - footRestHeights.toe));
          score += 2.0 * std::max(0.f, ws.joints(20 + k, 1) - py - 0.05f);
        }
      }
      else score += standing ? 0.0 : 1.0;
      if (score < bestScore) {
        bestScore = score;
        goalBodies[size_t(i)] = v;
        goalBodies[size_t(i)].segment<3>(0) = p.t;
      }
    }
  }
  // The seated end is fitted to the seat (SubgoalFit: the CVAE's seated postures float above the
  // seat with the feet in the air; the optimizer holds anchors fixed, so it would not land them).
  if (sit) {
    nn::Tensor one(nn::Shape{1, kBodyVec}), beta(nn::Shape{1, kBetas});
    std::copy_n(goalBodies.back().data(), kBodyVec, one.ptr());
    std::copy_n(rq.beta.data(), kBetas, beta.ptr());
    const CanonicalFrame& f = frames.back();
    const SubgoalTarget g{f.origin.x(), f.origin.z(), f.headingDeg * kRadPerDeg};
    const SubgoalFitResult fr = fitSubgoalBodies(body, prior, one, beta, {BodyState::Seated}, {g},
                                                 [&](nn::Tape& t, nn::Var p) { return sdfDistance(t, ps.sdf, p); });
    goalBodies.back() = Eigen::Map<const BodyVec>(fr.bodies.ptr());
    // the captured sits' end posture: feet flat in front of the knees, hands on the thighs
    BodyParams sp = bodyParamsOf(goalBodies.back().data(), prior, rq.beta);
    SeatedPoseOptions so;
    so.floorY = floorY;
    seatedPose(body, sp, so, ws);
    goalBodies.back().segment<kPoseLatent>(9) = prior.encodeMean(sp.pose);
    // the re-encoded posture sits the gluteus a little differently: put it back onto the seat top
    const BodyParams settled = bodyParamsOf(goalBodies.back().data(), prior, rq.beta);
    bodyForward(body, settled, ws, ForwardOptions{true});
    float gluteLow = 1e9f;
    for (int q : glute) gluteLow = std::min(gluteLow, ws.vertices(q, 1));
    goalBodies.back()[1] += sit->seatHeight - gluteLow;
  }
  for (const BodyVec& g : goalBodies) trace("subgoals.body", g.data(), size_t(g.size()));
  res.seconds.subgoals = since(t1);

  // ---------------------------------------------------------------- walking (motion matching)
  // With Locomotion::Matching the whole route is walked with captured walking, and a sit is a
  // captured sit-down (the database clip whose seated pelvis height is nearest the fitted seated
  // body's) placed on the seat: the walk ends where that clip starts, the clip is eased from the
  // walk's last frame onto the fitted seated body, and no segment network runs.
  auto t15 = Clock::now();
  std::vector<BodyVec> lead;                    // frames before segBodies.front()
  std::vector<int> leadAnchors;                 // of them, the ones the optimizer holds
  std::vector<BodyVec> segBodies = goalBodies;  // the bodies the segment stage goes between
  if (rq.locomotion == Locomotion::Matching) {
    report("walking", 0.12);
    if (!models.motion) throw Error("synthesize: locomotion matching needs the motion database motion_db.safetensors");
    LocomotionOptions lo = rq.walking;
    lo.startHeadingRad = goals.front().headingDeg * kRadPerDeg;
    lo.seed = rq.seed;
    lo.endHeadingRad.reset();
    if (!sit && rq.endHeadingDeg) lo.endHeadingRad = *rq.endHeadingDeg * kRadPerDeg;
    std::vector<FloorXZ> route = res.path.points;
    std::vector<BodyVec> sitDown;
    if (sit) {
      // placed where the fitted seated body sits, at its pelvis height first, then raised or
      // lowered so that the captured seated frame's gluteus rests on the seat top
      const BodyVec& seated = goalBodies.back();
      const Vec3 pelvis = rest + seated.segment<3>(0);
      float height = pelvis.y() - floorY;
      sitDown = detail::placeOnSeat(*models.motion, TransitionKind::SitDown, body, prior, rq.beta, *sit,
                                    FloorXZ(pelvis.x(), pelvis.z()), height, floorY, rest, ws);
      // the walk ends where the sit-down starts (facing as it does) when that point is walkable;
      // else at the seat's approach point, the difference eased out over the sit-down
      const FloorXZ from(sitDown.front()[0] + rest.x(), sitDown.front()[2] + rest.z());
      if (ps.walk.walkableAt(from.x(), from.y())) route.back() = from;
      lo.endHeadingRad = headingOf<float>(rot6dToMatrix<float>(sitDown.front().data() + 3));
    }
    const LocomotionResult lr = matchLocomotion(*models.motion, route, floorY, rest, lo);
    res.walking = {lr.searches, lr.switches, int(lr.frames.size()), lr.endCorrectionM};
    if (sit) {
      lead = lr.frames;
      leadAnchors = {0, int(lr.frames.size()) - 1};
      std::vector<BodyVec> mid;
      blendSegment(sitDown, lr.frames.back(), sitDown.back(), mid);
      lead.insert(lead.end(), mid.begin(), mid.end());
      goalBodies.back() = sitDown.back();  // the captured seated posture on the seat
      segBodies = {goalBodies.back()};
    } else {
      lead.assign(lr.frames.begin(), lr.frames.end() - 1);
      leadAnchors = {0};
      segBodies = {lr.frames.back()};
    }
  }
  const int SS = int(segBodies.size()) - 1;
  res.seconds.walking = since(t15);

  // ---------------------------------------------------------------- segments (RouteNet + PoseNet)
  report("segments", 0.15);
  auto t2 = Clock::now();
  const bool segPaper = method.world;
  SegmentBatch seg;
  const int PS = method.points;
  seg.start.resize(nn::Shape{SS, kBodyVec});
  seg.end.resize(nn::Shape{SS, kBodyVec});
  seg.interp.resize(nn::Shape{SS, kSegT, kBodyVec});
  seg.target = nn::Tensor::zeros(nn::Shape{SS, kSegT, kBodyVec});
  seg.points.resize(nn::Shape{SS, PS, 3});
  seg.beta.resize(nn::Shape{SS, kBetas});
  seg.probes.resize(nn::Shape{SS, kSegT, kSceneProbes});
  seg.index.assign(size_t(SS), 0);
  seg.pairing.assign(size_t(SS), 0);
  std::vector<CanonicalFrame> segFrames(static_cast<size_t>(SS));
  std::vector<BodyVec> interp;
  for (int s = 0; s < SS; ++s) {
    BodyVec a = segBodies[size_t(s)], b = segBodies[size_t(s + 1)];
    BodyParams pa;
    pa.t = a.segment<3>(0);
    pa.r = a.segment<6>(3);
    const CanonicalFrame f = canonicalFrameOf(pa, rest);
    segFrames[size_t(s)] = f;
    const Vec3 endFloor(rest.x() + b[0], 0.f, rest.z() + b[2]);
    const CropSpec spec = cropForSegment(f.origin, f.headingDeg, endFloor, 1.0f, PS);
    cropPoints(ps.contacts, spec, rq.seed * 104729u + uint64_t(s), cw, pts);
    if (!segPaper) a = bodyVecToCanonical(a, f, rest), b = bodyVecToCanonical(b, f, rest);
    interpolateSegment(a, b, interp);
    std::copy_n(a.data(), kBodyVec, seg.start.ptr() + size_t(s) * kBodyVec);
    std::copy_n(b.data(), kBodyVec, seg.end.ptr() + size_t(s) * kBodyVec);
    for (int k = 0; k < kSegT; ++k) std::copy_n(interp[size_t(k)].data(), kBodyVec, seg.interp.ptr() + (size_t(s) * kSegT + k) * kBodyVec);
    std::copy_n(rq.beta.data(), kBetas, seg.beta.ptr() + size_t(s) * kBetas);
    // the scene's SDF around each interpolated frame (in the segment's frame, as in training)
    sceneProbeFeatures(seg.interp.ptr() + size_t(s) * kSegT * kBodyVec, rest,
                       [&](const Vec3& p) { return ps.sdf.distance(segPaper ? p : fromCanonical(p, f.origin, f.headingDeg)); },
                       seg.probes.ptr() + size_t(s) * kSegT * kSceneProbes);
    float* dst = seg.points.ptr() + size_t(s) * PS * 3;
    for (int q = 0; q < PS; ++q) {
      Vec3 c = pts.row(q).transpose();
      if (segPaper) c = fromCanonical(c, f.origin, f.headingDeg);
      dst[3 * q] = c.x(), dst[3 * q + 1] = c.y(), dst[3 * q + 2] = c.z();
    }
  }
  trace("segments.points", seg.points.ptr(), size_t(seg.points.numel()));
  trace("segments.probes", seg.probes.ptr(), size_t(seg.probes.numel()));
  const nn::Tensor pred = SS > 0 ? method.predict(seg) : seg.interp;
  trace("segments.pred", pred.ptr(), size_t(pred.numel()));
  if (pred.shape != seg.interp.shape)
    throw Error("synthesize: segment method '" + method.name + "' returned shape " + pred.shape.str() + ", expected " +
                seg.interp.shape.str());
  // Each segment is blended (retrieval.h blendSegment) so that it meets its end body: the
  // predicted in-betweens do not end exactly at the given end body (a sit's last predicted frames
  // sit ~10 cm lower than the fitted seated body), and the hard anchor would otherwise close the
  // gap within the last frame or two — a kick of the legs and arms. The would-be frame after the
  // last prediction is extrapolated linearly (t, p, h) and the offset to the end body is eased in
  // over the segment; the start already matches.
  nn::Tensor blended = pred;
  {
    std::vector<BodyVec> seg62(static_cast<size_t>(kSegmentFrames)), mid;
    for (int s = 0; s < SS; ++s) {
      const float* ps = pred.ptr() + size_t(s) * kSegT * kBodyVec;
      const BodyVec a = Eigen::Map<const BodyVec>(seg.start.ptr() + size_t(s) * kBodyVec);
      const BodyVec b = Eigen::Map<const BodyVec>(seg.end.ptr() + size_t(s) * kBodyVec);
      seg62.front() = a;
      for (int k = 0; k < kSegT; ++k) seg62[size_t(k + 1)] = Eigen::Map<const BodyVec>(ps + size_t(k) * kBodyVec);
      BodyVec next = 2.f * seg62[size_t(kSegT)] - seg62[size_t(kSegT - 1)];
      next.segment<6>(3) = seg62[size_t(kSegT)].segment<6>(3);
      seg62.back() = next;
      blendSegment(seg62, a, b, mid);
      for (int k = 0; k < kSegT; ++k) std::copy_n(mid[size_t(k)].data(), kBodyVec, blended.ptr() + (size_t(s) * kSegT + k) * kBodyVec);
    }
  }
  // chain: body 0, 60 frames, body 1, 60 frames, …, body N−1
  std::vector<MotionFrame> mf;
  mf.reserve(lead.size() + size_t(SS * (kSegT + 1) + 1));
  auto push = [&](const BodyVec& v) {
    MotionFrame m;
    m.t = v.segment<3>(0);
    matrixToRot6d<float>(rot6dToMatrix<float>(v.data() + 3), m.r.data());  // clean 6D
    m.p = v.segment<kPoseLatent>(9);
    m.h = v.segment<2 * kHandPca>(9 + kPoseLatent);
    mf.push_back(m);
  };
  for (int a : leadAnchors) res.subgoalFrames.push_back(a);
  for (const BodyVec& v : lead) push(v);
  for (int s = 0; s < SS; ++s) {
    res.subgoalFrames.push_back(int(mf.size()));
    push(segBodies[size_t(s)]);
    for (int k = 0; k < kSegT; ++k) {
      BodyVec v = Eigen::Map<const BodyVec>(blended.ptr() + (size_t(s) * kSegT + k) * kBodyVec);
      if (!segPaper) v = bodyVecToWorld(v, segFrames[size_t(s)], rest);
      push(v);
    }
  }
  res.subgoalFrames.push_back(int(mf.size()));
  push(segBodies.back());
  res.seconds.segments = since(t2);

  // Contact parts per frame: only the stance foot (the lower ankle, both when both are within
  // 4 cm of the lowest) — pulling a swing foot to the floor drags it along and is what foot
  // skating measures; the seated end of a sit adds gluteus and thighs.
  res.contactParts.assign(mf.size(), kContactFeet);
  const std::vector<BodyParams> init = decodeMotionFrames(prior, mf, rq.beta);
  for (size_t f = 0; f < init.size(); ++f) {
    bodyForward(body, init[f], ws, ForwardOptions{false});
    res.contactParts[f] = detail::stanceFeet(ws);
  }
  if (sit) {
    const int lastStart = res.subgoalFrames[res.subgoalFrames.size() - 2];
    for (int f = lastStart; f < int(mf.size()); ++f)
      if (mf[size_t(f)].t.y() + rest.y() - floorY < 0.8f * standPelvis) res.contactParts[size_t(f)] |= kContactSeated;
    res.contactParts.back() = kContactSeated;
  }

  // ---------------------------------------------------------------- optimization
  traceFrames("motion.networks", mf);
  auto t3 = Clock::now();
  // Matched walking is captured motion on a route with clearance: optimizing it would mostly slide
  // its feet (toe skating 0.005 → 0.30 m/s before the foot lock). The optimizer works on the
  // frames from the walk's last frame on (a sit-down and the seated end) and, where a walking
  // frame puts the body into furniture (an arm swinging into a table, a turn beside a sofa), from
  // half a second before the first such frame.
  int free0 = 0;
  if (rq.optimize && res.walking) {
    free0 = res.walking->frames - 1;
    for (int f = 0; f < res.walking->frames - 1; ++f)
      if (detail::penetrates(init[size_t(f)], body, ps.sdf, ws)) {
        free0 = std::max(0, f - 15);
        break;
      }
  }
  if (rq.optimize && int(mf.size()) - free0 > 2) {
    report("optimize", 0.25);
    // the walk's last frame is a sub-goal body of the result but not held: where it brushes the
    // seat the optimizer moves it like the frames around it
    std::vector<int> anchors = res.subgoalFrames;
    if (res.walking) anchors.erase(std::remove(anchors.begin(), anchors.end(), res.walking->frames - 1), anchors.end());
    if (res.walking && free0 < res.walking->frames - 1) anchors.push_back(free0);
    MotionOptimizerResult o = detail::optimizeRange(mf, free0, int(mf.size()) - 1, anchors, res.contactParts, body, prior, ps,
                                                    rq, [&](double f) { report("optimize", 0.25 + 0.74 * f); });
    res.before = o.before;
    res.after = o.after;
    res.history = std::move(o.history);
    res.optimizerProfile = o.profile;
    traceFrames("motion.optimized", mf);
  }
  res.seconds.optimize = since(t3);
  if (rq.optimize && rq.footLock) report("foot lock", 0.99);
  detail::finishMotion(mf, body, prior, rq, floorY, ws, res);
  res.sit = sit;
  res.seconds.total = since(t0);
  report("done", 1.0);
  return res;
}

namespace detail {

std::vector<BodyVec> placeOnSeat(const MotionDatabase& db, TransitionKind kind, const BodyModel& body, const PosePrior& prior,
                                 const Eigen::Matrix<float, kBetas, 1>& beta, const SitTarget& seat, const FloorXZ& at,
                                 float& height, float floorY, const Vec3& rest, BodyWorkspace& ws) {
  const std::vector<int>& glute = body.contactParts.at("gluteus");
  std::vector<BodyVec> frames;
  for (int pass = 0; pass < 2; ++pass) {
    frames = placeTransition(db, kind, at, seat.headingDeg * kRadPerDeg, height, floorY, rest);
    const BodyVec& seated = kind == TransitionKind::SitDown ? frames.back() : frames.front();
    bodyForward(body, bodyParamsOf(seated.data(), prior, beta), ws, ForwardOptions{true});
    float gluteLow = 1e9f;
    for (int q : glute) gluteLow = std::min(gluteLow, ws.vertices(q, 1));
    height += seat.seatHeight - gluteLow;
  }
  frames = placeTransition(db, kind, at, seat.headingDeg * kRadPerDeg, height, floorY, rest);
  return frames;
}

std::uint32_t stanceFeet(const BodyWorkspace& ws) {
  const float l = ws.joints(7, 1), r = ws.joints(8, 1);
  std::uint32_t bits = 0;
  if (l <= r + 0.04f) bits |= kContactLeftFoot;
  if (r <= l + 0.04f) bits |= kContactRightFoot;
  return bits;
}

FloorXZ snapToWalkable(const WalkableMap& walk, const FloorXZ& p, float snap, const std::string& name, SynthesisResult& res) {
  if (snap <= 0 || walk.walkableAt(p.x(), p.y())) return p;
  float qx = 0, qz = 0;
  if (!walk.nearestWalkable(p.x(), p.y(), qx, qz)) return p;
  const FloorXZ q(qx, qz);
  const float d = (q - p).norm();
  if (d > snap) return p;
  res.snapped.push_back({name, p, q, d});
  return q;
}

bool penetrates(const BodyParams& frame, const BodyModel& body, const SceneSDF& sdf, BodyWorkspace& ws) {
  bodyForward(body, frame, ws, ForwardOptions{true});
  for (int q = 0; q < body.numVertices(); q += 4)
    if (sdf.distance(ws.vertices.row(q).transpose()) < -0.01f) return true;
  return false;
}

void finishMotion(const std::vector<MotionFrame>& mf, const BodyModel& body, const PosePrior& prior, const SynthesisRequest& rq,
                  float floorY, BodyWorkspace& ws, SynthesisResult& res) {
  res.motion.fps = 30.f;
  res.motion.beta = rq.beta;
  res.motion.frames = decodeMotionFrames(prior, mf, rq.beta);
  if (rq.optimize && rq.footLock) {
    const auto t4 = Clock::now();
    FootLockOptions fo;
    fo.floorY = floorY;
    res.footLock = footLock(body, res.motion, fo, ws);
    res.seconds.footLock = since(t4);
  }
  for (int f : res.subgoalFrames) res.subgoalBodies.push_back(res.motion.frames[size_t(f)]);
}

MotionOptimizerResult optimizeRange(std::vector<MotionFrame>& mf, int a, int b, const std::vector<int>& anchors,
                                    const std::vector<std::uint32_t>& contactParts, const BodyModel& body,
                                    const PosePrior& prior, const PreparedScene& ps, const SynthesisRequest& rq,
                                    const std::function<void(double)>& progress) {
  MotionProblem mp;
  mp.model = &body;
  mp.prior = &prior;
  mp.beta = rq.beta;
  mp.sdf = &ps.sdf;
  mp.contacts = &ps.contacts;
  mp.frames.assign(mf.begin() + a, mf.begin() + b + 1);
  for (int k : anchors)
    if (k >= a && k <= b) mp.anchors.push_back(k - a);
  mp.contactParts.assign(contactParts.begin() + a, contactParts.begin() + b + 1);
  int total = 0;
  for (const auto& st : rq.optimizer.stages) total += st.iterations;
  int done = 0;
  MotionOptimizerResult o = optimizeMotion(mp, rq.optimizer, [&](const MotionEnergies&) {
    ++done;
    if (progress) progress(double(done) / std::max(1, total));
  });
  std::copy(o.frames.begin(), o.frames.end(), mf.begin() + a);
  return o;
}

}  // namespace detail

}  // namespace lm
