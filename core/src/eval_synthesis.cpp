// Long-term synthesis with an exchangeable segment stage (the evaluation's baselines). Contract in
// eval_synthesis.h. synthesizeWith below is synthesize() of synthesizer.cpp with only the segment
// prediction (and the model checks) changed; keep the two in step.
#include "longmotion/eval_synthesis.h"

#include <chrono>
#include <cmath>
#include <cstring>

#include "longmotion/rotations.h"
#include "longmotion/scene_crops.h"
#include "longmotion/training.h"

namespace lm {

namespace {
constexpr float kPi = 3.14159265358979f;
constexpr float kRadPerDeg = kPi / 180.f;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string xz(const Eigen::Vector2f& p) {
  char b[64];
  std::snprintf(b, sizeof b, "(%.2f, %.2f)", p.x(), p.y());
  return b;
}
float headingOfStep(const FloorXZ& a, const FloorXZ& b) {
  return std::atan2(b.x() - a.x(), b.y() - a.y()) / kRadPerDeg;
}

BodyParams paramsOf(const BodyVec& v, const PosePrior& prior, const Eigen::Matrix<float, kBetas, 1>& beta) {
  BodyParams p;
  p.t = v.segment<3>(0);
  p.r = v.segment<6>(3);
  p.pose = prior.decodePose(v.segment<kPoseLatent>(9));
  p.hands = v.segment<2 * kHandPca>(9 + kPoseLatent);
  p.beta = beta;
  return p;
}
}  // namespace

SegmentMethod segmentsLinear() {
  return SegmentMethod{"linear interpolation", false, 512, [](const SegmentBatch& b) { return b.interp; }};
}

SegmentMethod segmentsRoutePose(const RouteNet& route, const PoseNet& pose, const std::string& name) {
  const NetConfig& c = route.config();
  return SegmentMethod{name, c.variant == NetVariant::Paper, c.points,
                       [&route, &pose](const SegmentBatch& b) { return predictSegments(route, pose, b); }};
}

SegmentMethod segmentsBase(const BaseNet& base, const std::string& name) {
  const NetConfig& c = base.config();
  return SegmentMethod{name, c.variant == NetVariant::Paper, c.points,
                       [&base](const SegmentBatch& b) { return predictSegmentsBase(base, b); }};
}

SegmentMethod segmentsRetrieval(const MotionBank& bank, const std::string& name) {
  return SegmentMethod{name, false, 512, [&bank](const SegmentBatch& b) { return retrieveSegments(bank, b); }};
}

nn::Tensor predictRouteCvae(const RouteNet& route, const SubgoalCVAE& cvae, const SegmentBatch& b, nn::Rng& rng) {
  if (route.config().variant != NetVariant::Ours || cvae.config().variant != NetVariant::Ours)
    throw Error("Route+CVAE: needs the ours RouteNet and SubgoalCVAE (canonical frames)");
  const int B = b.size(), T = kSegT, P = cvae.config().points, PB = b.points.shape[1];
  if (PB < P) throw Error("Route+CVAE: the batch has " + std::to_string(PB) + " crop points, the CVAE needs " + std::to_string(P));
  nn::Tensor r;
  {
    nn::Tape t;
    r = route.forward(t, b).value();  // [B, 60, 9]
  }
  // The CVAE condition (PointNet of the re-centred crop, β) at every kCondStep-th frame and the
  // last; linearly interpolated in between (the crop moves a few cm per frame).
  constexpr int kCondStep = 6;
  std::vector<int> keys;
  for (int k = 0; k < T; k += kCondStep) keys.push_back(k);
  if (keys.back() != T - 1) keys.push_back(T - 1);
  const int KN = int(keys.size()), NK = B * KN, N = B * T;
  SubgoalBatch sb;
  sb.body = nn::Tensor::zeros(nn::Shape{NK, kBodyVec});
  sb.beta.resize(nn::Shape{NK, kBetas});
  sb.points.resize(nn::Shape{NK, P, 3});
  sb.cond.resize(nn::Shape{NK, 4});
  sb.state.assign(size_t(NK), BodyState::Standing);
  sb.boxes.assign(size_t(NK), {});
  sb.index.assign(size_t(NK), 0);
  const int stride = PB / P;
  for (int i = 0; i < B; ++i) {
    const float* st = b.start.ptr() + size_t(i) * kBodyVec;
    for (int kk = 0; kk < KN; ++kk) {
      const int k = keys[size_t(kk)], row = i * KN + kk;
      const float* rv = r.ptr() + (size_t(i) * T + k) * kRouteDim;
      // pelvis = t + J0 and the canonical start pelvis is on the origin, so J0.xz = −t_start.xz
      const Vec3 origin(rv[0] - st[0], 0.f, rv[2] - st[2]);
      const float h = headingOf<float>(rot6dToMatrix<float>(rv + 3)) / kRadPerDeg;
      const float* src = b.points.ptr() + size_t(i) * PB * 3;
      float* dst = sb.points.ptr() + size_t(row) * P * 3;
      for (int q = 0; q < P; ++q) {
        const float* c = src + size_t(q * stride) * 3;
        const Vec3 l = toCanonical(Vec3(c[0], c[1], c[2]), origin, h);
        dst[3 * q] = l.x(), dst[3 * q + 1] = l.y(), dst[3 * q + 2] = l.z();
      }
      float* cond = sb.cond.ptr() + size_t(row) * 4;
      cond[0] = 0, cond[1] = 0, cond[2] = 0, cond[3] = 1;
      std::copy_n(b.beta.ptr() + size_t(i) * kBetas, kBetas, sb.beta.ptr() + size_t(row) * kBetas);
    }
  }
  nn::Tensor keyCond;
  {
    nn::Tape t;
    keyCond = cvae.condition(t, sb).value();  // [NK, C]
  }
  const int C = keyCond.shape[1];
  nn::Tensor condAll(nn::Shape{N, C});
  for (int i = 0; i < B; ++i)
    for (int k = 0, kk = 0; k < T; ++k) {
      while (kk + 1 < KN - 1 && keys[size_t(kk + 1)] <= k) ++kk;
      const int k0 = keys[size_t(kk)], k1 = keys[size_t(std::min(kk + 1, KN - 1))];
      const float w = k1 > k0 ? float(k - k0) / float(k1 - k0) : 0.f;
      const float* a0 = keyCond.ptr() + size_t(i * KN + kk) * C;
      const float* a1 = keyCond.ptr() + size_t(i * KN + std::min(kk + 1, KN - 1)) * C;
      float* o = condAll.ptr() + size_t(i * T + k) * C;
      for (int c = 0; c < C; ++c) o[c] = (1.f - w) * a0[c] + w * a1[c];
    }
  nn::Tensor z = nn::Tensor::zeros(nn::Shape{N, kPoseLatent});
  nn::Tensor zs = nn::Tensor::zeros(nn::Shape{B, kPoseLatent});
  rng.fillNormal(zs);
  for (int i = 0; i < B; ++i)
    for (int k = 0; k < T; ++k) std::copy_n(zs.ptr() + size_t(i) * kPoseLatent, kPoseLatent, z.ptr() + size_t(i * T + k) * kPoseLatent);
  nn::Tensor bodies;
  {
    nn::Tape t;
    bodies = cvae.decode(t, t.constant(z), t.constant(condAll)).value();  // [N, 65]
  }
  nn::Tensor y(nn::Shape{B, T, kBodyVec});
  for (int row = 0; row < N; ++row) {
    float* o = y.ptr() + size_t(row) * kBodyVec;
    std::copy_n(r.ptr() + size_t(row) * kRouteDim, kRouteDim, o);
    std::copy_n(bodies.ptr() + size_t(row) * kBodyVec + kRouteDim, kBodyVec - kRouteDim, o + kRouteDim);
  }
  return y;
}

SegmentMethod segmentsRouteCvae(const RouteNet& route, const SubgoalCVAE& cvae, std::uint64_t seed, const std::string& name) {
  return SegmentMethod{name, false, std::max(route.config().points, cvae.config().points),
                       [&route, &cvae, seed](const SegmentBatch& b) {
                         // the latent of each call depends on the seed and the first start body only
                         std::uint64_t h = seed * 0x9E3779B97F4A7C15ull;
                         if (b.size() > 0)
                           for (int q = 0; q < kBodyVec; ++q) {
                             std::uint32_t u;
                             std::memcpy(&u, b.start.ptr() + q, 4);
                             h = (h ^ u) * 0x100000001B3ull;
                           }
                         nn::Rng rng(h);
                         return predictRouteCvae(route, cvae, b, rng);
                       }};
}

SynthesisResult synthesizeWith(const SynthesisModels& models, const PreparedScene& ps, const BodyModel& body,
                               const SynthesisRequest& rq, const SegmentMethod& method, const SynthesisProgress& progress) {
  validateRequest(rq);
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
  std::vector<FloorXZ> stops = {rq.start};
  for (const auto& v : rq.via) stops.push_back(v);
  stops.push_back(sit ? sit->approach : rq.end);
  std::vector<Subgoal> goals;
  for (size_t leg = 0; leg + 1 < stops.size(); ++leg) {
    PlannedPath p = planPath(ps.walk, stops[leg], stops[leg + 1]);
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
  first.position = rq.start;
  first.headingDeg = rq.startHeadingDeg ? *rq.startHeadingDeg
                                        : (goals.empty() ? 0.f : headingOfStep(rq.start, res.path.points.size() > 1 ? res.path.points[1] : goals[0].position));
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

  // ---------------------------------------------------------------- sub-goal bodies (CVAE, best of K)
  report("sub-goal bodies", 0.05);
  auto t1 = Clock::now();
  BodyWorkspace ws = makeWorkspace(body);
  const Vec3 rest = restPelvis(body, rq.beta, ws);
  const float standPelvis = rest.y();
  const NetConfig& cc = models.cvae->config();
  const bool cvaePaper = cc.variant == NetVariant::Paper;
  const int K = rq.candidates;
  SubgoalBatch sb;
  const int B = N * K, P = cc.points;
  sb.body = nn::Tensor::zeros(nn::Shape{B, kBodyVec});
  sb.beta.resize(nn::Shape{B, kBetas});
  sb.points.resize(nn::Shape{B, P, 3});
  sb.cond.resize(nn::Shape{B, 4});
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
    for (int k = 0; k < K; ++k) {
      const int row = i * K + k;
      std::copy_n(rq.beta.data(), kBetas, sb.beta.ptr() + size_t(row) * kBetas);
      float* dst = sb.points.ptr() + size_t(row) * P * 3;
      for (int q = 0; q < P; ++q) {
        Vec3 c = pts.row(q).transpose();
        if (cvaePaper) c = fromCanonical(c, f.origin, f.headingDeg);
        dst[3 * q] = c.x(), dst[3 * q + 1] = c.y(), dst[3 * q + 2] = c.z();
      }
      float* cond = sb.cond.ptr() + size_t(row) * 4;
      cond[0] = 0, cond[1] = 0, cond[2] = 0, cond[3] = 1;  // at the crop origin, facing +Z
      if (cvaePaper) {  // the reference conditions on the body's t and 6D r in the world
        float* b = sb.body.ptr() + size_t(row) * kBodyVec;
        const Vec3 t = f.origin - Vec3(rest.x(), ps.sdf.floorY(), rest.z());
        b[0] = t.x(), b[1] = t.y(), b[2] = t.z();
        matrixToRot6d<float>(rotationY<float>(f.headingDeg * kRadPerDeg), b + 3);
      }
    }
  }
  nn::Rng rng(rq.seed);
  const nn::Tensor samples = sampleSubgoals(*models.cvae, sb, &rng);
  const auto& soles = body.contactParts.at("left_foot_sole");
  const auto& soles2 = body.contactParts.at("right_foot_sole");
  const auto& glute = body.contactParts.at("gluteus");
  const float floorY = ps.sdf.floorY();
  std::vector<BodyVec> goalBodies(static_cast<size_t>(N));
  for (int i = 0; i < N; ++i) {
    const bool seatedGoal = sit && i == N - 1;
    double bestScore = 1e30;
    for (int k = 0; k < K; ++k) {
      BodyVec v = Eigen::Map<const BodyVec>(samples.ptr() + size_t(i * K + k) * kBodyVec);
      if (!cvaePaper) v = bodyVecToWorld(v, frames[size_t(i)], rest);
      // The planner decides where the pelvis is: snap the floor position of the sample to it.
      BodyParams p = paramsOf(v, prior, rq.beta);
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
      if (seatedGoal) score += standing ? 1.0 : 0.0;
      else score += standing ? 0.0 : 1.0;
      if (score < bestScore) {
        bestScore = score;
        goalBodies[size_t(i)] = v;
        goalBodies[size_t(i)].segment<3>(0) = p.t;
      }
    }
  }
  res.seconds.subgoals = since(t1);

  // ---------------------------------------------------------------- segments (RouteNet + PoseNet)
  report("segments", 0.15);
  auto t2 = Clock::now();
  const bool segPaper = method.world;
  SegmentBatch seg;
  const int PS = method.points;
  seg.start.resize(nn::Shape{S, kBodyVec});
  seg.end.resize(nn::Shape{S, kBodyVec});
  seg.interp.resize(nn::Shape{S, kSegT, kBodyVec});
  seg.target = nn::Tensor::zeros(nn::Shape{S, kSegT, kBodyVec});
  seg.points.resize(nn::Shape{S, PS, 3});
  seg.beta.resize(nn::Shape{S, kBetas});
  seg.index.assign(size_t(S), 0);
  seg.pairing.assign(size_t(S), 0);
  std::vector<CanonicalFrame> segFrames(static_cast<size_t>(S));
  std::vector<BodyVec> interp;
  for (int s = 0; s < S; ++s) {
    BodyVec a = goalBodies[size_t(s)], b = goalBodies[size_t(s + 1)];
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
    float* dst = seg.points.ptr() + size_t(s) * PS * 3;
    for (int q = 0; q < PS; ++q) {
      Vec3 c = pts.row(q).transpose();
      if (segPaper) c = fromCanonical(c, f.origin, f.headingDeg);
      dst[3 * q] = c.x(), dst[3 * q + 1] = c.y(), dst[3 * q + 2] = c.z();
    }
  }
  const nn::Tensor pred = method.predict(seg);
  if (pred.shape != seg.interp.shape)
    throw Error("synthesize: segment method '" + method.name + "' returned shape " + pred.shape.str() + ", expected " +
                seg.interp.shape.str());
  // chain: body 0, 60 frames, body 1, 60 frames, …, body N−1
  std::vector<MotionFrame> mf;
  mf.reserve(size_t(S * (kSegT + 1) + 1));
  auto push = [&](const BodyVec& v) {
    MotionFrame m;
    m.t = v.segment<3>(0);
    matrixToRot6d<float>(rot6dToMatrix<float>(v.data() + 3), m.r.data());  // clean 6D
    m.p = v.segment<kPoseLatent>(9);
    m.h = v.segment<2 * kHandPca>(9 + kPoseLatent);
    mf.push_back(m);
  };
  for (int s = 0; s < S; ++s) {
    res.subgoalFrames.push_back(int(mf.size()));
    push(goalBodies[size_t(s)]);
    for (int k = 0; k < kSegT; ++k) {
      BodyVec v = Eigen::Map<const BodyVec>(pred.ptr() + (size_t(s) * kSegT + k) * kBodyVec);
      if (!segPaper) v = bodyVecToWorld(v, segFrames[size_t(s)], rest);
      push(v);
    }
  }
  res.subgoalFrames.push_back(int(mf.size()));
  push(goalBodies.back());
  res.seconds.segments = since(t2);

  // contact parts: feet everywhere; the seated end of a sit (pelvis low in the last segment)
  res.contactParts.assign(mf.size(), kContactFeet);
  if (sit) {
    const int lastStart = res.subgoalFrames[size_t(S - 1)];
    for (int f = lastStart; f < int(mf.size()); ++f)
      if (mf[size_t(f)].t.y() + rest.y() - floorY < 0.8f * standPelvis) res.contactParts[size_t(f)] = kContactSeated;
    res.contactParts.back() = kContactSeated;
  }

  // ---------------------------------------------------------------- optimization
  auto t3 = Clock::now();
  if (rq.optimize) {
    report("optimize", 0.25);
    MotionProblem mp;
    mp.model = &body;
    mp.prior = &prior;
    mp.beta = rq.beta;
    mp.sdf = &ps.sdf;
    mp.contacts = &ps.contacts;
    mp.frames = mf;
    mp.anchors = res.subgoalFrames;
    mp.contactParts = res.contactParts;
    int total = 0;
    for (const auto& st : rq.optimizer.stages) total += st.iterations;
    int done = 0;
    MotionOptimizerResult o = optimizeMotion(mp, rq.optimizer, [&](const MotionEnergies&) {
      ++done;
      report("optimize", 0.25 + 0.74 * double(done) / std::max(1, total));
    });
    res.before = o.before;
    res.after = o.after;
    res.history = std::move(o.history);
    mf = std::move(o.frames);
  }
  res.seconds.optimize = since(t3);
  res.motion.fps = 30.f;
  res.motion.beta = rq.beta;
  res.motion.frames = decodeMotionFrames(prior, mf, rq.beta);
  for (int f : res.subgoalFrames) res.subgoalBodies.push_back(res.motion.frames[size_t(f)]);
  res.sit = sit;
  res.seconds.total = since(t0);
  report("done", 1.0);
  return res;
}

}  // namespace lm
