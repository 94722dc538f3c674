// Finite-difference gradient checks for every tape op (float32, central differences,
// step h = 1e-3·max(1,|x|), per element |fd − an| ≤ 1e-3 + 1e-2·max(|fd|,|an|) unless stated),
// plus forward values against hand computations, shape errors, custom ops and tape semantics.
#define BOOST_TEST_MODULE nn_ops
#include <boost/test/unit_test.hpp>

#include <thread>

#include "longmotion/rotations.h"
#include "nn_gradcheck.h"

using namespace lm::nn;
using gc::rnd;

#define GC(name, params, expr) \
  BOOST_TEST(gc::check(name, params, [&](Tape& t) -> Var { return (expr); }) <= 1.0)

BOOST_AUTO_TEST_CASE(forward_values) {
  Tape t;
  Var a = t.constant(Tensor::from(Shape{2, 3}, {1, 2, 3, 4, 5, 6}));
  Var b = t.constant(Tensor::from(Shape{3}, {10, 20, 30}));
  Var s = add(a, b);
  BOOST_TEST(s.value().data(1, 2) == 36.f);
  Var m = matmul(a, t.constant(Tensor::from(Shape{3, 1}, {1, 1, 1})));
  BOOST_TEST(m.value().data(0, 0) == 6.f);
  BOOST_TEST(m.value().data(1, 0) == 15.f);
  Var l = linear(a, t.constant(Tensor::from(Shape{1, 3}, {1, 0, -1})), t.constant(Tensor::from(Shape{1}, {0.5f})));
  BOOST_TEST(l.value().data(0, 0) == -1.5f);
  BOOST_TEST(sum(a).value().item() == 21.f);
  BOOST_TEST(mean(a).value().item() == 3.5f);
  Var s0 = sum(a, 0);
  BOOST_TEST(s0.shape() == (Shape{3}));
  BOOST_TEST(s0.value().data(0, 2) == 9.f);
  Var m1 = mean(a, -1);
  BOOST_TEST(m1.shape() == (Shape{2}));
  BOOST_TEST(m1.value().data(0, 1) == 5.f);
  Var c = concat({a, a}, 0);
  BOOST_TEST(c.shape() == (Shape{4, 3}));
  BOOST_TEST(c.value().data(3, 0) == 4.f);
  Var sl = slice(a, 1, 1, 2);
  BOOST_TEST(sl.value().data(1, 0) == 5.f);
  Var mx = maxOverPoints(reshape(a, Shape{1, 2, 3}));
  BOOST_TEST(mx.value().data(0, 1) == 5.f);
  Var in = instanceNorm(reshape(a, Shape{1, 2, 3}));
  BOOST_TEST(std::abs(in.value().data(0, 0) + 1.f) < 1e-4f);  // (1-2.5)/1.5
  Var lr = leakyRelu(t.constant(Tensor::from(Shape{2}, {-2, 3})), 0.1f);
  BOOST_TEST(lr.value().data(0, 0) == -0.2f);
  Var kl = klDiagGaussian(t.constant(Tensor::from(Shape{1, 2}, {0, 1})), t.constant(Tensor::zeros(Shape{1, 2})));
  BOOST_TEST(std::abs(kl.value().item() - 0.5f) < 1e-6f);
  // rot6d op agrees with lm::rot6dToMatrix
  float x6[6] = {0.3f, -1.f, 1.2f, 0.2f, -0.4f, 0.5f};
  Var r = rot6dToMatrix(t.constant(Tensor::from(Shape{1, 6}, std::vector<float>(x6, x6 + 6))));
  BOOST_TEST(r.shape() == (Shape{1, 3, 3}));
  lm::M3<float> R = lm::rot6dToMatrix<float>(x6);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) BOOST_TEST(r.value().ptr()[3 * i + j] == R(i, j));
}

