// Differentiable body / SDF / contact ops: values match the direct evaluations, gradients match
// central finite differences (mannequin, a small box scene).
#define BOOST_TEST_MODULE body_ops
#include <boost/test/unit_test.hpp>
#include <random>

#include "longmotion/body_ops.h"
#include "longmotion/mannequin.h"
#include "longmotion/nn/ops.h"
#include "longmotion/pose_prior.h"
#include "longmotion/rotations.h"
#include "nn_gradcheck.h"

using namespace lm;
using lm::nn::Parameter;
using lm::nn::ParamStore;
using lm::nn::Rng;
using lm::nn::Shape;
using lm::nn::Tape;
using lm::nn::Tensor;
using lm::nn::Var;

namespace {

const BodyModel& mannequin() {
  static const BodyModel m = buildMannequin();
  return m;
}

// B rows of random (off-manifold) parameters as tensors t, r6, pose6, hands, beta.
struct Batch {
  Tensor t, r, pose, hands, beta;
};
Batch randomBatch(int B, uint64_t seed, float rotScale = 0.5f) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0, 1);
  Batch x{Tensor(Shape{B, 3}), Tensor(Shape{B, 6}), Tensor(Shape{B, 126}), Tensor(Shape{B, 24}),
          Tensor(Shape{B, 10})};
  auto setRot = [&](float* p) {
    Vec3 w(n(rng), n(rng), n(rng));
    matrixToRot6d<float>(axisAngleToMatrix<float>(rotScale * w), p);
    for (int k = 0; k < 6; ++k) p[k] += 0.05f * n(rng);
  };
  for (int b = 0; b < B; ++b) {
    for (int a = 0; a < 3; ++a) x.t.ptr()[3 * b + a] = 0.5f * n(rng);
    setRot(x.r.ptr() + 6 * b);
    for (int j = 0; j < kBodyJoints; ++j) setRot(x.pose.ptr() + 126 * b + 6 * j);
    for (int k = 0; k < 24; ++k) x.hands.ptr()[24 * b + k] = 0.8f * n(rng);
    for (int k = 0; k < 10; ++k) x.beta.ptr()[10 * b + k] = 0.7f * n(rng);
  }
  return x;
}

BodyParams rowParams(const Batch& x, int b) {
  BodyParams p;
  p.t = Eigen::Map<const Vec3>(x.t.ptr() + 3 * b);
  p.r = Eigen::Map<const Vec6>(x.r.ptr() + 6 * b);
  for (int k = 0; k < 126; ++k) p.pose[k] = x.pose.ptr()[126 * b + k];
  for (int k = 0; k < 24; ++k) p.hands[k] = x.hands.ptr()[24 * b + k];
  for (int k = 0; k < 10; ++k) p.beta[k] = x.beta.ptr()[10 * b + k];
  return p;
}

std::vector<int> everyKth(int V, int k) {
  std::vector<int> s;
  for (int v = 0; v < V; v += k) s.push_back(v);
  return s;
}

