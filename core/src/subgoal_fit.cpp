// SubgoalFit: placement and a short contact / collision fit of sub-goal bodies. Contract in
// subgoal_fit.h.
#include "longmotion/subgoal_fit.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "longmotion/body_ops.h"
#include "longmotion/nn/ops.h"
#include "longmotion/nn/optim.h"
#include "longmotion/rotations.h"
#include "longmotion/training.h"

namespace lm {

using nn::Shape;
using nn::Tensor;
using nn::Var;

namespace {

void check(bool ok, const std::string& what) {
  if (!ok) throw Error("fitSubgoalBodies: " + what);
}

// Per row and subset entry: 1 where the vertex belongs to one of the named parts.
std::vector<char> partFlags(const BodyModel& model, const std::vector<int>& subset, std::initializer_list<const char*> parts) {
  std::vector<char> on(size_t(model.numVertices()), 0), out(subset.size(), 0);
  for (const char* p : parts)
    for (int v : model.contactParts.at(p)) on[size_t(v)] = 1;
  for (size_t k = 0; k < subset.size(); ++k) out[k] = on[size_t(subset[k])];
  return out;
}

}  // namespace

SubgoalFitResult fitSubgoalBodies(const BodyModel& model, const PosePrior& prior, const Tensor& bodies, const Tensor& betas,
                                  const std::vector<BodyState>& states, const std::vector<SubgoalTarget>& targets,
                                  const SceneDistanceFn& distance, const SubgoalFitOptions& o) {
  check(bodies.shape.rank == 2 && bodies.shape[1] == kBodyVec, "bodies must be [B, 65]");
  const int B = int(bodies.shape[0]);
  check(int(states.size()) == B, "one state per body row is required (" + std::to_string(states.size()) + " for " +
                                     std::to_string(B) + " rows)");
  check(betas.shape.rank == 2 && betas.shape[1] == kBetas && (betas.shape[0] == 1 || betas.shape[0] == B),
        "betas must be [1, 10] or [B, 10]");
  check(bodies.data.allFinite(), "bodies contain a non-finite value");
  check(targets.empty() || int(targets.size()) == B, "targets must be empty or one per body row");
  check(o.iterations >= 0 && o.placementSteps >= 0, "iterations and placementSteps must be >= 0");
  check(o.lrT > 0 && o.lrP > 0, "learning rates must be > 0");
  check(o.collision >= 0 && o.contact >= 0 && o.pose >= 0 && o.hold >= 0 && o.contactSigma > 0, "weights must be >= 0 and sigma > 0");
  check(o.vertexStride >= 1, "vertexStride must be >= 1");
  check(bool(distance), "no scene distance given");

  SubgoalFitResult res;
  res.bodies = bodies;
  res.placementDy.assign(size_t(B), 0.f);
  res.energyBefore.assign(size_t(B), 0.f);
  res.energyAfter.assign(size_t(B), 0.f);
  if (B == 0) return res;

  const std::vector<int> subset = cvaeVertexSubset(model, o.vertexStride);
  const int V = int(subset.size());
  auto ctx = std::make_shared<BodyOpContext>(model, BodyOpConfig{subset, false});
  const std::vector<char> soles = partFlags(model, subset, {"left_foot_sole", "right_foot_sole"});
  const std::vector<char> seat = partFlags(model, subset, {"gluteus", "thighs"});
  const std::vector<char> glute = partFlags(model, subset, {"gluteus"});
  // support (placement) and contact (fit) vertices per row
  Tensor contactW = Tensor::zeros(Shape{B, V});
  std::vector<std::vector<char>> supportOf(static_cast<size_t>(B));
  for (int b = 0; b < B; ++b) {
    const BodyState s = states[size_t(b)];
    supportOf[size_t(b)] = s == BodyState::Seated ? glute : s == BodyState::Standing ? soles : std::vector<char>(size_t(V), 1);
    int n = 0;
    for (int k = 0; k < V; ++k) {
      const bool c = (s == BodyState::Seated && (seat[size_t(k)] || soles[size_t(k)])) || (s == BodyState::Standing && soles[size_t(k)]);
      contactW.ptr()[size_t(b) * V + k] = c ? 1.f : 0.f;
      n += c;
    }
    if (n > 0)
      for (int k = 0; k < V; ++k) contactW.ptr()[size_t(b) * V + k] /= float(n);
  }

  // variables and constants
  nn::Parameter T, Z;
  T.value = Tensor(Shape{B, 3});
  Z.value = Tensor(Shape{B, kPoseLatent});
  Tensor R(Shape{B, 6}), H(Shape{B, 2 * kHandPca});
  for (int b = 0; b < B; ++b) {
    const float* x = bodies.ptr() + size_t(b) * kBodyVec;
    std::copy_n(x, 3, T.value.ptr() + size_t(b) * 3);
    std::copy_n(x + 3, 6, R.ptr() + size_t(b) * 6);
    std::copy_n(x + 9, kPoseLatent, Z.value.ptr() + size_t(b) * kPoseLatent);
    std::copy_n(x + 9 + kPoseLatent, 2 * kHandPca, H.ptr() + size_t(b) * 2 * kHandPca);
  }
  // 0. targets: heading about +Y, then the pelvis floor point (pelvis joint = t + rest offset of β,
  // whatever the pose, so a shift of t moves it exactly)
  if (!targets.empty()) {
    BodyWorkspace ws = makeWorkspace(model);
    for (int b = 0; b < B; ++b) {
      const SubgoalTarget& g = targets[size_t(b)];
      if (std::isnan(g.x)) continue;
      float* r6 = R.ptr() + size_t(b) * 6;
      const Mat3 Rb = rot6dToMatrix<float>(r6);
      matrixToRot6d<float>(Mat3(rotationY<float>(g.headingRad - headingOf<float>(Rb)) * Rb), r6);
      std::vector<float> x(bodies.ptr() + size_t(b) * kBodyVec, bodies.ptr() + size_t(b + 1) * kBodyVec);
      std::copy_n(r6, 6, x.data() + 3);
      const float* beta = betas.ptr() + size_t(betas.shape[0] == 1 ? 0 : b) * kBetas;
      bodyForward(model, bodyParamsOf(x.data(), prior, Eigen::Map<const Eigen::Matrix<float, kBetas, 1>>(beta)), ws,
                  ForwardOptions{false});
      T.value.ptr()[size_t(b) * 3] += g.x - ws.joints(0, 0);
      T.value.ptr()[size_t(b) * 3 + 2] += g.z - ws.joints(0, 2);
    }
  }
  nn::Tape tape;
  // posed subset vertices [B, V, 3] on the tape from t and latent z
  auto pose = [&](Var t, Var z) {
    return bodyPoints(tape, ctx, t, tape.constantRef(R), prior.decodeFrozen(tape, z), tape.constantRef(H),
                      tape.constantRef(betas)).vertices;
  };

  // 1. placement: vertical sphere tracing of the support vertices onto the scene
  for (int step = 0; step < o.placementSteps; ++step) {
    tape.clear();
    const Tensor& d = distance(tape, pose(tape.constantRef(T.value), tape.constantRef(Z.value))).value();
    check(d.numel() == int64_t(B) * V, "the scene distance must return [B, N] for [B, N, 3] points");
    bool moved = false;
    for (int b = 0; b < B; ++b) {
      float m = INFINITY;
      for (int k = 0; k < V; ++k)
        if (supportOf[size_t(b)][size_t(k)]) m = std::min(m, d.ptr()[size_t(b) * V + k]);
      if (!std::isfinite(m) || std::abs(m) < 1e-4f) continue;  // no scene, or touching
      T.value.ptr()[size_t(b) * 3 + 1] -= m;
      res.placementDy[size_t(b)] -= m;
      moved = true;
    }
    if (!moved) break;
  }

  // 2. fit of t and z
  const Tensor T0 = T.value, Z0 = Z.value;
  Tensor holdMask(Shape{B, 3});
  for (int b = 0; b < B; ++b) holdMask.ptr()[b * 3] = 1.f, holdMask.ptr()[b * 3 + 1] = 0.f, holdMask.ptr()[b * 3 + 2] = 1.f;
  nn::AdamOptions ao;
  ao.lr = o.lrT;
  nn::Adam adamT({&T}, ao);
  ao.lr = o.lrP;
  nn::Adam adamZ({&Z}, ao);
  Tensor bestT = T.value, bestZ = Z.value;
  std::vector<float> best(size_t(B), INFINITY);
  const float s2 = o.contactSigma * o.contactSigma;
  for (int it = 0; it <= o.iterations; ++it) {
    tape.clear();
    Var t = tape.param(T), z = tape.param(Z);
    Var d = distance(tape, pose(t, z));                                                   // [B, V]
    Var pen = nn::scale(nn::mean(nn::relu(nn::scale(d, -1.f)), 1), o.collision);          // [B]
    Var dd = nn::square(d);
    Var rho = nn::mul(dd, nn::exp(nn::scale(nn::log(nn::addScalar(dd, s2)), -1.f)));        // d² / (d² + σ²)
    Var cont = nn::scale(nn::sum(nn::mul(rho, tape.constantRef(contactW)), 1), o.contact);  // [B]
    Var dev = nn::scale(nn::mean(nn::square(nn::sub(z, tape.constantRef(Z0))), 1), o.pose);
    Var hold = nn::scale(nn::sum(nn::mul(nn::square(nn::sub(t, tape.constantRef(T0))), tape.constantRef(holdMask)), 1), o.hold);
    Var e = nn::add(nn::add(pen, cont), nn::add(dev, hold));                                // [B]
    const float* ev = e.value().ptr();
    for (int b = 0; b < B; ++b) {
      if (it == 0) res.energyBefore[size_t(b)] = ev[b];
      if (ev[b] < best[size_t(b)]) {
        best[size_t(b)] = ev[b];
        bestT.data.row(b) = T.value.data.row(b);
        bestZ.data.row(b) = Z.value.data.row(b);
      }
    }
    if (it == o.iterations) break;
    adamT.zeroGrad();
    adamZ.zeroGrad();
    tape.backward(nn::sum(e));  // rows are independent: each row's gradient is its own energy's
    adamT.step();
    adamZ.step();
  }
  for (int b = 0; b < B; ++b) {
    float* x = res.bodies.ptr() + size_t(b) * kBodyVec;
    std::copy_n(bestT.ptr() + size_t(b) * 3, 3, x);
    std::copy_n(R.ptr() + size_t(b) * 6, 6, x + 3);
    std::copy_n(bestZ.ptr() + size_t(b) * kPoseLatent, kPoseLatent, x + 9);
    res.energyAfter[size_t(b)] = best[size_t(b)];
  }
  return res;
}

}  // namespace lm