BOOST_AUTO_TEST_CASE(grad_linear_algebra) {
  ParamStore ps;
  Rng rng(1);
  auto& a = rnd(ps, "a", Shape{2, 3, 4}, rng);
  auto& b = rnd(ps, "b", Shape{4, 5}, rng);
  GC("matmul", (std::vector<Parameter*>{&a, &b}), matmul(t.param(a), t.param(b)));
  auto& x = rnd(ps, "x", Shape{3, 4}, rng);
  auto& W = rnd(ps, "W", Shape{5, 4}, rng);
  auto& bias = rnd(ps, "bias", Shape{5}, rng);
  GC("linear", (std::vector<Parameter*>{&x, &W, &bias}), linear(t.param(x), t.param(W), t.param(bias)));
  GC("linear 3-D, no bias", (std::vector<Parameter*>{&a, &W}), linear(t.param(a), t.param(W)));
}

BOOST_AUTO_TEST_CASE(constant_ref_and_backward_swap_match_the_copying_forms) {
  // constantRef reads the tensor in place and backwardSwap takes the seed's buffer: the same
  // values and gradients as constant + backward(out, seed), also when the tape is rebuilt.
  ParamStore ps;
  Rng rng(11);
  auto& x = rnd(ps, "x", Shape{6, 4}, rng);
  auto& W = rnd(ps, "W", Shape{5, 4}, rng);
  auto& bias = rnd(ps, "bias", Shape{5}, rng);
  Tensor seed(Shape{6, 5});
  rng.fillUniform(seed, -1.f, 1.f);
  auto run = [&](bool refs) {
    Tape t;
    Tensor g;
    for (int rebuild = 0; rebuild < 2; ++rebuild) {  // the second pass reuses the tape's buffers
      t.clear();
      x.grad = Tensor::zeros(x.value.shape);
      Var w = refs ? t.constantRef(W.value) : t.constant(W.value);
      Var b = refs ? t.constantRef(bias.value) : t.constant(bias.value);
      Var y = leakyRelu(linear(t.param(x), w, b), 0.2f);
      Tensor s = seed;
      if (refs)
        t.backwardSwap(y, s);
      else
        t.backward(y, s);
      BOOST_TEST(s.shape == seed.shape);
      g = x.grad;
      if (rebuild == 1) BOOST_TEST(y.value().data.isApprox(leakyRelu(linear(t.param(x), t.constant(W.value), t.constant(bias.value)), 0.2f).value().data));
    }
    return g;
  };
  const Tensor g0 = run(false), g1 = run(true);
  BOOST_TEST(g0.data.cwiseAbs().maxCoeff() > 0);
  BOOST_TEST((g0.data - g1.data).cwiseAbs().maxCoeff() == 0.f);
}

BOOST_AUTO_TEST_CASE(grad_elementwise_broadcast) {
  ParamStore ps;
  Rng rng(2);
  auto& a = rnd(ps, "a", Shape{2, 3, 4}, rng);
  auto& a2 = rnd(ps, "a2", Shape{2, 3, 4}, rng);
  auto& row = rnd(ps, "row", Shape{4}, rng);
  auto& mid = rnd(ps, "mid", Shape{2, 1, 4}, rng);
  auto& col = rnd(ps, "col", Shape{3, 1}, rng);
  auto& sc = rnd(ps, "sc", Shape{}, rng);
  using V = std::vector<Parameter*>;
  GC("add same", (V{&a, &a2}), add(t.param(a), t.param(a2)));
  GC("sub same", (V{&a, &a2}), sub(t.param(a), t.param(a2)));
  GC("mul same", (V{&a, &a2}), mul(t.param(a), t.param(a2)));
  GC("add row", (V{&a, &row}), add(t.param(a), t.param(row)));
  GC("sub row (b broadcast)", (V{&a, &row}), sub(t.param(row), t.param(a)));
  GC("mul mid", (V{&a, &mid}), mul(t.param(a), t.param(mid)));
  GC("mul col x row", (V{&col, &row}), mul(t.param(col), t.param(row)));
  GC("sub scalar", (V{&a, &sc}), sub(t.param(a), t.param(sc)));
  GC("scale", (V{&a}), scale(t.param(a), -2.5f));
  GC("mul self (same node twice)", (V{&a}), ([&] { Var v = t.param(a); return mul(v, add(v, v)); }()));
  GC("addScalar", (V{&a}), addScalar(t.param(a), 0.7f));
}

