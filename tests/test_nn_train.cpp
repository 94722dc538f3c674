// Optimizers and training: Adam against a double-precision reference of PyTorch's update (with
// and without weight decay, Adam and AdamW), gradient clipping, schedules, and two training runs
// whose loss must fall ≥ 10× (MLP regression, BiLSTM sequence task). No timing assertions.
#define BOOST_TEST_MODULE nn_train
#include <boost/test/unit_test.hpp>

#include <cmath>

#include "longmotion/nn/nn.h"

using namespace lm::nn;

namespace {
// PyTorch torch.optim.Adam / AdamW single-tensor update, in double.
struct RefAdam {
  double lr, b1, b2, eps, wd;
  bool decoupled;
  std::vector<double> m, v;
  int t = 0;
  void step(std::vector<double>& p, const std::vector<double>& g0) {
    if (m.empty()) { m.assign(p.size(), 0); v.assign(p.size(), 0); }
    ++t;
    double bc1 = 1 - std::pow(b1, t), bc2 = 1 - std::pow(b2, t);
    for (size_t i = 0; i < p.size(); ++i) {
      double g = g0[i];
      if (decoupled) p[i] *= 1 - lr * wd;
      else g += wd * p[i];
      m[i] = b1 * m[i] + (1 - b1) * g;
      v[i] = b2 * v[i] + (1 - b2) * g * g;
      double denom = std::sqrt(v[i]) / std::sqrt(bc2) + eps;
      p[i] -= lr / bc1 * m[i] / denom;
    }
  }
};
}  // namespace

BOOST_AUTO_TEST_CASE(adam_matches_pytorch_formula) {
  for (int mode = 0; mode < 3; ++mode) {
    ParamStore ps;
    Parameter& p = ps.add("p", Shape{5});
    p.value = Tensor::from(Shape{5}, {0.5f, -1.f, 2.f, 0.f, 3.f});
    AdamOptions o;
    o.lr = 0.01f;
    o.weightDecay = mode == 0 ? 0.f : 0.1f;
    o.decoupled = mode == 2;
    Adam adam(ps, o);
    RefAdam ref{0.01, 0.9, 0.999, 1e-8, o.weightDecay, o.decoupled, {}, {}};
    std::vector<double> rp = {0.5, -1, 2, 0, 3};
    for (int step = 0; step < 20; ++step) {
      // gradient of sum(p^3)/3 + p: 3p²/3 + 1
      std::vector<double> g(5);
      for (int i = 0; i < 5; ++i) {
        float x = p.value.ptr()[i];
        p.grad.ptr()[i] = x * x + 1.f;
        g[i] = double(x) * double(x) + 1.0;
      }
      adam.step();
      ref.step(rp, g);
    }
    for (int i = 0; i < 5; ++i) BOOST_TEST(std::abs(double(p.value.ptr()[i]) - rp[size_t(i)]) < 1e-5, "mode " << mode);
  }
  // first step moves every parameter by ≈ lr against its gradient sign, whatever the magnitude
  ParamStore ps;
  Parameter& q = ps.add("q", Shape{3});
  q.grad = Tensor::from(Shape{3}, {1e-3f, -50.f, 2.f});
  Adam a(ps, AdamOptions{0.1f});
  a.step();
  BOOST_TEST(std::abs(q.value.ptr()[0] + 0.1f) < 1e-4f);
  BOOST_TEST(std::abs(q.value.ptr()[1] - 0.1f) < 1e-4f);
  // frozen parameters are skipped
  q.trainable = false;
  Tensor before = q.value;
  a.step();
  BOOST_TEST((q.value.data == before.data));
  a.zeroGrad();
  BOOST_TEST(q.grad.data.squaredNorm() == 0.f);
}

