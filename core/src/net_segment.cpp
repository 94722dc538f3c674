// RouteNet, PoseNet and BaseNet: the short-term motion between two sub-goal bodies.
// Contract in networks.h.
#include "longmotion/networks.h"
#include "longmotion/nn/ops.h"

namespace lm {

using nn::Var;

namespace {
// [B, 65] start and end → [B, 2, len] sequence of a slice of each (the paper's two-step input).
Var twoSteps(Var start, Var end, int offset, int len) {
  const int B = start.shape()[0];
  return nn::concat({nn::reshape(nn::slice(start, 1, offset, len), nn::Shape{B, 1, len}),
                     nn::reshape(nn::slice(end, 1, offset, len), nn::Shape{B, 1, len})},
                    1);
}
Var flatten(Var x) {
  const nn::Shape s = x.shape();
  return nn::reshape(x, nn::Shape{s[0], int(s.numel() / s[0])});
}
std::vector<Var> withScene(std::vector<Var> xs, Var scene) {
  if (scene.valid()) xs.push_back(scene);
  return xs;
}
int sceneDim(const NetConfig& c) { return c.useScene ? (c.variant == NetVariant::Paper ? 32 : 64) : 0; }
bool usesProbes(const NetConfig& c) { return c.probes && c.useScene && c.variant == NetVariant::Ours; }
int probeDim(const NetConfig& c) { return usesProbes(c) ? kSceneProbes : 0; }
// Per-frame features, with the scene probes appended when the network reads them.
Var frameFeatures(nn::Tape& t, const NetConfig& c, const SegmentBatch& b, std::vector<Var> xs) {
  if (usesProbes(c)) {
    if (!(b.probes.shape == nn::Shape{b.size(), kSegT, kSceneProbes}))
      throw Error("segment network with scene probes: the batch has probes of shape " + b.probes.shape.str() + ", expected [" +
                  std::to_string(b.size()) + ", 60, " + std::to_string(kSceneProbes) + "]");
    xs.push_back(t.constant(b.probes));
  }
  return nn::concat(xs, 2);
}
}  // namespace

// ------------------------------------------------------------------ RouteNet

RouteNet::RouteNet(const NetConfig& c, uint64_t seed) : cfg_(c) {
  nn::Rng rng(seed);
  scene_ = SceneEncoder(ps_, "route.scene", c.useScene, sceneDim(c), rng);
  const int out = c.routeTOnly ? 3 : kRouteDim;
  if (c.variant == NetVariant::Paper) {
    // bi-LSTM hidden 64 over [start, end] (t, 6D) → 256; scene → 32; MLP 288 → 256 → 540
    lstm_ = nn::BiLSTM(ps_, "route.lstm", kRouteDim, 64, rng);
    head_ = nn::MLP(ps_, "route.head", {256 + sceneDim(c), 256, kSegT * out}, rng);
  } else {
    dec_ = TemporalDecoder(ps_, "route.dec", kRouteDim + 3 + probeDim(c), 2 * kRouteDim + sceneDim(c), out, c.channels, c.blocks, rng);
  }
}

Var RouteNet::forward(nn::Tape& t, const SegmentBatch& b) const {
  const int B = b.size();
  Var start = t.constant(b.start), end = t.constant(b.end);
  Var interp = nn::slice(t.constant(b.interp), 2, 0, kRouteDim);  // [B, 60, 9]
  Var scene = scene_(t, t.constant(b.points));
  const int out = cfg_.routeTOnly ? 3 : kRouteDim;
  Var y;
  if (cfg_.variant == NetVariant::Paper) {
    Var seq = flatten(lstm_(t, twoSteps(start, end, 0, kRouteDim)));  // [B, 256]
    y = nn::reshape(head_(t, nn::concat(withScene({seq}, scene), 1)), nn::Shape{B, kSegT, out});
    if (cfg_.routeTOnly) y = nn::concat({y, nn::slice(interp, 2, 3, 6)}, 2);
    return y;
  }
  Var cond = nn::concat(withScene({nn::slice(start, 1, 0, kRouteDim), nn::slice(end, 1, 0, kRouteDim)}, scene), 1);
  Var frame = frameFeatures(t, cfg_, b, {interp, t.constant(timeFeatures(B))});
  Var res = dec_(t, frame, cond);
  if (cfg_.routeTOnly) return nn::concat({nn::add(nn::slice(interp, 2, 0, 3), res), nn::slice(interp, 2, 3, 6)}, 2);
  return nn::add(interp, res);
}

// ------------------------------------------------------------------ PoseNet

PoseNet::PoseNet(const NetConfig& c, uint64_t seed) : cfg_(c) {
  nn::Rng rng(seed);
  scene_ = SceneEncoder(ps_, "pose.scene", c.useScene, sceneDim(c), rng);
  if (c.variant == NetVariant::Paper) {
    // bi-LSTM hidden 256 over [start pose, end pose] (56 each) → 1024; scene → 32; route 540 → 64;
    // MLP 1120 → 1024 → 3360
    lstm_ = nn::BiLSTM(ps_, "pose.lstm", kPoseDimNet, 256, rng);
    routeProj_ = nn::Linear(ps_, "pose.route", kSegT * kRouteDim, 64, rng);
    head_ = nn::MLP(ps_, "pose.head", {1024 + sceneDim(c) + 64, 1024, kSegT * kPoseDimNet}, rng);
  } else {
    dec_ = TemporalDecoder(ps_, "pose.dec", kPoseDimNet + kRouteDim + 3 + probeDim(c), 2 * kBodyVec + sceneDim(c), kPoseDimNet,
                           c.channels, c.blocks, rng);
  }
}

Var PoseNet::forward(nn::Tape& t, const SegmentBatch& b, Var route) const {
  const int B = b.size();
  Var start = t.constant(b.start), end = t.constant(b.end);
  Var scene = scene_(t, t.constant(b.points));
  if (cfg_.variant == NetVariant::Paper) {
    Var seq = flatten(lstm_(t, twoSteps(start, end, kRouteDim, kPoseDimNet)));  // [B, 1024]
    Var r = nn::leakyRelu(routeProj_(t, flatten(route)));
    return nn::reshape(head_(t, nn::concat(withScene({seq, r}, scene), 1)), nn::Shape{B, kSegT, kPoseDimNet});
  }
  Var interp = nn::slice(t.constant(b.interp), 2, kRouteDim, kPoseDimNet);
  Var cond = nn::concat(withScene({start, end}, scene), 1);
  Var frame = frameFeatures(t, cfg_, b, {interp, route, t.constant(timeFeatures(B))});
  return nn::add(interp, dec_(t, frame, cond));
}

// ------------------------------------------------------------------ BaseNet

BaseNet::BaseNet(const NetConfig& c, uint64_t seed) : cfg_(c) {
  nn::Rng rng(seed);
  scene_ = SceneEncoder(ps_, "base.scene", c.useScene, sceneDim(c), rng);
  if (c.variant == NetVariant::Paper) {
    lstm_ = nn::BiLSTM(ps_, "base.lstm", kBodyVec, 256, rng);
    head_ = nn::MLP(ps_, "base.head", {1024 + sceneDim(c), 1024, kSegT * kBodyVec}, rng);
  } else {
    dec_ = TemporalDecoder(ps_, "base.dec", kBodyVec + 3, 2 * kBodyVec + sceneDim(c), kBodyVec, c.channels, c.blocks, rng);
  }
}

Var BaseNet::forward(nn::Tape& t, const SegmentBatch& b) const {
  const int B = b.size();
  Var start = t.constant(b.start), end = t.constant(b.end);
  Var scene = scene_(t, t.constant(b.points));
  if (cfg_.variant == NetVariant::Paper) {
    Var seq = flatten(lstm_(t, twoSteps(start, end, 0, kBodyVec)));
    return nn::reshape(head_(t, nn::concat(withScene({seq}, scene), 1)), nn::Shape{B, kSegT, kBodyVec});
  }
  Var interp = t.constant(b.interp);
  Var cond = nn::concat(withScene({start, end}, scene), 1);
  Var frame = nn::concat({interp, t.constant(timeFeatures(B))}, 2);
  return nn::add(interp, dec_(t, frame, cond));
}

}  // namespace lm