BOOST_AUTO_TEST_CASE(grad_unary) {
  ParamStore ps;
  Rng rng(3);
  using V = std::vector<Parameter*>;
  auto& a = rnd(ps, "a", Shape{3, 5}, rng, -2.f, 2.f, 0.05f);  // away from kinks at 0
  auto& pos = rnd(ps, "pos", Shape{3, 5}, rng, 0.3f, 2.f);
  GC("relu", (V{&a}), relu(t.param(a)));
  GC("leakyRelu", (V{&a}), leakyRelu(t.param(a), 0.2f));
  GC("tanh", (V{&a}), tanh(t.param(a)));
  GC("sigmoid", (V{&a}), sigmoid(t.param(a)));
  GC("exp", (V{&a}), exp(t.param(a)));
  GC("log", (V{&pos}), log(t.param(pos)));
  GC("square", (V{&a}), square(t.param(a)));
  GC("abs", (V{&a}), abs(t.param(a)));
}

BOOST_AUTO_TEST_CASE(grad_shape_ops) {
  ParamStore ps;
  Rng rng(4);
  using V = std::vector<Parameter*>;
  auto& a = rnd(ps, "a", Shape{2, 3, 4}, rng);
  auto& b = rnd(ps, "b", Shape{2, 3, 2}, rng);
  auto& c = rnd(ps, "c", Shape{2, 1, 4}, rng);
  GC("concat last", (V{&a, &b}), concat({t.param(a), t.param(b), t.param(a)}, -1));
  GC("concat mid", (V{&a, &c}), concat({t.param(c), t.param(a)}, 1));
  GC("concat first", (V{&a}), concat({t.param(a), t.param(a)}, 0));
  GC("slice last", (V{&a}), slice(t.param(a), -1, 1, 2));
  GC("slice mid", (V{&a}), slice(t.param(a), 1, 2, 1));
  GC("reshape", (V{&a}), reshape(t.param(a), Shape{6, 4}));
}

BOOST_AUTO_TEST_CASE(grad_reductions) {
  ParamStore ps;
  Rng rng(5);
  using V = std::vector<Parameter*>;
  auto& a = rnd(ps, "a", Shape{2, 3, 4}, rng);
  GC("sum", (V{&a}), sum(t.param(a)));
  GC("mean", (V{&a}), mean(t.param(a)));
  for (int ax = 0; ax < 3; ++ax) {
    GC("sum axis", (V{&a}), sum(t.param(a), ax));
    GC("mean axis", (V{&a}), mean(t.param(a), ax));
  }
  auto& p = rnd(ps, "p", Shape{2, 7, 3}, rng, -3.f, 3.f);
  GC("maxOverPoints", (V{&p}), maxOverPoints(t.param(p)));
  GC("instanceNorm", (V{&p}), instanceNorm(t.param(p)));
  GC("instanceNorm(relu)", (V{&p}), instanceNorm(square(t.param(p))));
  auto& q = rnd(ps, "q", Shape{3, 4}, rng);
  auto& r = rnd(ps, "r", Shape{3, 4}, rng, -1.f, 1.f, 0.05f);
  GC("l1Loss", (V{&r}), l1Loss(t.param(r), t.constant(Tensor::zeros(Shape{3, 4}))));
  GC("mseLoss", (V{&q, &r}), mseLoss(t.param(q), t.param(r)));
}

