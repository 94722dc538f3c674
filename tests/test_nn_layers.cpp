// Layers: finite-difference gradient checks w.r.t. every parameter and the input (float32,
// central differences, h = 1e-3·max(1,|x|), per element |fd − an| ≤ 1e-3 + 1e-2·max(|fd|,|an|)),
// PyTorch names and default-init ranges, output shapes, errors.
#define BOOST_TEST_MODULE nn_layers
#include <boost/test/unit_test.hpp>

#include <algorithm>

#include "longmotion/nn/layers.h"
#include "nn_gradcheck.h"

using namespace lm::nn;
using gc::rnd;

static std::vector<Parameter*> withInput(ParamStore& ps, Parameter& x) {
  std::vector<Parameter*> v = ps.all();
  v.push_back(&x);
  return v;
}

BOOST_AUTO_TEST_CASE(linear_layer) {
  ParamStore ps, in;
  Rng rng(1);
  Linear l(ps, "fc", 5, 4, rng);
  BOOST_TEST(ps.find("fc.weight") != nullptr);
  BOOST_TEST(ps.get("fc.weight").value.shape == (Shape{4, 5}));
  BOOST_TEST(ps.get("fc.bias").value.shape == (Shape{4}));
  float bound = 1.f / std::sqrt(5.f);
  BOOST_TEST(ps.get("fc.weight").value.data.cwiseAbs().maxCoeff() <= bound);
  BOOST_TEST(ps.get("fc.weight").value.data.cwiseAbs().maxCoeff() > 0.5f * bound);
  auto& x = rnd(in, "x", Shape{3, 5}, rng);
  BOOST_TEST(gc::check("Linear", withInput(ps, x), [&](Tape& t) { return l(t, t.param(x)); }) <= 1.0);
  Linear nb(ps, "nobias", 5, 2, rng, false);
  BOOST_TEST(ps.find("nobias.bias") == nullptr);
  BOOST_CHECK_THROW(Linear(ps, "fc", 5, 4, rng), lm::Error);  // duplicate name
}

BOOST_AUTO_TEST_CASE(resblock) {
  ParamStore ps, in;
  Rng rng(2);
  ResBlock rb(ps, "res", 6, 8, rng);
  BOOST_TEST(ps.size() == 4u);
  BOOST_TEST(ps.get("res.fc1.weight").value.shape == (Shape{8, 6}));
  BOOST_TEST(ps.get("res.fc2.weight").value.shape == (Shape{6, 8}));
  auto& x = rnd(in, "x", Shape{3, 6}, rng);
  BOOST_TEST(gc::check("ResBlock", withInput(ps, x), [&](Tape& t) { return rb(t, t.param(x)); }) <= 1.0);
  // matches the formula x + lrelu(fc2(lrelu(fc1(x))))
  Tape t;
  Var y = rb(t, t.param(x));
  Var ref = add(t.param(x), leakyRelu(rb.fc2(t, leakyRelu(rb.fc1(t, t.param(x)), 0.01f)), 0.01f));
  BOOST_TEST((y.value().data - ref.value().data).cwiseAbs().maxCoeff() == 0.f);
}

BOOST_AUTO_TEST_CASE(mlp) {
  ParamStore ps, in;
  Rng rng(3);
  MLP m(ps, "head", {4, 7, 5, 3}, rng);
  BOOST_TEST(ps.size() == 6u);
  BOOST_TEST(ps.get("head.2.weight").value.shape == (Shape{3, 5}));
  auto& x = rnd(in, "x", Shape{2, 3, 4}, rng);  // works over [B, N, F] too
  BOOST_TEST(gc::check("MLP", withInput(ps, x), [&](Tape& t) { return m(t, t.param(x)); }) <= 1.0);
  Tape t;
  BOOST_TEST(m(t, t.param(x)).shape() == (Shape{2, 3, 3}));
  BOOST_CHECK_THROW(MLP(ps, "bad", {4}, rng), lm::Error);
}