Scene boxScene(Vec3 lo, Vec3 hi) {
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  appendBoxMesh(lo, hi, v, f);
  Scene s;
  s.source = "box";
  s.vertices.resize(Eigen::Index(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) s.vertices.row(Eigen::Index(i)) = v[i].transpose();
  s.faces.resize(Eigen::Index(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) s.faces.row(Eigen::Index(i)) = f[i].transpose();
  s.faceObject.assign(f.size(), 0);
  SceneObject o;
  o.name = "box";
  o.triangleCount = int(f.size());
  s.objects.push_back(o);
  s.updateObjectBounds();
  return s;
}

}  // namespace

BOOST_AUTO_TEST_CASE(body_points_match_body_forward) {
  const BodyModel& m = mannequin();
  const std::vector<int> subset = {5, 0, 17, m.numVertices() - 1, 5};
  for (bool perRowBeta : {true, false}) {
    auto ctx = std::make_shared<BodyOpContext>(m, BodyOpConfig{subset, true});
    Batch x = randomBatch(3, 11);
    Tape tape;
    Tensor beta1(Shape{1, 10});
    beta1.data = x.beta.data.row(1);
    Var beta = tape.constant(perRowBeta ? x.beta : beta1);
    BodyOutput o = bodyPoints(tape, ctx, tape.constant(x.t), tape.constant(x.r), tape.constant(x.pose),
                              tape.constant(x.hands), beta);
    BOOST_TEST((o.points.shape() == Shape{3, 5 + kJoints, 3}));
    BOOST_TEST((o.vertices.shape() == Shape{3, 5, 3}));
    BOOST_TEST((o.joints.shape() == Shape{3, kJoints, 3}));
    BodyWorkspace ws = makeWorkspace(m);
    for (int b = 0; b < 3; ++b) {
      BodyParams p = rowParams(x, perRowBeta ? b : 1);
      p.t = Eigen::Map<const Vec3>(x.t.ptr() + 3 * b);
      p.r = Eigen::Map<const Vec6>(x.r.ptr() + 6 * b);
      for (int k = 0; k < 126; ++k) p.pose[k] = x.pose.ptr()[126 * b + k];
      for (int k = 0; k < 24; ++k) p.hands[k] = x.hands.ptr()[24 * b + k];
      bodyForward(m, p, ws);
      double err = 0;
      for (int i = 0; i < 5; ++i)
        for (int a = 0; a < 3; ++a)
          err = std::max(err, double(std::abs(o.points.value().ptr()[(b * (5 + kJoints) + i) * 3 + a] -
                                              ws.vertices(subset[i], a))));
      for (int j = 0; j < kJoints; ++j)
        for (int a = 0; a < 3; ++a)
          err = std::max(err, double(std::abs(o.points.value().ptr()[(b * (5 + kJoints) + 5 + j) * 3 + a] -
                                              ws.joints(j, a))));
      BOOST_TEST(err < 1e-5);
    }
  }
  // empty subset = every vertex
  auto all = std::make_shared<BodyOpContext>(m, BodyOpConfig{});
  BOOST_TEST(all->vertexCount() == m.numVertices());
  BOOST_TEST(all->pointCount() == m.numVertices());
}

BOOST_AUTO_TEST_CASE(body_points_gradient) {
  const BodyModel& m = mannequin();
  auto ctx = std::make_shared<BodyOpContext>(m, BodyOpConfig{everyKth(m.numVertices(), 97), true});
  Batch x = randomBatch(2, 5);
  ParamStore ps;
  auto wrap = [&](const char* name, const Tensor& v) -> Parameter& {
    Parameter& p = ps.add(name, v.shape);
    p.value = v;
    return p;
  };
  Parameter &T = wrap("t", x.t), &R = wrap("r", x.r), &P = wrap("pose", x.pose), &H = wrap("hands", x.hands);
  gc::Tol tol;
  tol.h = 2e-3f;
  tol.atol = 1e-2;
  tol.rtol = 2e-2;
  double worst = gc::check("body_points", {&T, &R, &P, &H}, [&](Tape& t) {
    return bodyPoints(t, ctx, t.param(T), t.param(R), t.param(P), t.param(H), t.constant(x.beta)).points;
  }, tol);
  BOOST_TEST(worst <= 1.0);
}

BOOST_AUTO_TEST_CASE(body_points_gradient_with_correctives) {
  // The mannequin has no pose correctives; give a copy random ones to cover that path.
  BodyModel m = mannequin();
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0, 0.01f);
  m.poseDirs.resize(3 * m.numVertices(), kPoseFeatures);
  for (Eigen::Index i = 0; i < m.poseDirs.size(); ++i) m.poseDirs.data()[i] = n(rng);
  const std::vector<int> subset = everyKth(m.numVertices(), 211);
  auto ctx = std::make_shared<BodyOpContext>(m, BodyOpConfig{subset, false});
  Batch x = randomBatch(1, 9);
  {  // values
    Tape tape;
    Var y = bodyPoints(tape, ctx, tape.constant(x.t), tape.constant(x.r), tape.constant(x.pose),
                       tape.constant(x.hands), tape.constant(x.beta)).vertices;
    BodyWorkspace ws = makeWorkspace(m);
    bodyForward(m, rowParams(x, 0), ws);
    double err = 0;
    for (size_t i = 0; i < subset.size(); ++i)
      for (int a = 0; a < 3; ++a) err = std::max(err, double(std::abs(y.value().ptr()[3 * i + a] - ws.vertices(subset[i], a))));
    BOOST_TEST(err < 1e-5);
  }
  ParamStore ps;
  Parameter& R = ps.add("r", x.r.shape);
  R.value = x.r;
  Parameter& P = ps.add("pose", x.pose.shape);
  P.value = x.pose;
  gc::Tol tol;
  tol.h = 2e-3f;
  tol.atol = 1e-2;
  tol.rtol = 2e-2;
  double worst = gc::check("body_points correctives", {&R, &P}, [&](Tape& t) {
    return bodyPoints(t, ctx, t.constant(x.t), t.param(R), t.param(P), t.constant(x.hands), t.constant(x.beta)).points;
  }, tol);
  BOOST_TEST(worst <= 1.0);
}