BOOST_AUTO_TEST_CASE(grad_geometry_vae) {
  ParamStore ps;
  Rng rng(6);
  using V = std::vector<Parameter*>;
  auto& x6 = rnd(ps, "x6", Shape{2, 3, 6}, rng);
  GC("rot6dToMatrix", (V{&x6}), rot6dToMatrix(t.param(x6)));
  auto& mu = rnd(ps, "mu", Shape{4, 5}, rng);
  auto& lv = rnd(ps, "lv", Shape{4, 5}, rng);
  GC("klDiagGaussian", (V{&mu, &lv}), klDiagGaussian(t.param(mu), t.param(lv)));
  GC("reparameterize", (V{&mu, &lv}), ([&] {
       Rng r(42);  // the same ε on every evaluation
       return reparameterize(t.param(mu), t.param(lv), r);
     }()));
  // reparameterization is reproducible from the seed and has the right statistics
  Tape t;
  Tensor zeros = Tensor::zeros(Shape{1000, 8});
  Rng r1(9), r2(9);
  Var z1 = reparameterize(t.constant(zeros), t.constant(Tensor::full(Shape{1000, 8}, std::log(4.f))), r1);
  Var z2 = reparameterize(t.constant(zeros), t.constant(Tensor::full(Shape{1000, 8}, std::log(4.f))), r2);
  BOOST_TEST((z1.value().data == z2.value().data));
  double m = z1.value().data.mean();
  double var = z1.value().data.array().square().mean() - m * m;
  BOOST_TEST(std::abs(m) < 0.1);
  BOOST_TEST(std::abs(var - 4.0) < 0.3);
}

BOOST_AUTO_TEST_CASE(grad_lstm) {
  ParamStore ps;
  Rng rng(7);
  using V = std::vector<Parameter*>;
  const int I = 3, H = 4, B = 2, T = 3;
  auto& x = rnd(ps, "x", Shape{B, T, I}, rng);
  auto& x2 = rnd(ps, "x2", Shape{B, I}, rng);
  auto& h0 = rnd(ps, "h0", Shape{B, H}, rng);
  auto& c0 = rnd(ps, "c0", Shape{B, H}, rng);
  auto& wih = rnd(ps, "wih", Shape{4 * H, I}, rng, -0.5f, 0.5f);
  auto& whh = rnd(ps, "whh", Shape{4 * H, H}, rng, -0.5f, 0.5f);
  auto& bih = rnd(ps, "bih", Shape{4 * H}, rng, -0.5f, 0.5f);
  auto& bhh = rnd(ps, "bhh", Shape{4 * H}, rng, -0.5f, 0.5f);
  auto& wih2 = rnd(ps, "wih2", Shape{4 * H, I}, rng, -0.5f, 0.5f);
  auto& whh2 = rnd(ps, "whh2", Shape{4 * H, H}, rng, -0.5f, 0.5f);
  auto W = [&](Tape& t) { return LstmWeights{t.param(wih), t.param(whh), t.param(bih), t.param(bhh)}; };
  V all{&x2, &h0, &c0, &wih, &whh, &bih, &bhh};
  GC("lstmCell", all, ([&] {
       LstmState s = lstmCell(t.param(x2), {t.param(h0), t.param(c0)}, W(t));
       return concat({s.h, s.c}, -1);
     }()));
  GC("lstmCell zero state", (V{&x2, &wih, &bih, &bhh}), lstmCell(t.param(x2), {}, W(t)).h);
  V seq{&x, &wih, &whh, &bih, &bhh};
  GC("lstm forward", seq, lstm(t.param(x), W(t)));
  GC("lstm reverse", seq, lstm(t.param(x), W(t), true));
  GC("bilstm", (V{&x, &wih, &whh, &bih, &bhh, &wih2, &whh2}),
     bilstm(t.param(x), W(t), LstmWeights{t.param(wih2), t.param(whh2), Var(), Var()}));
  // the sequence version equals unrolled cells
  Tape t;
  Var out = lstm(t.param(x), W(t));
  LstmState s;
  for (int k = 0; k < T; ++k) {
    s = lstmCell(reshape(slice(t.param(x), 1, k, 1), Shape{B, I}), s, W(t));
    Var ref = reshape(slice(out, 1, k, 1), Shape{B, H});
    BOOST_TEST((s.h.value().data - ref.value().data).cwiseAbs().maxCoeff() < 1e-6f);
  }
}

