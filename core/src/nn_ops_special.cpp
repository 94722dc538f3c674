// longmotion nn — point-set ops (max-pool, instance norm), 6D rotations, VAE ops.
#include <cmath>

#include "longmotion/rotations.h"
#include "nn_internal.h"

namespace lm::nn {

namespace {
// exp with the same bits natively and in wasm (portable_math.h)
float portableExp(float v) { return pm::exp(v); }
}  // namespace

using namespace detail;

Var maxOverPoints(Var x) {
  Tape& t = tapeOf("maxOverPoints", {x});
  const Tensor& X = t.val(x.id);
  if (X.shape.rank != 3 || X.shape.d[1] < 1)
    throw Error("maxOverPoints: need x [B, N, F] with N >= 1, got " + X.shape.str());
  int B = X.shape.d[0], N = X.shape.d[1], F = X.shape.d[2];
  int id = t.newNode(kMaxPoints, Shape{B, F}, t.needsGrad(x.id));
  Node& n = t.node(id);
  n.inputs = {x.id};
  n.iaux.resize(size_t(B) * F);
  for (int b = 0; b < B; ++b) {
    float* y = n.value.data.row(b).data();
    int* arg = n.iaux.data() + size_t(b) * F;
    const float* p0 = X.ptr() + size_t(b) * N * F;
    for (int f = 0; f < F; ++f) { y[f] = p0[f]; arg[f] = 0; }
    for (int i = 1; i < N; ++i) {
      const float* p = p0 + size_t(i) * F;
      for (int f = 0; f < F; ++f)
        if (p[f] > y[f]) { y[f] = p[f]; arg[f] = i; }
    }
  }
  return Var{&t, id};
}

Var instanceNorm(Var x, float eps) {
  Tape& t = tapeOf("instanceNorm", {x});
  const Tensor& X = t.val(x.id);
  if (X.shape.rank != 3 || X.shape.d[1] < 1)
    throw Error("instanceNorm: need x [B, N, F] with N >= 1, got " + X.shape.str());
  if (!(eps > 0.f)) throw Error("instanceNorm: eps must be > 0");
  int B = X.shape.d[0], N = X.shape.d[1], F = X.shape.d[2];
  int id = t.newNode(kInstanceNorm, X.shape, t.needsGrad(x.id));
  Node& n = t.node(id);
  n.inputs = {x.id};
  n.aux.resize(B, F);  // 1 / sqrt(var + eps)
  Eigen::RowVectorXf mu(F), var(F);
  for (int b = 0; b < B; ++b) {
    auto xb = X.data.middleRows(Eigen::Index(b) * N, N);
    auto yb = n.value.data.middleRows(Eigen::Index(b) * N, N);
    mu = xb.colwise().sum() / float(N);
    yb = xb.rowwise() - mu;
    var = yb.colwise().squaredNorm() / float(N);
    Eigen::RowVectorXf inv = (var.array() + eps).rsqrt().matrix();
    n.aux.row(b) = inv;
    yb.array().rowwise() *= inv.array();
  }
  return Var{&t, id};
}

Var rot6dToMatrix(Var x) {
  Tape& t = tapeOf("rot6dToMatrix", {x});
  const Tensor& X = t.val(x.id);
  if (X.shape.rank < 1 || X.shape.cols() != 6 || X.shape.rank > kMaxRank - 1)
    throw Error("rot6dToMatrix: need x [..., 6], got " + X.shape.str());
  Shape os;
  for (int i = 0; i + 1 < X.shape.rank; ++i) os.d[os.rank++] = X.shape.d[i];
  os.d[os.rank++] = 3;
  os.d[os.rank++] = 3;
  int id = t.newNode(kRot6d, os, t.needsGrad(x.id));
  Node& n = t.node(id);
  n.inputs = {x.id};
  int64_t R = X.numel() / 6;
  const float* px = X.ptr();
  float* py = n.value.ptr();
  for (int64_t r = 0; r < R; ++r) {
    M3<float> M = lm::rot6dToMatrix<float>(px + 6 * r);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) py[9 * r + 3 * i + j] = M(i, j);
  }
  return Var{&t, id};
}

Var klDiagGaussian(Var mu, Var logvar) {
  Tape& t = tapeOf("klDiagGaussian", {mu, logvar});
  t.check(logvar, "klDiagGaussian");
  const Tensor &M = t.val(mu.id), &L = t.val(logvar.id);
  if (M.shape != L.shape || M.shape.rank < 1)
    throw Error("klDiagGaussian: mu " + M.shape.str() + " and logvar " + L.shape.str() + " must have the same shape [..., D]");
  Shape os;
  for (int i = 0; i + 1 < M.shape.rank; ++i) os.d[os.rank++] = M.shape.d[i];
  int id = t.newNode(kKl, os, t.needsGrad(mu.id) || t.needsGrad(logvar.id));
  Node& n = t.node(id);
  n.inputs = {mu.id, logvar.id};
  auto m = M.data.array();
  auto l = L.data.array();
  Eigen::Map<Eigen::VectorXf> y(n.value.ptr(), M.data.rows());
  y = (-0.5f * (1.f + l - m.square() - l.unaryExpr(&portableExp))).rowwise().sum().matrix();
  return Var{&t, id};
}