BOOST_AUTO_TEST_CASE(body_points_bad_input) {
  const BodyModel& m = mannequin();
  BOOST_CHECK_THROW(BodyOpContext(m, BodyOpConfig{{m.numVertices()}, false}), lm::Error);
  auto ctx = std::make_shared<BodyOpContext>(m, BodyOpConfig{{0, 1}, false});
  Batch x = randomBatch(2, 1);
  Tape tape;
  Var t = tape.constant(x.t), r = tape.constant(x.r), p = tape.constant(x.pose), h = tape.constant(x.hands);
  BOOST_CHECK_THROW(bodyPoints(tape, ctx, t, r, tape.constant(Tensor(Shape{2, 125})), h), lm::Error);
  BOOST_CHECK_THROW(bodyPoints(tape, ctx, t, r, p, h, tape.constant(Tensor::zeros(Shape{3, 10}))), lm::Error);
  Tensor bad = x.t;
  bad.ptr()[4] = std::nanf("");
  BOOST_CHECK_THROW(bodyPoints(tape, ctx, tape.constant(bad), r, p, h), lm::Error);
  BOOST_CHECK_NO_THROW(bodyPoints(tape, ctx, t, r, p, h));  // β none = 0
}

BOOST_AUTO_TEST_CASE(sdf_distance_gradient) {
  Scene s = boxScene(Vec3(-0.3f, 0.0f, -0.2f), Vec3(0.3f, 0.4f, 0.25f));
  SdfOptions so;
  so.voxel = 0.02f;
  so.threads = 1;
  SceneSDF sdf = SceneSDF::build(s, so);
  // Points well inside trilinear cells (cell corners are voxel centres), so ±h does not cross a
  // cell face where the trilinear gradient jumps.
  Rng rng(4);
  Tensor x(Shape{2, 12, 3});
  for (int i = 0; i < 24; ++i)
    for (int a = 0; a < 3; ++a) {
      const float span = a == 1 ? 0.6f : 0.8f;
      const float c = (a == 1 ? -0.05f : -0.4f) + rng.uniform(0.f, span);
      const int cell = int(std::floor((c - sdf.origin()[a]) / so.voxel - 0.5f));
      x.ptr()[3 * i + a] = sdf.origin()[a] + (cell + 1.0f + rng.uniform(-0.35f, 0.35f)) * so.voxel;
    }
  ParamStore ps;
  Parameter& X = ps.add("points", x.shape);
  X.value = x;
  {
    Tape t;
    Var d = sdfDistance(t, sdf, t.param(X));
    BOOST_TEST((d.shape() == Shape{2, 12}));
    int inside = 0;
    for (int i = 0; i < 24; ++i) {
      BOOST_TEST(d.value().ptr()[i] == sdf.distance(Eigen::Map<const Vec3>(x.ptr() + 3 * i)));
      inside += d.value().ptr()[i] < 0;
    }
    BOOST_TEST(inside > 0);
    BOOST_TEST(inside < 24);
  }
  gc::Tol tol;
  tol.h = 1e-3f;
  tol.atol = 1e-3;
  tol.rtol = 1e-2;
  BOOST_TEST(gc::check("sdf_distance", {&X}, [&](Tape& t) { return sdfDistance(t, sdf, t.param(X)); }, tol) <= 1.0);
  Tensor bad = x;
  bad.ptr()[7] = std::nanf("");
  Tape t;
  BOOST_CHECK_THROW(sdfDistance(t, sdf, t.constant(bad)), lm::Error);
  BOOST_CHECK_THROW(sdfDistance(t, sdf, t.constant(Tensor(Shape{4, 2}))), lm::Error);
}