// A custom op: y = x³ per element plus a per-row sum column — shows the CustomOp contract.
struct CubeWithRowSum : CustomOp {
  std::string name() const override { return "cubeWithRowSum"; }
  void forward(const std::vector<const Tensor*>& in, Tensor& out) override {
    const Tensor& x = *in[0];
    out.resize(Shape{x.shape.rows(), x.shape.cols() + 1});
    out.data.leftCols(x.shape.cols()) = x.data.array().cube().matrix();
    out.data.col(x.shape.cols()) = x.data.rowwise().sum();
  }
  void backward(const std::vector<const Tensor*>& in, const Tensor&, const Tensor& dOut,
                const std::vector<Tensor*>& dIn) override {
    if (!dIn[0]) return;
    const Tensor& x = *in[0];
    int F = x.shape.cols();
    dIn[0]->data.array() += 3.f * x.data.array().square() * dOut.data.leftCols(F).array();
    dIn[0]->data.colwise() += dOut.data.col(F);
  }
};

// The example from the tape.h documentation, verbatim.
struct Cube : lm::nn::CustomOp {  // y = x³ elementwise
  std::string name() const override { return "cube"; }
  void forward(const std::vector<const Tensor*>& in, Tensor& out) override {
    out.resize(in[0]->shape);
    out.data = in[0]->data.array().cube().matrix();
  }
  void backward(const std::vector<const Tensor*>& in, const Tensor&, const Tensor& dOut,
                const std::vector<Tensor*>& dIn) override {
    if (dIn[0]) dIn[0]->data.array() += 3.f * in[0]->data.array().square() * dOut.data.array();
  }
};

// Deliberately wrong backward (factor 2 instead of 3): the checker must notice.
struct WrongCube : CubeWithRowSum {
  void backward(const std::vector<const Tensor*>& in, const Tensor&, const Tensor& dOut,
                const std::vector<Tensor*>& dIn) override {
    int F = in[0]->shape.cols();
    dIn[0]->data.array() += 2.f * in[0]->data.array().square() * dOut.data.leftCols(F).array();
    dIn[0]->data.colwise() += dOut.data.col(F);
  }
};

struct BadForward : CustomOp {
  std::string name() const override { return "bad"; }
  void forward(const std::vector<const Tensor*>&, Tensor& out) override { out.shape = Shape{5}; }
  void backward(const std::vector<const Tensor*>&, const Tensor&, const Tensor&, const std::vector<Tensor*>&) override {}
};

BOOST_AUTO_TEST_CASE(custom_op) {
  ParamStore ps;
  Rng rng(8);
  auto& x = rnd(ps, "x", Shape{3, 4}, rng);
  GC("custom cubeWithRowSum", (std::vector<Parameter*>{&x}),
     tanh(t.custom(std::make_shared<CubeWithRowSum>(), {t.param(x)})));
  auto& x3 = rnd(ps, "x3", Shape{2, 3, 2}, rng);
  GC("custom cube (doc example)", (std::vector<Parameter*>{&x3}), t.custom(std::make_shared<Cube>(), {t.param(x3)}));
  double wrong = gc::check("wrong custom op", {&x},
      [&](Tape& t) { return t.custom(std::make_shared<WrongCube>(), {t.param(x)}); }, gc::Tol(), 7, false);
  BOOST_TEST(wrong > 10.0);  // the gradient checker detects a wrong backward
  Tape t;
  BOOST_CHECK_EXCEPTION(t.custom(std::make_shared<BadForward>(), {t.param(x)}), lm::Error, [](const lm::Error& e) {
    return std::string(e.what()).find("custom op 'bad'") != std::string::npos;
  });
}

static bool msgHas(const lm::Error& e, const char* s) { return std::string(e.what()).find(s) != std::string::npos; }