BOOST_AUTO_TEST_CASE(clipping_and_schedules) {
  ParamStore ps;
  Parameter& a = ps.add("a", Shape{1});
  Parameter& b = ps.add("b", Shape{1});
  a.grad.data(0, 0) = 3.f;
  b.grad.data(0, 0) = 4.f;
  float n = clipGradNorm(ps.all(), 1.f);
  BOOST_TEST(n == 5.f);
  BOOST_TEST(std::abs(a.grad.data(0, 0) - 0.6f) < 1e-5f);
  BOOST_TEST(std::abs(b.grad.data(0, 0) - 0.8f) < 1e-5f);
  BOOST_TEST(clipGradNorm(ps.all(), 10.f) <= 1.0001f);  // below the limit: unchanged
  BOOST_TEST(std::abs(b.grad.data(0, 0) - 0.8f) < 1e-5f);
  clipGradValue(ps.all(), 0.7f);
  BOOST_TEST(b.grad.data(0, 0) == 0.7f);
  Adam adam(ps, AdamOptions{1.f});
  adam.schedule = stepDecay(2, 0.5f);
  std::vector<float> lrs;
  for (int i = 0; i < 5; ++i) {
    adam.step();
    lrs.push_back(adam.lr());
  }
  BOOST_TEST(lrs == (std::vector<float>{1.f, 1.f, 0.5f, 0.5f, 0.25f}), boost::test_tools::per_element());
  BOOST_TEST(std::abs(cosineDecay(10, 0.f)(10, 1.f)) < 1e-6f);
  BOOST_TEST(std::abs(cosineDecay(10, 0.f)(5, 1.f) - 0.5f) < 1e-6f);
  BOOST_TEST(linearWarmup(4)(1, 2.f) == 0.5f);
  adam.schedule = [](int t, float base) { return base / float(t); };  // any user hook
  adam.step();
  BOOST_TEST(adam.lr() == 1.f / 6.f);
}

BOOST_AUTO_TEST_CASE(mlp_regression_trains) {
  // y = sin(2 x0) + x1·x2 − 0.5 x3 on x ∈ U(−1, 1)^4
  Rng rng(11);
  const int N = 256;
  Tensor X(Shape{N, 4}), Y(Shape{N, 1});
  rng.fillUniform(X, -1, 1);
  for (int i = 0; i < N; ++i)
    Y.data(i, 0) = std::sin(2 * X.data(i, 0)) + X.data(i, 1) * X.data(i, 2) - 0.5f * X.data(i, 3);
  ParamStore ps;
  MLP net(ps, "net", {4, 64, 64, 1}, rng, Activation::LeakyReLU);
  Adam adam(ps, AdamOptions{3e-3f});
  Tape tape;
  float first = 0, last = 0;
  for (int it = 0; it < 600; ++it) {
    tape.clear();
    Var loss = mseLoss(net(tape, tape.constant(X)), tape.constant(Y));
    if (it == 0) first = loss.value().item();
    last = loss.value().item();
    ps.zeroGrad();
    tape.backward(loss);
    adam.step();
  }
  BOOST_TEST_MESSAGE("MLP regression: loss " << first << " -> " << last);
  BOOST_TEST(last * 10.f <= first);
}

BOOST_AUTO_TEST_CASE(bilstm_sequence_trains) {
  // target y_t = x_{t−1} + x_{t+1} (0 beyond the ends): needs both directions of the BiLSTM.
  Rng rng(12);
  const int B = 64, T = 6;
  Tensor X(Shape{B, T, 1}), Y(Shape{B, T, 1});
  rng.fillUniform(X, -1, 1);
  for (int b = 0; b < B; ++b)
    for (int t = 0; t < T; ++t)
      Y.data(b * T + t, 0) = (t > 0 ? X.data(b * T + t - 1, 0) : 0.f) + (t + 1 < T ? X.data(b * T + t + 1, 0) : 0.f);
  ParamStore ps;
  BiLSTM lstm(ps, "lstm", 1, 16, rng);
  Linear head(ps, "head", 32, 1, rng);
  Adam adam(ps, AdamOptions{1e-2f});
  Tape tape;
  float first = 0, last = 0;
  for (int it = 0; it < 400; ++it) {
    tape.clear();
    Var loss = mseLoss(head(tape, lstm(tape, tape.constant(X))), tape.constant(Y));
    if (it == 0) first = loss.value().item();
    last = loss.value().item();
    ps.zeroGrad();
    tape.backward(loss);
    clipGradNorm(ps.all(), 5.f);
    adam.step();
  }
  BOOST_TEST_MESSAGE("BiLSTM sequence: loss " << first << " -> " << last);
  BOOST_TEST(last * 10.f <= first);
}

BOOST_AUTO_TEST_CASE(training_is_deterministic) {
  auto run = [] {
    Rng rng(3);
    ParamStore ps;
    MLP net(ps, "net", {3, 16, 2}, rng);
    Tensor X(Shape{32, 3});
    rng.fillNormal(X);
    Adam adam(ps);
    Tape t;
    for (int i = 0; i < 5; ++i) {
      t.clear();
      ps.zeroGrad();
      Rng noise{uint64_t(i)};
      Var z = reparameterize(net(t, t.constant(X)), t.constant(Tensor::zeros(Shape{32, 2})), noise);
      t.backward(mean(square(z)));
      adam.step();
    }
    return encodeParams(ps);
  };
  BOOST_TEST((run() == run()));
}