Var reparameterize(Var mu, Var logvar, Rng& rng) {
  Tape& t = tapeOf("reparameterize", {mu, logvar});
  t.check(logvar, "reparameterize");
  const Tensor &M = t.val(mu.id), &L = t.val(logvar.id);
  if (M.shape != L.shape)
    throw Error("reparameterize: mu " + M.shape.str() + " and logvar " + L.shape.str() + " must have the same shape");
  int id = t.newNode(kReparam, M.shape, t.needsGrad(mu.id) || t.needsGrad(logvar.id));
  Node& n = t.node(id);
  n.inputs = {mu.id, logvar.id};
  n.aux.resize(M.data.rows(), M.data.cols());
  float* e = n.aux.data();
  for (int64_t i = 0, k = M.numel(); i < k; ++i) e[i] = rng.normal();
  n.value.data.array() = M.data.array() + (0.5f * L.data.array()).unaryExpr(&portableExp) * n.aux.array();
  return Var{&t, id};
}

namespace detail {
bool backwardSpecial(Tape& t, int id) {
  Node& n = t.node(id);
  const Tensor& dY = n.grad;
  switch (n.op) {
    case kMaxPoints: {
      int x = n.inputs[0];
      if (!t.needsGrad(x)) return true;
      const Shape& s = t.val(x).shape;
      int B = s.d[0], N = s.d[1], F = s.d[2];
      float* dx = t.gradAcc(x).ptr();
      for (int b = 0; b < B; ++b)
        for (int f = 0; f < F; ++f)
          dx[(size_t(b) * N + n.iaux[size_t(b) * F + f]) * F + f] += dY.data(b, f);
      return true;
    }
    case kInstanceNorm: {
      int x = n.inputs[0];
      if (!t.needsGrad(x)) return true;
      const Shape& s = t.val(x).shape;
      int B = s.d[0], N = s.d[1];
      bool as;
      Mat& dX = t.gradOut(x, as).data;
      for (int b = 0; b < B; ++b) {
        auto yb = n.value.data.middleRows(Eigen::Index(b) * N, N);  // x̂
        auto gb = dY.data.middleRows(Eigen::Index(b) * N, N);
        Eigen::RowVectorXf mg = gb.colwise().sum() / float(N);
        Eigen::RowVectorXf mgy = (gb.array() * yb.array()).colwise().sum().matrix() / float(N);
        auto dxb = dX.middleRows(Eigen::Index(b) * N, N);
        auto e = ((gb.rowwise() - mg).array() - yb.array().rowwise() * mgy.array()).rowwise() * n.aux.row(b).array();
        if (as) dxb.array() = e;
        else dxb.array() += e;
      }
      return true;
    }
    case kRot6d: {
      int x = n.inputs[0];
      if (!t.needsGrad(x)) return true;
      const Tensor& X = t.val(x);
      float* dx = t.gradAcc(x).ptr();
      const float* pd = dY.ptr();
      for (int64_t r = 0, R = X.numel() / 6; r < R; ++r) {
        M3<float> dR;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) dR(i, j) = pd[9 * r + 3 * i + j];
        lm::rot6dToMatrixBackward<float>(X.ptr() + 6 * r, dR, dx + 6 * r);
      }
      return true;
    }
    case kKl: {
      int m = n.inputs[0], l = n.inputs[1];
      Eigen::Map<const Eigen::VectorXf> dy(dY.ptr(), t.val(m).data.rows());
      if (t.needsGrad(m)) t.gradAcc(m).data.array() += t.val(m).data.array().colwise() * dy.array();
      if (t.needsGrad(l))
        t.gradAcc(l).data.array() += (0.5f * (t.val(l).data.array().unaryExpr(&portableExp) - 1.f)).colwise() * dy.array();
      return true;
    }
    case kReparam: {
      int m = n.inputs[0], l = n.inputs[1];
      if (t.needsGrad(m)) t.gradAcc(m).data += dY.data;
      if (t.needsGrad(l))
        t.gradAcc(l).data.array() += dY.data.array() * 0.5f * (0.5f * t.val(l).data.array()).unaryExpr(&portableExp) * n.aux.array();
      return true;
    }
    default: return false;
  }
}
}  // namespace detail

}  // namespace lm::nn
