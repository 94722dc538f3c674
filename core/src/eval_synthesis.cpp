// Long-term synthesis with an exchangeable segment stage (the evaluation's baselines). Contract in
// eval_synthesis.h. synthesizeWith itself is in synthesizer.cpp (synthesize() is synthesizeWith with
// RouteNet + PoseNet), so the baselines share every other stage by construction.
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
}  // namespace

SegmentMethod segmentsLinear() {
  return SegmentMethod{"linear interpolation", false, 512, [](const SegmentBatch& b) { return b.interp; }};
}

SegmentMethod segmentsRoutePose(const RouteNet& route, const PoseNet& pose, const std::string& name) {
  const NetConfig& c = route.config();
  return SegmentMethod{name, c.variant == NetVariant::Paper, c.points,
                       [&route, &pose](const SegmentBatch& b) { return predictSegments(route, pose, b); }};
}

SegmentMethod segmentsRoutePose(std::vector<const RouteNet*> routes, std::vector<const PoseNet*> poses, const std::string& name) {
  if (routes.empty()) throw Error("segmentsRoutePose: no RouteNet");
  const NetConfig& c = routes[0]->config();
  return SegmentMethod{name, c.variant == NetVariant::Paper, c.points,
                       [routes, poses](const SegmentBatch& b) { return predictSegments(routes, poses, b); }};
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
  sb.cond.resize(nn::Shape{NK, kCvaeCondDim});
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
      cvaeCondition(sb.cond.ptr() + size_t(row) * kCvaeCondDim, 0.f, 0.f, 0.f, BodyState::Standing);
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

// synthesizeWith lives in synthesizer.cpp: synthesize() is synthesizeWith with RouteNet + PoseNet.


}  // namespace lm
