// longmotion nn — basic ops: matmul/linear, broadcasting elementwise, unary, shape, reductions.
#include <cmath>
#include <cstring>

#include "nn_internal.h"

namespace lm::nn {

using namespace detail;

namespace {

using Arr = Eigen::Map<Eigen::ArrayXf>;
using CArr = Eigen::Map<const Eigen::ArrayXf>;

Arr flat(Tensor& t) { return Arr(t.ptr(), Eigen::Index(t.numel())); }
CArr flat(const Tensor& t) { return CArr(t.ptr(), Eigen::Index(t.numel())); }

// ---------------------------------------------------------------- broadcasting
struct Bcast {
  int R = 0;
  int od[kMaxRank];
  int64_t sa[kMaxRank], sb[kMaxRank];
};

bool broadcastShape(const Shape& a, const Shape& b, Shape& out, Bcast& bc) {
  int R = std::max(a.rank, b.rank);
  bc.R = R;
  out = Shape{};
  out.rank = R;
  int64_t stA = 1, stB = 1;
  for (int i = R - 1; i >= 0; --i) {
    int ia = i - (R - a.rank), ib = i - (R - b.rank);
    int da = ia >= 0 ? a.d[ia] : 1, db = ib >= 0 ? b.d[ib] : 1;
    if (da != db && da != 1 && db != 1) return false;
    int o = std::max(da, db);
    if (da == 0 || db == 0) o = 0;
    out.d[i] = o;
    bc.od[i] = o;
    bc.sa[i] = (da == 1 && o != 1) ? 0 : stA;
    bc.sb[i] = (db == 1 && o != 1) ? 0 : stB;
    stA *= da;
    stB *= db;
  }
  return true;
}

// Calls f(o, ia, ib) for every output element in row-major order.
template <class F> void bcastLoop(const Bcast& bc, F&& f) {
  if (bc.R == 0) { f(0, 0, 0); return; }
  int R = bc.R;
  int inner = bc.od[R - 1];
  int64_t total = 1;
  for (int i = 0; i < R; ++i) total *= bc.od[i];
  if (total == 0) return;
  int64_t outer = total / inner;
  int idx[kMaxRank] = {0};
  const int64_t sai = bc.sa[R - 1], sbi = bc.sb[R - 1];
  for (int64_t o = 0; o < outer; ++o) {
    int64_t ia = 0, ib = 0;
    for (int i = 0; i < R - 1; ++i) { ia += idx[i] * bc.sa[i]; ib += idx[i] * bc.sb[i]; }
    int64_t base = o * inner;
    for (int j = 0; j < inner; ++j) f(base + j, ia + j * sai, ib + j * sbi);
    for (int i = R - 2; i >= 0; --i) {
      if (++idx[i] < bc.od[i]) break;
      idx[i] = 0;
    }
  }
}

Var binary(int op, const char* name, Var a, Var b) {
  Tape& t = tapeOf(name, {a, b});
  t.check(b, name);
  const Tensor &A = t.val(a.id), &B = t.val(b.id);
  Shape os;
  Bcast bc;
  if (!broadcastShape(A.shape, B.shape, os, bc))
    throw Error(std::string(name) + ": shapes " + A.shape.str() + " and " + B.shape.str() + " do not broadcast");
  int id = t.newNode(op, os, t.needsGrad(a.id) || t.needsGrad(b.id));
  Node& n = t.node(id);
  n.inputs = {a.id, b.id};
  Tensor& Y = n.value;
  bool same = A.shape == B.shape;
  n.i[0] = same ? 1 : 0;
  if (same) {
    auto y = flat(Y);
    if (op == kAdd) y = flat(A) + flat(B);
    else if (op == kSub) y = flat(A) - flat(B);
    else y = flat(A) * flat(B);
  } else {
    const float *pa = A.ptr(), *pb = B.ptr();
    float* py = Y.ptr();
    if (op == kAdd) bcastLoop(bc, [&](int64_t o, int64_t ia, int64_t ib) { py[o] = pa[ia] + pb[ib]; });
    else if (op == kSub) bcastLoop(bc, [&](int64_t o, int64_t ia, int64_t ib) { py[o] = pa[ia] - pb[ib]; });
    else bcastLoop(bc, [&](int64_t o, int64_t ia, int64_t ib) { py[o] = pa[ia] * pb[ib]; });
  }
  return Var{&t, id};
}

void backwardBinary(Tape& t, Node& n) {
  int a = n.inputs[0], b = n.inputs[1];
  const Tensor &A = t.val(a), &B = t.val(b), &dY = n.grad;
  bool ga = t.needsGrad(a), gb = t.needsGrad(b);
  if (n.i[0]) {  // same shape
    bool as;
    if (ga) {
      auto da = flat(t.gradOut(a, as));
      if (n.op == kMul) { if (as) da = flat(dY) * flat(B); else da += flat(dY) * flat(B); }
      else { if (as) da = flat(dY); else da += flat(dY); }
    }
    if (gb) {
      auto db = flat(t.gradOut(b, as));
      if (n.op == kMul) { if (as) db = flat(dY) * flat(A); else db += flat(dY) * flat(A); }
      else if (n.op == kSub) { if (as) db = -flat(dY); else db -= flat(dY); }
      else { if (as) db = flat(dY); else db += flat(dY); }
    }
    return;
  }
  Shape os;
  Bcast bc;
  broadcastShape(A.shape, B.shape, os, bc);
  const float *pa = A.ptr(), *pb = B.ptr(), *pd = dY.ptr();
  if (ga) {
    float* da = t.gradAcc(a).ptr();
    if (n.op == kMul) bcastLoop(bc, [&](int64_t o, int64_t ia, int64_t ib) { da[ia] += pd[o] * pb[ib]; });
    else bcastLoop(bc, [&](int64_t o, int64_t ia, int64_t) { da[ia] += pd[o]; });
  }
  if (gb) {
    float* db = t.gradAcc(b).ptr();
    if (n.op == kMul) bcastLoop(bc, [&](int64_t o, int64_t ia, int64_t ib) { db[ib] += pd[o] * pa[ia]; });
    else if (n.op == kSub) bcastLoop(bc, [&](int64_t o, int64_t, int64_t ib) { db[ib] -= pd[o]; });
    else bcastLoop(bc, [&](int64_t o, int64_t, int64_t ib) { db[ib] += pd[o]; });
  }
}

// ---------------------------------------------------------------- unary
// out (+)= (x > 0 ? v : q·v), exact. Written with integer masks so that GCC and clang vectorize
// it: Eigen's select() and every `x > 0 ? a : b` form compiled to a scalar loop with a branch,
// mispredicted on random signs (~20× slower on 8M elements). x may equal v (both only read);
// out is a distinct buffer. x > 0 is tested on the bit pattern (positive non-zero; NaN with the
// sign bit clear counts as positive).
__attribute__((noinline)) void leakyMul(const float* __restrict x, const float* __restrict v, float* __restrict out,
                                        int64_t n, float q, bool accumulate) {
  for (int64_t k = 0; k < n; ++k) {
    int32_t xi;
    std::memcpy(&xi, x + k, 4);
    const uint32_t mask = uint32_t(-int32_t(xi > 0));
    const float vq = v[k] * q;
    uint32_t a, b;
    std::memcpy(&a, v + k, 4);
    std::memcpy(&b, &vq, 4);
    const uint32_t r = (a & mask) | (b & ~mask);
    float f;
    std::memcpy(&f, &r, 4);
    if (accumulate) out[k] += f;
    else out[k] = f;
  }
}

Var unary(int op, const char* name, Var a, float p = 0.f) {
  Tape& t = tapeOf(name, {a});
  const Tensor& X = t.val(a.id);
  int id = t.newNode(op, X.shape, t.needsGrad(a.id));
  Node& n = t.node(id);
  n.inputs = {a.id};
  n.f[0] = p;
  auto x = flat(X);
  auto y = flat(n.value);
  switch (op) {
    case kScale: y = x * p; break;
    case kAddScalar: y = x + p; break;
    case kRelu: y = x.max(0.f); break;
    case kLeakyRelu: leakyMul(X.ptr(), X.ptr(), n.value.ptr(), X.numel(), p, false); break;
    case kTanh: y = x.unaryExpr([](float v) { return pm::tanh(v); }); break;
    case kSigmoid: y = x.unaryExpr([](float v) { return pm::sigmoid(v); }); break;
    case kExp: y = x.unaryExpr([](float v) { return pm::exp(v); }); break;
    case kLog: y = x.unaryExpr([](float v) { return pm::log(v); }); break;
    case kSquare: y = x.square(); break;
    case kAbs: y = x.abs(); break;
    default: throw Error("unary: internal: bad op");
  }
  return Var{&t, id};
}

void backwardUnary(Tape& t, Node& n) {
  int a = n.inputs[0];
  if (!t.needsGrad(a)) return;
  auto x = flat(t.val(a));
  auto y = flat(n.value);
  auto dy = flat(n.grad);
  bool as;
  auto dx = flat(t.gradOut(a, as));
  float p = n.f[0];
  auto put = [&](const auto& e) {
    if (as) dx = e;
    else dx += e;
  };
  switch (n.op) {
    case kScale: put(dy * p); break;
    case kAddScalar: put(dy); break;
    case kRelu:
    case kLeakyRelu: {
      const float q = n.op == kRelu ? 0.f : p;
      leakyMul(x.data(), dy.data(), dx.data(), x.size(), q, !as);
      break;
    }
    case kTanh: put(dy * (1.f - y.square())); break;
    case kSigmoid: put(dy * y * (1.f - y)); break;
    case kExp: put(dy * y); break;
    case kLog: put(dy / x); break;
    case kSquare: put(2.f * dy * x); break;
    case kAbs: put(dy * x.sign()); break;
    default: break;
  }
}

// outer × (dim·inner) block view of an axis
void axisSplit(const Shape& s, int axis, int64_t& outer, int64_t& inner) {
  outer = 1;
  inner = 1;
  for (int i = 0; i < axis; ++i) outer *= s.d[i];
  for (int i = axis + 1; i < s.rank; ++i) inner *= s.d[i];
}

}  // namespace

// ---------------------------------------------------------------- linear algebra
Var matmul(Var a, Var b) {
  Tape& t = tapeOf("matmul", {a, b});
  t.check(b, "matmul");
  const Tensor &A = t.val(a.id), &B = t.val(b.id);
  if (A.shape.rank < 1 || B.shape.rank != 2 || A.shape.cols() != B.shape.d[0])
    throw Error("matmul: need a [..., K] and b [K, N], got " + A.shape.str() + " and " + B.shape.str());
  Shape os = A.shape;
  os.d[os.rank - 1] = B.shape.d[1];
  int id = t.newNode(kMatMul, os, t.needsGrad(a.id) || t.needsGrad(b.id));
  Node& n = t.node(id);
  n.inputs = {a.id, b.id};
  const int M = int(A.data.rows()), K = int(A.data.cols()), N = int(B.data.cols());
  gemmNN(M, N, K, A.ptr(), K, B.ptr(), N, n.value.ptr(), N, false);  // fixed order: same bits native and wasm
  return Var{&t, id};
}

Var linear(Var x, Var W, Var bias) {
  Tape& t = tapeOf("linear", {x, W});
  t.check(W, "linear");
  if (bias.valid()) t.check(bias, "linear");
  const Tensor &X = t.val(x.id), &Wt = t.val(W.id);
  if (X.shape.rank < 1 || Wt.shape.rank != 2 || X.shape.cols() != Wt.shape.d[1])
    throw Error("linear: need x [..., in] and W [out, in], got " + X.shape.str() + " and " + Wt.shape.str());
  int out = Wt.shape.d[0];
  if (bias.valid() && t.val(bias.id).numel() != out)
    throw Error("linear: bias shape " + t.val(bias.id).shape.str() + " does not match " + std::to_string(out) + " outputs");
  Shape os = X.shape;
  os.d[os.rank - 1] = out;
  bool rg = t.needsGrad(x.id) || t.needsGrad(W.id) || (bias.valid() && t.needsGrad(bias.id));
  int id = t.newNode(kLinear, os, rg);
  Node& n = t.node(id);
  n.inputs = {x.id, W.id, bias.valid() ? bias.id : -1};
  const int M = int(X.data.rows()), in = int(X.data.cols());
  gemmNT(M, out, in, X.ptr(), in, Wt.ptr(), in, n.value.ptr(), out, false);  // fixed order: same bits native and wasm
  if (bias.valid()) {
    Eigen::Map<const Eigen::RowVectorXf> bv(t.val(bias.id).ptr(), out);
    n.value.data.rowwise() += bv;
  }
  return Var{&t, id};
}

// ---------------------------------------------------------------- elementwise
Var add(Var a, Var b) { return binary(kAdd, "add", a, b); }
Var sub(Var a, Var b) { return binary(kSub, "sub", a, b); }
Var mul(Var a, Var b) { return binary(kMul, "mul", a, b); }
Var scale(Var a, float s) { return unary(kScale, "scale", a, s); }
Var addScalar(Var a, float s) { return unary(kAddScalar, "addScalar", a, s); }
Var relu(Var a) { return unary(kRelu, "relu", a); }
Var leakyRelu(Var a, float slope) { return unary(kLeakyRelu, "leakyRelu", a, slope); }
Var tanh(Var a) { return unary(kTanh, "tanh", a); }
Var sigmoid(Var a) { return unary(kSigmoid, "sigmoid", a); }
Var exp(Var a) { return unary(kExp, "exp", a); }
Var log(Var a) { return unary(kLog, "log", a); }
Var square(Var a) { return unary(kSquare, "square", a); }
Var abs(Var a) { return unary(kAbs, "abs", a); }

// ---------------------------------------------------------------- shape
Var concat(const std::vector<Var>& xs, int axis) {
  if (xs.empty()) throw Error("concat: no inputs");
  Tape& t = tapeOf("concat", {xs[0]});
  for (const Var& v : xs) t.check(v, "concat");
  const Shape& s0 = t.val(xs[0].id).shape;
  int ax = s0.axis(axis, "concat");
  Shape os = s0;
  os.d[ax] = 0;
  bool rg = false;
  for (const Var& v : xs) {
    const Shape& s = t.val(v.id).shape;
    bool ok = s.rank == s0.rank;
    for (int i = 0; ok && i < s.rank; ++i) ok = (i == ax) || s.d[i] == s0.d[i];
    if (!ok) throw Error("concat: shape " + s.str() + " does not match " + s0.str() + " outside axis " + std::to_string(ax));
    os.d[ax] += s.d[ax];
    rg = rg || t.needsGrad(v.id);
  }
  int id = t.newNode(kConcat, os, rg);
  Node& n = t.node(id);
  n.i[0] = ax;
  for (const Var& v : xs) n.inputs.push_back(v.id);
  int64_t outer, inner;
  axisSplit(os, ax, outer, inner);
  int64_t rowOut = int64_t(os.d[ax]) * inner, off = 0;
  float* py = n.value.ptr();
  for (int j : n.inputs) {
    const Tensor& X = t.val(j);
    int64_t w = int64_t(X.shape.d[ax]) * inner;
    const float* px = X.ptr();
    for (int64_t o = 0; o < outer; ++o) std::copy(px + o * w, px + o * w + w, py + o * rowOut + off);
    off += w;
  }
  return Var{&t, id};
}

Var slice(Var x, int axis, int start, int length) {
  Tape& t = tapeOf("slice", {x});
  const Shape& s = t.val(x.id).shape;
  int ax = s.axis(axis, "slice");
  if (start < 0 || length < 0 || int64_t(start) + length > s.d[ax])
    throw Error("slice: range [" + std::to_string(start) + ", " + std::to_string(int64_t(start) + length) +
                ") out of bounds for axis " + std::to_string(ax) + " of shape " + s.str());
  Shape os = s;
  os.d[ax] = length;
  int id = t.newNode(kSlice, os, t.needsGrad(x.id));
  Node& n = t.node(id);
  n.inputs = {x.id};
  n.i[0] = ax;
  n.i[1] = start;
  int64_t outer, inner;
  axisSplit(s, ax, outer, inner);
  int64_t rowIn = int64_t(s.d[ax]) * inner, w = int64_t(length) * inner, off = int64_t(start) * inner;
  const float* px = t.val(x.id).ptr();
  float* py = n.value.ptr();
  for (int64_t o = 0; o < outer; ++o) std::copy(px + o * rowIn + off, px + o * rowIn + off + w, py + o * w);
  return Var{&t, id};
}

Var reshape(Var x, const Shape& s) {
  Tape& t = tapeOf("reshape", {x});
  const Tensor& X = t.val(x.id);
  if (X.numel() != s.numel())
    throw Error("reshape: cannot reshape " + X.shape.str() + " to " + s.str() + " (element counts differ)");
  int id = t.newNode(kReshape, s, t.needsGrad(x.id));
  Node& n = t.node(id);
  n.inputs = {x.id};
  flat(n.value) = flat(X);
  return Var{&t, id};
}

// ---------------------------------------------------------------- reductions
namespace {
Var sumAll(Var x, float scl, const char* name) {
  Tape& t = tapeOf(name, {x});
  const Tensor& X = t.val(x.id);
  int id = t.newNode(kSumAll, Shape{}, t.needsGrad(x.id));
  Node& n = t.node(id);
  n.inputs = {x.id};
  n.f[0] = scl;
  n.value.data(0, 0) = float(flat(X).cast<double>().sum() * double(scl));
  return Var{&t, id};
}
Var sumAxis(Var x, int axis, bool mean, const char* name) {
  Tape& t = tapeOf(name, {x});
  const Tensor& X = t.val(x.id);
  int ax = X.shape.axis(axis, name);
  Shape os;
  for (int i = 0; i < X.shape.rank; ++i)
    if (i != ax) os.d[os.rank++] = X.shape.d[i];
  int id = t.newNode(kSumAxis, os, t.needsGrad(x.id));
  Node& n = t.node(id);
  n.inputs = {x.id};
  n.i[0] = ax;
  int D = X.shape.d[ax];
  n.f[0] = mean ? (D > 0 ? 1.f / float(D) : 0.f) : 1.f;
  int64_t outer, inner;
  axisSplit(X.shape, ax, outer, inner);
  Eigen::Map<const Mat> xin(X.ptr(), Eigen::Index(outer * D), Eigen::Index(inner));
  Eigen::Map<Mat> y(n.value.ptr(), Eigen::Index(outer), Eigen::Index(inner));
  for (int64_t o = 0; o < outer; ++o) y.row(o) = xin.middleRows(o * D, D).colwise().sum() * n.f[0];
  return Var{&t, id};
}
}  // namespace

Var sum(Var x) { return sumAll(x, 1.f, "sum"); }
Var mean(Var x) {
  int64_t nEl = x.valid() ? x.value().numel() : 1;
  return sumAll(x, nEl > 0 ? 1.f / float(nEl) : 0.f, "mean");
}
Var sum(Var x, int axis) { return sumAxis(x, axis, false, "sum"); }
Var mean(Var x, int axis) { return sumAxis(x, axis, true, "mean"); }

Var l1Loss(Var a, Var b) { return mean(abs(sub(a, b))); }
Var mseLoss(Var a, Var b) { return mean(square(sub(a, b))); }

// ---------------------------------------------------------------- backward
namespace detail {
bool backwardBasic(Tape& t, int id) {
  Node& n = t.node(id);
  const Tensor& dY = n.grad;
  switch (n.op) {
    case kMatMul: {
      int a = n.inputs[0], b = n.inputs[1];
      bool as;
      if (t.needsGrad(a)) {
        Mat& G = t.gradOut(a, as).data;
        const Mat& Bm = t.val(b).data;
        gemmNT(int(dY.data.rows()), int(Bm.rows()), int(Bm.cols()), dY.data.data(), int(Bm.cols()), Bm.data(), int(Bm.cols()),
               G.data(), int(Bm.rows()), !as);
      }
      if (t.needsGrad(b)) {
        const Mat& Am = t.val(a).data;
        gemmTN(int(Am.cols()), int(dY.data.cols()), int(Am.rows()), Am.data(), int(Am.cols()), dY.data.data(), int(dY.data.cols()),
               t.gradAcc(b).data.data(), int(dY.data.cols()), true);
      }
      return true;
    }
    case kLinear: {
      int x = n.inputs[0], W = n.inputs[1], b = n.inputs[2];
      bool as;
      if (t.needsGrad(x)) {
        Mat& G = t.gradOut(x, as).data;
        const Mat& Wm = t.val(W).data;
        gemmNN(int(dY.data.rows()), int(Wm.cols()), int(Wm.rows()), dY.data.data(), int(Wm.rows()), Wm.data(), int(Wm.cols()),
               G.data(), int(Wm.cols()), !as);
      }
      if (t.needsGrad(W)) {
        const Mat& Xm = t.val(x).data;
        gemmTN(int(dY.data.cols()), int(Xm.cols()), int(Xm.rows()), dY.data.data(), int(dY.data.cols()), Xm.data(), int(Xm.cols()),
               t.gradAcc(W).data.data(), int(Xm.cols()), true);
      }
      if (b >= 0 && t.needsGrad(b)) {
        Eigen::Map<Eigen::RowVectorXf> db(t.gradAcc(b).ptr(), dY.data.cols());
        db += dY.data.colwise().sum();
      }
      return true;
    }
    case kAdd: case kSub: case kMul: backwardBinary(t, n); return true;
    case kScale: case kAddScalar: case kRelu: case kLeakyRelu: case kTanh: case kSigmoid: case kExp:
    case kLog: case kSquare: case kAbs: backwardUnary(t, n); return true;
    case kConcat: {
      int ax = n.i[0];
      int64_t outer, inner;
      axisSplit(n.value.shape, ax, outer, inner);
      int64_t rowOut = int64_t(n.value.shape.d[ax]) * inner, off = 0;
      const float* pd = dY.ptr();
      for (int j : n.inputs) {
        int64_t w = int64_t(t.val(j).shape.d[ax]) * inner;
        if (t.needsGrad(j)) {
          float* px = t.gradAcc(j).ptr();
          for (int64_t o = 0; o < outer; ++o) {
            float* dst = px + o * w;
            const float* src = pd + o * rowOut + off;
            for (int64_t k = 0; k < w; ++k) dst[k] += src[k];
          }
        }
        off += w;
      }
      return true;
    }
    case kSlice: {
      int x = n.inputs[0];
      if (!t.needsGrad(x)) return true;
      const Shape& s = t.val(x).shape;
      int ax = n.i[0];
      int64_t outer, inner;
      axisSplit(s, ax, outer, inner);
      int64_t rowIn = int64_t(s.d[ax]) * inner, w = int64_t(n.value.shape.d[ax]) * inner, off = int64_t(n.i[1]) * inner;
      float* px = t.gradAcc(x).ptr();
      const float* pd = dY.ptr();
      for (int64_t o = 0; o < outer; ++o)
        for (int64_t k = 0; k < w; ++k) px[o * rowIn + off + k] += pd[o * w + k];
      return true;
    }
    case kReshape: {
      int x = n.inputs[0];
      bool as;
      if (t.needsGrad(x)) {
        auto g = flat(t.gradOut(x, as));
        if (as) g = flat(dY);
        else g += flat(dY);
      }
      return true;
    }
    case kSumAll: {
      int x = n.inputs[0];
      if (t.needsGrad(x)) flat(t.gradAcc(x)) += dY.data(0, 0) * n.f[0];
      return true;
    }
    case kSumAxis: {
      int x = n.inputs[0];
      if (!t.needsGrad(x)) return true;
      const Shape& s = t.val(x).shape;
      int ax = n.i[0], D = s.d[ax];
      int64_t outer, inner;
      axisSplit(s, ax, outer, inner);
      Tensor& G = t.gradAcc(x);
      Eigen::Map<Mat> dx(G.ptr(), Eigen::Index(outer * D), Eigen::Index(inner));
      Eigen::Map<const Mat> dy(dY.ptr(), Eigen::Index(outer), Eigen::Index(inner));
      for (int64_t o = 0; o < outer; ++o)
        for (int d = 0; d < D; ++d) dx.row(o * D + d) += dy.row(o) * n.f[0];
      return true;
    }
    default: return false;
  }
}
}  // namespace detail

}  // namespace lm::nn