BOOST_AUTO_TEST_CASE(contact_distance_gradient) {
  Scene s = boxScene(Vec3(-0.3f, 0.0f, -0.2f), Vec3(0.3f, 0.4f, 0.25f));
  ContactOptions co;
  co.spacing = 0.05f;
  co.threads = 1;
  ContactIndex index = ContactIndex::build(s, co);
  Rng rng(8);
  Tensor x(Shape{3, 5, 3});
  rng.fillUniform(x, -0.6f, 0.7f);
  ParamStore ps;
  Parameter& X = ps.add("points", x.shape);
  X.value = x;
  {
    Tape t;
    Var d = contactDistance(t, index, t.param(X));
    BOOST_TEST((d.shape() == Shape{3, 5}));
    for (int i = 0; i < 15; ++i)
      BOOST_TEST(d.value().ptr()[i] == index.nearest(Eigen::Map<const Vec3>(x.ptr() + 3 * i)).distance);
  }
  // Small step: the nearest sample must not change between the ±h probes.
  gc::Tol tol;
  tol.h = 1e-4f;
  tol.atol = 2e-3;
  tol.rtol = 1e-2;
  BOOST_TEST(gc::check("contact_distance", {&X}, [&](Tape& t) { return contactDistance(t, index, t.param(X)); },
                       tol) <= 1.0);
}

BOOST_AUTO_TEST_CASE(header_example_penetration_loss) {
  // The usage example of body_ops.h: prior latent → pose → body → SDF → penetration loss.
  const BodyModel& model = mannequin();
  PosePrior prior;
  prior.load(std::string(LM_SOURCE_DIR) + "/models/pose_prior.safetensors");
  Scene scene = boxScene(Vec3(-0.5f, 0.0f, 0.0f), Vec3(0.5f, 1.0f, 0.6f));  // cuts the body's front half
  SdfOptions so;
  so.threads = 1;
  SceneSDF sdf = SceneSDF::build(scene, so);
  const int B = 2;
  ParamStore ps;
  Parameter &T = ps.add("t", Shape{B, 3}), &R = ps.add("r", Shape{B, 6}), &H = ps.add("h", Shape{B, 24}),
            &Z = ps.add("z", Shape{B, 32});
  for (int b = 0; b < B; ++b) R.value.data.row(b) << 1, 0, 0, 1, 0, 0;
  Tensor betas = Tensor::zeros(Shape{B, 10});
  auto body = std::make_shared<lm::BodyOpContext>(model, lm::BodyOpConfig{everyKth(model.numVertices(), 10), true});
  lm::nn::Tape tape;
  Var t = tape.param(T), r = tape.param(R), h = tape.param(H);
  Var pose6 = prior.decode(tape, tape.param(Z));
  lm::BodyOutput out = lm::bodyPoints(tape, body, t, r, pose6, h, tape.constant(betas));
  Var d = lm::sdfDistance(tape, sdf, out.vertices);
  Var loss = lm::nn::mean(lm::nn::relu(lm::nn::scale(d, -1.f)));
  tape.backward(loss);
  BOOST_TEST(loss.value().item() > 0.f);
  BOOST_TEST(T.grad.ptr()[2] > 0.f);  // moving back (−z) leaves the box: dL/dt_z > 0
  BOOST_TEST(Z.grad.data.norm() > 0.f);
  BOOST_TEST((out.joints.shape() == Shape{B, kJoints, 3}));
}