BOOST_AUTO_TEST_CASE(shape_errors) {
  Tape t, other;
  Var a = t.constant(Tensor::zeros(Shape{2, 3}));
  Var b = t.constant(Tensor::zeros(Shape{4, 5}));
  BOOST_CHECK_EXCEPTION(matmul(a, b), lm::Error, [](auto& e) { return msgHas(e, "matmul: need a [..., K] and b [K, N]"); });
  BOOST_CHECK_EXCEPTION(add(a, b), lm::Error, [](auto& e) { return msgHas(e, "add: shapes [2, 3] and [4, 5] do not broadcast"); });
  BOOST_CHECK_EXCEPTION(linear(a, b), lm::Error, [](auto& e) { return msgHas(e, "linear:"); });
  BOOST_CHECK_EXCEPTION(concat({a, b}, 0), lm::Error, [](auto& e) { return msgHas(e, "concat:"); });
  BOOST_CHECK_EXCEPTION(slice(a, 1, 2, 2), lm::Error, [](auto& e) { return msgHas(e, "slice: range [2, 4)"); });
  BOOST_CHECK_EXCEPTION(slice(a, 2, 0, 1), lm::Error, [](auto& e) { return msgHas(e, "axis 2 out of range"); });
  BOOST_CHECK_EXCEPTION(reshape(a, Shape{4}), lm::Error, [](auto& e) { return msgHas(e, "reshape:"); });
  BOOST_CHECK_EXCEPTION(maxOverPoints(a), lm::Error, [](auto& e) { return msgHas(e, "maxOverPoints: need x [B, N, F]"); });
  BOOST_CHECK_EXCEPTION(rot6dToMatrix(a), lm::Error, [](auto& e) { return msgHas(e, "rot6dToMatrix"); });
  BOOST_CHECK_EXCEPTION(add(a, other.constant(Tensor::zeros(Shape{2, 3}))), lm::Error,
                        [](auto& e) { return msgHas(e, "another tape"); });
  BOOST_CHECK_EXCEPTION(t.backward(a), lm::Error, [](auto& e) { return msgHas(e, "one element"); });
  BOOST_CHECK_EXCEPTION(relu(Var()), lm::Error, [](auto& e) { return msgHas(e, "none"); });
}

BOOST_AUTO_TEST_CASE(tape_semantics) {
  // input() leaves expose their gradient; params accumulate across backward calls
  ParamStore ps;
  Parameter& w = ps.add("w", Shape{3});
  w.value = Tensor::from(Shape{3}, {1, 2, 3});
  Tape t;
  Var x = t.input(Tensor::from(Shape{3}, {4, 5, 6}));
  Var c = t.constant(Tensor::from(Shape{3}, {1, 1, 1}));
  Var loss = sum(mul(mul(x, t.param(w)), c));
  t.backward(loss);
  BOOST_TEST(t.grad(x).data(0, 1) == 2.f);
  BOOST_TEST(w.grad.data(0, 2) == 6.f);
  BOOST_TEST(t.grad(c).data(0, 0) == 0.f);  // constants get no gradient
  t.backward(loss);
  BOOST_TEST(w.grad.data(0, 2) == 12.f);    // accumulated
  BOOST_TEST(t.grad(x).data(0, 1) == 2.f);  // per-pass for tape leaves
  ps.zeroGrad();
  BOOST_TEST(w.grad.data.squaredNorm() == 0.f);
  // a parameter used twice receives the sum
  Tape t2;
  t2.backward(sum(add(t2.param(w), t2.param(w))));
  BOOST_TEST(w.grad.data(0, 0) == 2.f);
}

BOOST_AUTO_TEST_CASE(tape_reuse_and_threads) {
  ParamStore ps;
  Rng rng(10);
  auto& W = rnd(ps, "W", Shape{16, 8}, rng);
  auto& X = rnd(ps, "X", Shape{32, 8}, rng);
  auto run = [&](Tape& t, Tensor& gradOut) {
    t.clear();
    Var y = tanh(linear(t.constant(X.value), t.param(W)));
    Var loss = mean(square(y));
    Parameter local;  // gradient target private to this computation
    local.value = W.value;
    t.clear();
    Var y2 = tanh(linear(t.constant(X.value), t.param(local)));
    t.backward(mean(square(y2)));
    gradOut = local.grad;
    (void)loss;
    (void)y;
  };
  Tape t;
  Tensor g1, g2;
  run(t, g1);
  run(t, g1);  // rebuilding on a cleared tape gives the same result
  run(t, g2);
  BOOST_TEST((g1.data == g2.data));
  Tensor ga, gb;
  std::thread th1([&] { Tape ta; for (int i = 0; i < 20; ++i) run(ta, ga); });
  std::thread th2([&] { Tape tb; for (int i = 0; i < 20; ++i) run(tb, gb); });
  th1.join();
  th2.join();
  BOOST_TEST((ga.data == g1.data));
  BOOST_TEST((gb.data == g1.data));
}