BOOST_AUTO_TEST_CASE(pointnet) {
  // Finite differences are only meaningful away from the ReLU kinks and max ties: pick the first
  // seed whose ReLU inputs are all ≥ 0.03 from 0 and whose top-two per max differ by ≥ 0.03.
  auto margins = [](const PointNetEncoder& pn, const Tensor& pts) {
    Tape t;
    Var x = t.constant(pts);
    float m = 1e9f;
    for (size_t i = 0; i < pn.convs.size(); ++i) {
      x = instanceNorm(pn.convs[i](t, x));
      if (i + 1 < pn.convs.size()) {
        m = std::min(m, x.value().data.cwiseAbs().minCoeff());
        x = relu(x);
      }
    }
    const Shape& s = x.shape();
    for (int b = 0; b < s.d[0]; ++b)
      for (int f = 0; f < s.d[2]; ++f) {
        Eigen::VectorXf col = x.value().data.block(b * s.d[1], f, s.d[1], 1);
        std::sort(col.data(), col.data() + col.size());
        m = std::min(m, col[col.size() - 1] - col[col.size() - 2]);
      }
    return m;
  };
  int seed = 0;
  for (;; ++seed) {
    ParamStore ps;
    Rng rng(uint64_t(100 + seed));
    PointNetEncoder pn(ps, "pointnet", rng, {3, 6, 5, 4});
    Tensor pts(Shape{2, 9, 3});
    rng.fillUniform(pts, -1, 1);
    if (margins(pn, pts) >= 0.03f || seed > 1000) break;
  }
  BOOST_TEST_REQUIRE(seed <= 1000);
  ParamStore ps, in;
  Rng rng(uint64_t(100 + seed));
  PointNetEncoder pn(ps, "pointnet", rng, {3, 6, 5, 4});
  BOOST_TEST(ps.get("pointnet.conv3.weight").value.shape == (Shape{4, 5}));
  Parameter& pts = in.add("pts", Shape{2, 9, 3});
  rng.fillUniform(pts.value, -1, 1);
  BOOST_TEST(gc::check("PointNetEncoder", withInput(ps, pts), [&](Tape& t) { return pn(t, t.param(pts)); }) <= 1.0);
  // default sizes (design §9) and permutation invariance
  ParamStore ps2;
  PointNetEncoder big(ps2, "pn", rng);
  BOOST_TEST(ps2.get("pn.conv1.weight").value.shape == (Shape{64, 3}));
  BOOST_TEST(ps2.get("pn.conv3.weight").value.shape == (Shape{256, 128}));
  Tensor p(Shape{1, 50, 3});
  rng.fillUniform(p, -1, 1);
  Tensor q = p;
  for (int i = 0; i < 50; ++i) q.data.row(i) = p.data.row(49 - i);
  Tape t;
  Var a = big(t, t.constant(p)), b = big(t, t.constant(q));
  BOOST_TEST(a.shape() == (Shape{1, 256}));
  BOOST_TEST((a.value().data - b.value().data).cwiseAbs().maxCoeff() < 1e-5f);
  BOOST_CHECK_THROW(big(t, t.constant(Tensor::zeros(Shape{1, 5, 4}))), lm::Error);
}

BOOST_AUTO_TEST_CASE(bilstm_layer) {
  ParamStore ps, in;
  Rng rng(5);
  BiLSTM bl(ps, "lstm", 3, 4, rng);
  BOOST_TEST(ps.size() == 8u);
  for (const char* n : {"lstm.weight_ih_l0", "lstm.weight_hh_l0", "lstm.bias_ih_l0", "lstm.bias_hh_l0",
                        "lstm.weight_ih_l0_reverse", "lstm.weight_hh_l0_reverse", "lstm.bias_ih_l0_reverse",
                        "lstm.bias_hh_l0_reverse"})
    BOOST_TEST(ps.find(n) != nullptr, n);
  BOOST_TEST(ps.get("lstm.weight_ih_l0").value.shape == (Shape{16, 3}));
  BOOST_TEST(ps.get("lstm.weight_hh_l0").value.data.cwiseAbs().maxCoeff() <= 0.5f);  // 1/√H
  auto& x = rnd(in, "x", Shape{2, 3, 3}, rng);
  BOOST_TEST(gc::check("BiLSTM", withInput(ps, x), [&](Tape& t) { return bl(t, t.param(x)); }) <= 1.0);
  Tape t;
  Var y = bl(t, t.param(x));
  BOOST_TEST(y.shape() == (Shape{2, 3, 8}));
  // the reverse half at the last time step saw only that step: equals one cell from zero state
  Var xl = reshape(slice(t.param(x), 1, 2, 1), Shape{2, 3});
  LstmState s = lstmCell(xl, {}, bl.bwd.weights(t));
  Var yr = reshape(slice(slice(y, 1, 2, 1), 2, 4, 4), Shape{2, 4});
  BOOST_TEST((s.h.value().data - yr.value().data).cwiseAbs().maxCoeff() < 1e-6f);
}
