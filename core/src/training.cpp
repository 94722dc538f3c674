// Losses, inference helpers, reconstruction metrics and data-parallel steps of the learned
// stages. Contract in training.h.
#include "longmotion/training.h"

#include <cmath>
#include <thread>

#include "longmotion/nn/ops.h"
#include "longmotion/rotations.h"

namespace lm {

using nn::Var;

std::shared_ptr<BodyOpContext> segmentJointContext(const BodyModel& model) {
  return std::make_shared<BodyOpContext>(model, BodyOpConfig{{0}, true});  // one vertex: the op needs a subset
}

nn::Var segmentJointError(nn::Tape& t, Var bodies, const SegmentBatch& b, const PosePrior& prior,
                          const std::shared_ptr<BodyOpContext>& ctx) {
  const int B = b.size(), T = kSegT, N = B * T;
  nn::Tensor beta(nn::Shape{N, kBetas});
  for (int i = 0; i < B; ++i)
    for (int k = 0; k < T; ++k) std::copy_n(b.beta.ptr() + size_t(i) * kBetas, kBetas, beta.ptr() + size_t(i * T + k) * kBetas);
  auto joints = [&](Var v) {
    return nn::slice(poseBodyVectors(t, nn::reshape(v, nn::Shape{N, kBodyVec}), prior, ctx, t.constant(beta)).joints, 1, 0, 22);
  };
  Var d = joints(bodies) - joints(t.constant(b.target));
  // √(|Δ|² + ε²): the Euclidean distance, differentiable at 0
  Var sq = nn::addScalar(nn::sum(nn::square(d), 2), 1e-8f);
  return nn::mean(nn::exp(nn::scale(nn::log(sq), 0.5f)));
}

nn::Var routeLoss(nn::Tape& t, const RouteNet& net, const SegmentBatch& b, const SegmentJointTerm* jt) {
  Var pred = net.forward(t, b);
  Var target = nn::slice(t.constant(b.target), 2, 0, kRouteDim);
  Var loss = nn::l1Loss(pred, target);
  if (jt && jt->weight > 0) {
    Var bodies = nn::concat({pred, nn::slice(t.constant(b.target), 2, kRouteDim, kPoseDimNet)}, 2);
    loss = loss + nn::scale(segmentJointError(t, bodies, b, *jt->prior, jt->ctx), jt->weight);
  }
  return loss;
}

nn::Var poseLoss(nn::Tape& t, const PoseNet& net, const SegmentBatch& b, const nn::Tensor& route, const SegmentJointTerm* jt) {
  Var r = t.constant(route);
  Var pred = net.forward(t, b, r);
  Var target = nn::slice(t.constant(b.target), 2, kRouteDim, kPoseDimNet);
  Var loss = nn::l1Loss(pred, target);
  if (jt && jt->weight > 0)
    loss = loss + nn::scale(segmentJointError(t, nn::concat({r, pred}, 2), b, *jt->prior, jt->ctx), jt->weight);
  return loss;
}

nn::Var baseLoss(nn::Tape& t, const BaseNet& net, const SegmentBatch& b) {
  return nn::l1Loss(net.forward(t, b), t.constant(b.target));
}

std::vector<int> cvaeVertexSubset(const BodyModel& model, int stride) {
  std::vector<char> on(size_t(model.numVertices()), 0);
  for (int v = 0; v < model.numVertices(); v += std::max(1, stride)) on[size_t(v)] = 1;
  for (const char* part : {"left_foot_sole", "right_foot_sole", "gluteus", "thighs"}) {
    auto it = model.contactParts.find(part);
    if (it == model.contactParts.end()) throw Error(std::string("body model has no contact part '") + part + "'");
    for (int v : it->second) on[size_t(v)] = 1;
  }
  std::vector<int> out;
  for (int v = 0; v < model.numVertices(); ++v)
    if (on[size_t(v)]) out.push_back(v);
  return out;
}

BodyOutput poseBodyVectors(nn::Tape& t, Var body, const PosePrior& prior, const std::shared_ptr<BodyOpContext>& ctx,
                           Var beta) {
  Var tr = nn::slice(body, 1, 0, 3), r6 = nn::slice(body, 1, 3, 6);
  Var pose6 = prior.decode(t, nn::slice(body, 1, 9, kPoseLatent));
  Var hands = nn::slice(body, 1, 9 + kPoseLatent, 2 * kHandPca);
  return bodyPoints(t, ctx, tr, r6, pose6, hands, beta);
}

namespace {
// Masks selecting, per batch row, the subset entries that are contact vertices.
nn::Tensor contactMask(const BodyModel& model, const BodyOpContext& ctx, const SubgoalBatch& b) {
  const auto& sub = ctx.subset();
  std::vector<char> foot(size_t(model.numVertices()), 0), seat(size_t(model.numVertices()), 0);
  for (const char* p : {"left_foot_sole", "right_foot_sole"})
    for (int v : model.contactParts.at(p)) foot[size_t(v)] = 1;
  for (const char* p : {"gluteus", "thighs"})
    for (int v : model.contactParts.at(p)) seat[size_t(v)] = 1;
  const int B = b.size(), V = int(sub.size());
  nn::Tensor m = nn::Tensor::zeros(nn::Shape{B, V});
  for (int i = 0; i < B; ++i) {
    const bool seated = b.state[size_t(i)] == BodyState::Seated;
    const bool standing = b.state[size_t(i)] == BodyState::Standing;
    for (int k = 0; k < V; ++k) {
      const int v = sub[size_t(k)];
      // seated: gluteus / thighs on the seat; standing: soles on the ground; floor / lying: none
      // (their contacts are too varied for one rule)
      if ((standing && foot[size_t(v)]) || (seated && seat[size_t(v)])) m.ptr()[size_t(i) * V + k] = 1.f;
    }
  }
  return m;
}
}  // namespace

CvaeLossParts cvaeLoss(nn::Tape& t, const SubgoalCVAE& net, const SubgoalBatch& b, const PosePrior& prior,
                       const std::shared_ptr<BodyOpContext>& body, const CvaeLossWeights& w, nn::Rng& rng) {
  CvaeLossParts p;
  const int B = b.size();
  Var x = t.constant(b.body);
  Var cond = net.condition(t, b);
  Var mu, logvar;
  net.encode(t, x, cond, mu, logvar);
  Var z = nn::reparameterize(mu, logvar, rng);
  Var y = net.decode(t, z, cond);
  p.kl = nn::mean(nn::klDiagGaussian(mu, logvar));
  // L1 summed over each block's dimensions (mean over the batch), so it weighs against the KL,
  // which is summed over the 32 latent dimensions; with per-element means the KL won and the
  // posterior collapsed (μ ≈ 0, the decoder ignored its condition).
  auto l1 = [&](int off, int len) { return nn::scale(nn::l1Loss(nn::slice(y, 1, off, len), nn::slice(x, 1, off, len)), float(len)); };
  p.rec = l1(9, kPoseLatent) + nn::scale(l1(0, 3), 0.5f) + l1(3, 6) + nn::scale(l1(9 + kPoseLatent, 2 * kHandPca), 0.1f);
  p.total = nn::scale(p.kl, w.kl) + nn::scale(p.rec, w.rec);
  if (w.penetration > 0 || w.contact > 0) {
    BodyOutput out = poseBodyVectors(t, y, prior, body, t.constant(b.beta));
    Var sdf = boxSdfOp(t, out.vertices, b.boxes);                             // [B, V']
    p.penetration = nn::scale(nn::sum(nn::relu(nn::scale(sdf, -1.f))), 1.f / float(B));
    Var d = nn::relu(sdf);
    Var d2 = nn::square(d);
    Var rho = nn::mul(d2, nn::exp(nn::scale(nn::log(nn::addScalar(d2, 0.05f * 0.05f)), -1.f)));  // d² / (d² + σ²)
    // per body: mean ρ over its active contact vertices (rows without any contribute 0)
    nn::Tensor mask = contactMask(body->model(), *body, b);
    for (int i = 0; i < B; ++i) {
      const float n = mask.data.row(i).sum();
      if (n > 0) mask.data.row(i) /= n;
    }
    p.contact = nn::scale(nn::sum(nn::mul(rho, t.constant(mask))), 1.f / float(B));
    p.total = p.total + nn::scale(p.penetration, w.penetration) + nn::scale(p.contact, w.contact);
  }
  return p;
}

namespace {
// Rows [begin, end) of x (first axis) into y; an empty or unset (rank 0) x gives an unset y.
void tensorRows(const nn::Tensor& x, int begin, int end, nn::Tensor& y) {
  if (x.shape.rank == 0 || x.numel() == 0) {
    y = nn::Tensor();
    return;
  }
  nn::Shape s = x.shape;
  const std::size_t per = std::size_t(x.numel()) / std::size_t(s[0]);
  s.d[0] = end - begin;
  y.resize(s);
  std::copy_n(x.ptr() + per * std::size_t(begin), per * std::size_t(end - begin), y.ptr());
}

// Rows [begin, end) of every per-segment tensor of b (index and pairing too).
void segmentRows(const SegmentBatch& b, int begin, int end, SegmentBatch& out) {
  auto rows = [&](const nn::Tensor& x, nn::Tensor& y) { tensorRows(x, begin, end, y); };
  rows(b.start, out.start);
  rows(b.end, out.end);
  rows(b.target, out.target);
  rows(b.interp, out.interp);
  rows(b.points, out.points);
  rows(b.beta, out.beta);
  rows(b.probes, out.probes);
  out.boxes.clear();
  if (!b.boxes.empty()) out.boxes.assign(b.boxes.begin() + begin, b.boxes.begin() + end);
  out.index.assign(b.index.begin() + begin, b.index.begin() + end);
  out.pairing.assign(b.pairing.begin() + begin, b.pairing.begin() + end);
}

// Inference in chunks of a few segments: each row's result does not depend on the others, and a
// long request's 30 segments at once (15 k scene points per PointNet layer) ran 4× below the
// GFLOP/s of a 3-segment batch — the activations no longer fit the caches.
constexpr int kInferenceChunk = 4;

template <class F> nn::Tensor chunked(const SegmentBatch& b, const F& run) {
  const int B = b.size();
  if (B <= kInferenceChunk) return run(b);
  nn::Tensor out;
  SegmentBatch part;
  for (int c = 0; c < B; c += kInferenceChunk) {
    segmentRows(b, c, std::min(B, c + kInferenceChunk), part);
    const nn::Tensor y = run(part);
    if (c == 0) {
      nn::Shape s = y.shape;
      s.d[0] = B;
      out.resize(s);
    }
    const std::size_t per = std::size_t(y.numel()) / std::size_t(y.shape[0]);
    std::copy_n(y.ptr(), std::size_t(y.numel()), out.ptr() + per * std::size_t(c));
  }
  return out;
}
}  // namespace

nn::Tensor predictSegments(const RouteNet& route, const PoseNet& pose, const SegmentBatch& b) {
  return chunked(b, [&](const SegmentBatch& x) {
    nn::Tape t;
    Var r = route.forward(t, x);
    Var p = pose.forward(t, x, r);
    return nn::concat({r, p}, 2).value();
  });
}

nn::Tensor predictSegments(const std::vector<const RouteNet*>& routes, const std::vector<const PoseNet*>& poses,
                           const SegmentBatch& b) {
  if (routes.empty() || routes.size() != poses.size())
    throw Error("predictSegments: need as many PoseNets as RouteNets (got " + std::to_string(routes.size()) + " and " +
                std::to_string(poses.size()) + ")");
  nn::Tensor mean = predictSegments(*routes[0], *poses[0], b);
  if (routes.size() == 1) return mean;
  for (size_t k = 1; k < routes.size(); ++k) mean.data += predictSegments(*routes[k], *poses[k], b).data;
  mean.data *= 1.f / float(routes.size());
  return mean;
}

nn::Tensor predictSegmentsBase(const BaseNet& base, const SegmentBatch& b) {
  return chunked(b, [&](const SegmentBatch& x) {
    nn::Tape t;
    return base.forward(t, x).value();
  });
}

nn::Tensor sampleSubgoals(const SubgoalCVAE& net, const SubgoalBatch& b, nn::Rng* rng) {
  nn::Tape t;
  Var cond = net.condition(t, b);
  nn::Tensor z = nn::Tensor::zeros(nn::Shape{b.size(), kPoseLatent});
  if (rng) rng->fillNormal(z);
  return net.decode(t, t.constant(z), cond).value();
}

nn::Tensor sampleSubgoalsTiled(const SubgoalCVAE& net, const SubgoalBatch& b, int K, nn::Rng& rng) {
  nn::Tape t;
  // The condition (PointNet over each sub-goal's crop) a few sub-goals at a time, as segment
  // inference: a 60 s request's 31 crops at once no longer fit the caches. Rows are independent.
  nn::Tensor c;
  if (b.size() == 0) {
    c = net.condition(t, b).value();
  } else {
    const int B = b.size();
    SubgoalBatch part;
    for (int i0 = 0; i0 < B; i0 += kInferenceChunk) {
      const int i1 = std::min(B, i0 + kInferenceChunk);
      tensorRows(b.body, i0, i1, part.body);
      tensorRows(b.beta, i0, i1, part.beta);
      tensorRows(b.points, i0, i1, part.points);
      tensorRows(b.cond, i0, i1, part.cond);
      part.index.assign(b.index.begin() + i0, b.index.begin() + i1);
      nn::Tape tc;
      const nn::Tensor ci = net.condition(tc, part).value();
      if (i0 == 0) c.resize(nn::Shape{B, ci.shape[1]});
      c.data.middleRows(i0, i1 - i0) = ci.data;
    }
  }
  const int B = b.size(), C = c.shape[1];
  nn::Tensor tiled(nn::Shape{B * K, C});
  for (int i = 0; i < B; ++i)
    for (int k = 0; k < K; ++k) tiled.data.row(i * K + k) = c.data.row(i);
  nn::Tensor z(nn::Shape{B * K, kPoseLatent});
  rng.fillNormal(z);
  return net.decode(t, t.constant(z), t.constant(tiled)).value();
}

void accumulateRecon(const BodyModel& model, const PosePrior& prior, const SegmentBatch& b, const nn::Tensor& pred,
                     ReconMetrics& m, int vertexStride) {
  const int B = b.size(), T = kSegT;
  if (pred.shape != b.target.shape) throw Error("recon: prediction shape " + pred.shape.str() + " != " + b.target.shape.str());
  BodyWorkspace ws = makeWorkspace(model);
  const int V = model.numVertices();
  auto pose = [&](const float* v, const float* beta, Points& joints, Points& verts) {
    bodyForward(model, bodyParamsOf(v, prior, Eigen::Map<const Eigen::Matrix<float, kBetas, 1>>(beta)), ws, ForwardOptions{true});
    joints = ws.joints.topRows(22);
    verts.resize((V + vertexStride - 1) / vertexStride, 3);
    for (int i = 0, k = 0; i < V; i += vertexStride, ++k) verts.row(k) = ws.vertices.row(i);
  };
  Points jp, vp, jt, vt, vpPrev, vtPrev;
  for (int i = 0; i < B; ++i) {
    double et = 0, er = 0, ep = 0, ej = 0, ev = 0, e2 = 0, ein = 0, edeep = 0;
    for (int k = 0; k < T; ++k) {
      const float* a = pred.ptr() + (size_t(i) * T + k) * kBodyVec;
      const float* g = b.target.ptr() + (size_t(i) * T + k) * kBodyVec;
      for (int c = 0; c < 3; ++c) et += std::abs(a[c] - g[c]) / 3;
      // compare rotations as clean 6D (Gram-Schmidt), the form the body uses
      float ca[6], cg[6];
      matrixToRot6d<float>(rot6dToMatrix<float>(a + 3), ca);
      matrixToRot6d<float>(rot6dToMatrix<float>(g + 3), cg);
      for (int c = 0; c < 6; ++c) er += std::abs(ca[c] - cg[c]) / 6;
      for (int c = 0; c < kPoseLatent; ++c) ep += std::abs(a[9 + c] - g[9 + c]) / kPoseLatent;
      vpPrev = vp, vtPrev = vt;
      pose(a, b.beta.ptr() + size_t(i) * kBetas, jp, vp);
      pose(g, b.beta.ptr() + size_t(i) * kBetas, jt, vt);
      ej += (jp - jt).rowwise().norm().mean();
      ev += (vp - vt).rowwise().norm().mean();
      if (size_t(i) < b.boxes.size() && !b.boxes[size_t(i)].empty()) {
        int inside = 0;
        float deepest = 0;
        for (int q = 0; q < vp.rows(); ++q) {
          const float sd = recipeSceneSdf(b.boxes[size_t(i)], vp.row(q).transpose());
          inside += sd < 0, deepest = std::max(deepest, -sd);
        }
        ein += double(inside) / double(vp.rows()), edeep += deepest;
      }
      if (k > 0) e2 += ((vp - vpPrev) - (vt - vtPrev)).rowwise().norm().mean();
    }
    m.l1t += et / T, m.l1r += er / T, m.l1p += ep / T;
    m.mpjpeMm += ej / T, m.mpvpeMm += ev / T, m.v2vMm += e2 / (T - 1);
    m.insidePct += ein / T, m.deepestMm += edeep / T;
    m.segments++;
  }
}

void finishRecon(ReconMetrics& m) {
  if (m.segments == 0) return;
  const double n = m.segments;
  m.l1t *= 100 / n, m.l1r *= 100 / n, m.l1p *= 100 / n;
  m.mpjpeMm *= 1000 / n, m.mpvpeMm *= 1000 / n, m.v2vMm *= 1000 / n;
  m.insidePct *= 100 / n, m.deepestMm *= 1000 / n;
}

double parallelStep(const std::vector<nn::ParamStore*>& replicas, int batch,
                    const std::function<double(int, int, int)>& fn) {
  const int R = std::max(1, std::min(int(replicas.size()), batch));
  const auto& master = replicas[0]->all();
  for (int r = 1; r < R; ++r) {
    const auto& ps = replicas[size_t(r)]->all();
    for (size_t i = 0; i < master.size(); ++i) ps[i]->value.data = master[i]->value.data;
  }
  std::vector<double> loss(static_cast<size_t>(R), 0.0);
  std::vector<int> first(static_cast<size_t>(R)), count(static_cast<size_t>(R));
  for (int r = 0; r < R; ++r) {
    first[size_t(r)] = batch * r / R;
    count[size_t(r)] = batch * (r + 1) / R - first[size_t(r)];
  }
  for (int r = 0; r < R; ++r) replicas[size_t(r)]->zeroGrad();
  std::vector<std::thread> th;
  std::vector<std::string> errors(static_cast<size_t>(R));
  for (int r = 1; r < R; ++r)
    th.emplace_back([&, r] {
      try { loss[size_t(r)] = fn(r, first[size_t(r)], count[size_t(r)]); }
      catch (const std::exception& e) { errors[size_t(r)] = e.what(); }
    });
  loss[0] = fn(0, first[0], count[0]);
  for (auto& x : th) x.join();
  for (const auto& e : errors)
    if (!e.empty()) throw Error(e);
  double total = 0;
  for (int r = 0; r < R; ++r) total += loss[size_t(r)] * count[size_t(r)] / double(batch);
  // each part's gradient is of its own mean: weight by its share
  for (size_t i = 0; i < master.size(); ++i) {
    if (master[i]->grad.shape != master[i]->value.shape) master[i]->grad = nn::Tensor::zeros(master[i]->value.shape);
    master[i]->grad.data *= float(count[0]) / float(batch);
    for (int r = 1; r < R; ++r) {
      const auto* p = replicas[size_t(r)]->all()[i];
      if (p->grad.shape == p->value.shape) master[i]->grad.data += p->grad.data * (float(count[size_t(r)]) / float(batch));
    }
  }
  return total;
}

}  // namespace lm
