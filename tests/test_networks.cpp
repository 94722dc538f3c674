// The learned stages: box SDF values and gradients, the linear-interpolation baseline, tiny
// training runs of RouteNet / PoseNet / BaseNet / SubgoalCVAE (both variants) that must lower
// the loss, data-parallel gradients equal to single-replica ones, weight round trips and
// per-seed deterministic inference. Synthetic in-memory data: no ../shared needed.
#define BOOST_TEST_MODULE networks
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <Eigen/Geometry>

#include "longmotion/mannequin.h"
#include "longmotion/nn/ops.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/rotations.h"
#include "longmotion/training.h"

using namespace lm;

namespace {

const BodyModel& body() {
  static const BodyModel m = buildMannequin();
  return m;
}

// Walk-like synthetic segments: the pelvis moves forward with a bob, heading turns a little,
// the latent oscillates; one floor box and a stool per recipe.
TrainingData syntheticData(int segments, int subgoals) {
  TrainingData d;
  d.source = "synthetic";
  d.pairings = 1;
  d.points = 64;
  nn::Rng rng(3);
  SceneRecipe r;
  RecipeObject floor;
  floor.type = "floor";
  floor.dims = Vec3(6, 0.1f, 6);
  floor.pos = Vec3(0, -0.1f, 0);
  RecipeObject stool;
  stool.type = "stool";
  stool.dims = Vec3(0.4f, 0.45f, 0.4f);
  stool.pos = Vec3(0, 0, -0.1f);
  r.objects = {floor, stool};
  d.recipeBoxes.push_back(recipeBoxes(r));
  for (int s = 0; s < segments; ++s) {
    SegmentSample x;
    const float speed = 0.6f + 0.1f * (s % 5), turn = 0.2f * ((s % 3) - 1), phase = 0.3f * s;
    for (int f = 0; f < kSegmentFrames; ++f) {
      const float u = float(f) / 30.f;
      BodyVec b = BodyVec::Zero();
      b[0] = 0.05f * std::sin(3 * u + phase);
      b[1] = 0.05f * std::sin(6 * u + phase);
      b[2] = speed * u;
      matrixToRot6d<float>(rotationY<float>(turn * u), b.data() + 3);
      for (int k = 0; k < kPoseLatent; ++k) b[9 + k] = 0.5f * std::sin(6 * u + phase + k);
      x.frames.push_back(b);
    }
    x.beta.setZero();
    x.split = s % 4 == 3 ? Split::Validation : Split::Train;
    x.recipes = {0};
    x.pointOffset = {int(d.segmentPoints.size())};
    for (int p = 0; p < d.points * 3; ++p) d.segmentPoints.push_back(rng.uniform(-1.5f, 1.5f));
    d.segments.push_back(x);
  }
  for (int g = 0; g < subgoals; ++g) {
    SubgoalSample x;
    x.body = BodyVec::Zero();
    x.body[1] = g % 2 ? -0.45f : 0.f;  // half "seated" lower
    matrixToRot6d<float>(rotationY<float>(0.3f * g), x.body.data() + 3);
    for (int k = 0; k < kPoseLatent; ++k) x.body[9 + k] = g % 2 ? 0.8f : -0.2f;
    x.beta.setZero();
    x.state = g % 2 ? BodyState::Seated : BodyState::Standing;
    x.split = g % 4 == 3 ? Split::Validation : Split::Train;
    x.recipes = {0};
    x.pointOffset = {int(d.subgoalPoints.size())};
    for (int p = 0; p < d.points * 3; ++p) d.subgoalPoints.push_back(rng.uniform(-1.5f, 1.5f));
    d.subgoals.push_back(x);
  }
  return d;
}

template <class F>
std::pair<double, double> trainFew(nn::ParamStore& ps, int steps, float lr, F loss) {
  nn::Adam adam(ps, nn::AdamOptions{lr});
  double first = 0, last = 0;
  const int w = std::max(1, steps / 10);  // average the first and last tenth (noisy losses)
  for (int s = 0; s < steps; ++s) {
    adam.zeroGrad();
    nn::Tape t;
    nn::Var l = loss(t);
    t.backward(l);
    adam.step();
    if (s < w) first += l.value().item() / w;
    if (s >= steps - w) last += l.value().item() / w;
  }
  return {first, last};
}

}  // namespace

BOOST_AUTO_TEST_CASE(box_sdf_values_and_gradient) {
  OrientedBox b;
  b.center = Vec3(1, 0.5f, 0);
  b.half = Vec3(0.5f, 0.5f, 0.25f);
  b.headingDeg = 90;  // box x axis → world −z... (rotationY(90°) maps +x to −z)
  // centre: inside by the smallest half extent
  BOOST_TEST(boxSdf(b, b.center) == -0.25f, boost::test_tools::tolerance(1e-6f));
  // 0.3 m above the top face
  BOOST_TEST(boxSdf(b, Vec3(1, 1.3f, 0)) == 0.3f, boost::test_tools::tolerance(1e-5f));
  // turned: the 0.25 half extent lies along world x now
  BOOST_TEST(boxSdf(b, Vec3(1.35f, 0.5f, 0)) == 0.1f, boost::test_tools::tolerance(1e-5f));
  // gradients match central differences at random points
  nn::Rng rng(1);
  for (int i = 0; i < 200; ++i) {
    Vec3 p(rng.uniform(0, 2), rng.uniform(-0.5f, 1.5f), rng.uniform(-1, 1));
    Vec3 g;
    boxSdf(b, p, &g);
    for (int k = 0; k < 3; ++k) {
      Vec3 a = p, c = p;
      a[k] += 1e-3f, c[k] -= 1e-3f;
      const float fd = (boxSdf(b, a) - boxSdf(b, c)) / 2e-3f;
      BOOST_TEST(std::abs(fd - g[k]) < 2e-2f);
    }
  }
  // union is the min; op gradient flows per row
  std::vector<std::vector<OrientedBox>> boxes = {{b}, {}};
  nn::Tape t;
  nn::Tensor pts = nn::Tensor::from(nn::Shape{2, 1, 3}, {1, 1.3f, 0, 5, 5, 5});
  nn::Var x = t.input(pts);
  nn::Var y = boxSdfOp(t, x, boxes);
  t.backward(nn::sum(y));
  BOOST_TEST(y.value().ptr()[0] == 0.3f, boost::test_tools::tolerance(1e-5f));
  BOOST_TEST(t.grad(x).ptr()[1] == 1.f, boost::test_tools::tolerance(1e-5f));
  BOOST_TEST(t.grad(x).ptr()[4] == 0.f);  // no boxes: no pull
}

BOOST_AUTO_TEST_CASE(recipe_boxes_match_recipe_scene) {
  SceneRecipe r;
  RecipeObject chair;
  chair.type = "chair";
  chair.dims = Vec3(0.5f, 0.45f, 0.5f);
  chair.pos = Vec3(1, 0, 2);
  chair.headingDeg = 30;
  chair.backHeight = 0.4f;
  r.objects = {chair};
  const auto boxes = recipeBoxes(r);
  BOOST_TEST_REQUIRE(boxes.size() == 2u);
  const Scene s = recipeScene(r, "chair");
  // every scene vertex lies on the surface of the union
  for (int v = 0; v < s.vertices.rows(); ++v)
    BOOST_TEST(std::abs(boxUnionSdf(boxes, s.vertices.row(v).transpose())) < 1e-4f);
  BOOST_TEST(boxes[0].seat);
  BOOST_TEST(!boxes[1].seat);
  // the JSON form gives the same boxes
  const auto again = recipeBoxesFromJson(recipeToJson(r));
  BOOST_TEST((again[1].center - boxes[1].center).norm() < 1e-5f);
}

BOOST_AUTO_TEST_CASE(interpolation_endpoints_and_slerp) {
  BodyVec a = BodyVec::Zero(), b = BodyVec::Zero();
  matrixToRot6d<float>(rotationY<float>(0.f), a.data() + 3);
  matrixToRot6d<float>(rotationY<float>(1.2f), b.data() + 3);
  b[2] = 1.22f;
  b[9] = 2.f;
  std::vector<BodyVec> mid;
  interpolateSegment(a, b, mid);
  BOOST_TEST_REQUIRE(mid.size() == 60u);
  for (int k = 1; k <= 60; ++k) {
    const float s = k / 61.f;
    BOOST_TEST(mid[size_t(k - 1)][2] == 1.22f * s, boost::test_tools::tolerance(1e-5f));
    BOOST_TEST(mid[size_t(k - 1)][9] == 2.f * s, boost::test_tools::tolerance(1e-5f));
    const float h = headingOf<float>(rot6dToMatrix<float>(mid[size_t(k - 1)].data() + 3));
    BOOST_TEST(h == 1.2f * s, boost::test_tools::tolerance(1e-4f));  // constant angular speed
  }
}

BOOST_AUTO_TEST_CASE(canonical_world_round_trip) {
  BodyWorkspace ws = makeWorkspace(body());
  const Vec3 rest = restPelvis(body(), Eigen::Matrix<float, kBetas, 1>::Zero(), ws);
  BodyVec b = BodyVec::Random();
  matrixToRot6d<float>(rotationY<float>(0.7f) * Eigen::AngleAxisf(0.2f, Vec3::UnitX()).toRotationMatrix(), b.data() + 3);
  CanonicalFrame f;
  f.origin = Vec3(2, 0, -1);
  f.headingDeg = 130;
  const BodyVec back = bodyVecToCanonical(bodyVecToWorld(b, f, rest), f, rest);
  BOOST_TEST((back - b).norm() < 1e-5f);
}

BOOST_AUTO_TEST_CASE(tiny_training_lowers_the_loss) {
  const TrainingData d = syntheticData(12, 8);
  const auto idx = d.segmentIndices(Split::Train);
  for (NetVariant v : {NetVariant::Ours, NetVariant::Paper}) {
    NetConfig c;
    c.variant = v;
    c.points = 32;
    c.channels = 32;
    c.blocks = 2;
    BatchOptions bo;
    bo.points = 32;
    SegmentBatch b;
    makeSegmentBatch(d, idx, body(), bo, nullptr, b);
    RouteNet route(c, 1);
    auto r = trainFew(route.params(), 60, 2e-3f, [&](nn::Tape& t) { return routeLoss(t, route, b); });
    BOOST_TEST_MESSAGE(netVariantName(v) << " route loss " << r.first << " -> " << r.second);
    BOOST_TEST(r.second < 0.5 * r.first);
    nn::Tape t0;
    const nn::Tensor routeOut = route.forward(t0, b).value();
    PoseNet pose(c, 2);
    auto p = trainFew(pose.params(), 150, 3e-3f, [&](nn::Tape& t) { return poseLoss(t, pose, b, routeOut); });
    BOOST_TEST_MESSAGE(netVariantName(v) << " pose loss " << p.first << " -> " << p.second);
    BOOST_TEST(p.second < 0.75 * p.first);
    BaseNet base(c, 3);
    auto q = trainFew(base.params(), 150, 3e-3f, [&](nn::Tape& t) { return baseLoss(t, base, b); });
    BOOST_TEST(q.second < 0.75 * q.first);
  }
}

BOOST_AUTO_TEST_CASE(segment_joint_term_values_gradient_and_training) {
  const TrainingData d = syntheticData(4, 0);
  const auto idx = d.segmentIndices(Split::Train);
  BatchOptions bo;
  bo.points = 32;
  SegmentBatch b;
  makeSegmentBatch(d, idx, body(), bo, nullptr, b);
  PosePrior prior(5);
  prior.load(std::string(LM_SOURCE_DIR) + "/models/pose_prior.safetensors");
  auto ctx = segmentJointContext(body());
  auto err = [&](const nn::Tensor& bodies) {
    nn::Tape t;
    return double(segmentJointError(t, t.constant(bodies), b, prior, ctx).value().item());
  };
  // the targets themselves: 0 (up to the ε of √(|Δ|² + ε²)); every frame moved 10 cm: 0.1 m
  BOOST_TEST(err(b.target) < 2e-4);
  nn::Tensor moved = b.target;
  for (int r = 0; r < moved.shape.rows() / 60 * 60; ++r) moved.ptr()[size_t(r) * kBodyVec + 0] += 0.1f;
  BOOST_TEST(err(moved) == 0.1, boost::test_tools::tolerance(1e-3));
  // gradient of the joint error against central differences in a few inputs of the interpolation
  nn::Tape t;
  nn::Var x = t.input(b.interp);
  t.backward(segmentJointError(t, x, b, prior, ctx));
  const nn::Tensor g = t.grad(x);
  for (int e : {0, 1, 2, 4, 7, 9 + 3, 9 + 20, 65 * 30 + 5, 65 * 61 + 10}) {
    nn::Tensor a = b.interp, c = b.interp;
    a.ptr()[e] += 1e-3f, c.ptr()[e] -= 1e-3f;
    const double fd = (err(a) - err(c)) / 2e-3;
    BOOST_TEST(std::abs(fd - g.ptr()[e]) < 2e-3 * std::max(1.0, std::abs(fd)) + 2e-5, "input " << e << ": fd " << fd << " vs " << g.ptr()[e]);
  }
  // with the term, a tiny PoseNet still learns and its joint error falls
  NetConfig c;
  c.points = 32, c.channels = 32, c.blocks = 2;
  RouteNet route(c, 1);
  nn::Tape t0;
  const nn::Tensor routeOut = route.forward(t0, b).value();
  PoseNet pose(c, 2);
  SegmentJointTerm jt{&prior, ctx, 1.f};
  auto jointOf = [&]() {
    nn::Tape tt;
    nn::Var r = tt.constant(routeOut);
    return double(segmentJointError(tt, nn::concat({r, pose.forward(tt, b, r)}, 2), b, prior, ctx).value().item());
  };
  const double j0 = jointOf();
  auto p = trainFew(pose.params(), 60, 3e-3f, [&](nn::Tape& tt) { return poseLoss(tt, pose, b, routeOut, &jt); });
  BOOST_TEST(p.second < 0.8 * p.first);
  BOOST_TEST(jointOf() < j0);
}

BOOST_AUTO_TEST_CASE(recon_metrics_zero_for_the_truth_and_scene_terms_follow_the_boxes) {
  const TrainingData d = syntheticData(3, 0);
  BatchOptions bo;
  bo.points = 32;
  SegmentBatch b;
  makeSegmentBatch(d, {0, 1, 2}, body(), bo, nullptr, b);
  BOOST_TEST(b.boxes.size() == 3u);
  BOOST_TEST(!b.boxes[0].empty());  // the recipe's boxes travel with the batch
  PosePrior prior(5);
  prior.load(std::string(LM_SOURCE_DIR) + "/models/pose_prior.safetensors");
  auto run = [&](const nn::Tensor& pred) {
    ReconMetrics m;
    accumulateRecon(body(), prior, b, pred, m);
    finishRecon(m);
    return m;
  };
  const ReconMetrics exact = run(b.target);
  BOOST_TEST(exact.segments == 3);
  BOOST_TEST(exact.mpjpeMm < 1e-3);
  BOOST_TEST(exact.l1t < 1e-6);
  // every frame 10 cm to the side: MPJPE and MPVPE 100 mm, L1 t ×100 = 10 / 3
  nn::Tensor moved = b.target;
  for (int r = 0; r < moved.shape.rows(); ++r) moved.ptr()[size_t(r) * kBodyVec + 0] += 0.1f;
  const ReconMetrics m10 = run(moved);
  BOOST_TEST(m10.mpjpeMm == 100.0, boost::test_tools::tolerance(1e-3));
  BOOST_TEST(m10.mpvpeMm == 100.0, boost::test_tools::tolerance(1e-3));
  BOOST_TEST(m10.l1t == 10.0 / 3, boost::test_tools::tolerance(1e-3));
  BOOST_TEST(m10.v2vMm < 1e-3);  // a constant offset does not change the per-frame displacement
  // scene terms: one box around everything → every vertex inside; one far away → none
  OrientedBox all;
  all.half = Vec3(50, 50, 50);
  for (auto& bx : b.boxes) bx = {all};
  const ReconMetrics in = run(b.target);
  BOOST_TEST(in.insidePct == 100.0, boost::test_tools::tolerance(1e-6));
  BOOST_TEST(in.deepestMm > 45000.0);
  OrientedBox far = all;
  far.center = Vec3(500, 0, 0);
  far.half = Vec3(1, 1, 1);
  for (auto& bx : b.boxes) bx = {far};
  nn::Tensor lifted = b.target;  // 5 m above the floor, which counts as scene too
  for (int r = 0; r < lifted.shape.rows(); ++r) lifted.ptr()[size_t(r) * kBodyVec + 1] += 5.f;
  const ReconMetrics out = run(lifted);
  BOOST_TEST(out.insidePct == 0.0);
  BOOST_TEST(out.deepestMm == 0.0);
}

BOOST_AUTO_TEST_CASE(scene_probes_read_the_floor_and_turn_with_the_body) {
  const Vec3 rest(0, 0.9f, 0);
  auto frames = [](float heading, const Vec3& t) {
    std::vector<float> v(size_t(kSegT) * kBodyVec, 0.f);
    for (int k = 0; k < kSegT; ++k) {
      float* f = v.data() + size_t(k) * kBodyVec;
      f[0] = t.x(), f[1] = t.y(), f[2] = t.z();
      matrixToRot6d<float>(rotationY<float>(heading), f + 3);
    }
    return v;
  };
  std::vector<float> out(size_t(kSegT) * kSceneProbes);
  // the floor alone: a probe is its height above the floor, clamped to [-0.2, 0.5] m, / 0.25
  sceneProbeFeatures(frames(0.3f, Vec3::Zero()).data(), rest, [](const Vec3& p) { return p.y(); }, out.data());
  const float expect[4] = {0.1f / 0.25f, 0.45f / 0.25f, 2.f, 2.f};  // pelvis 0.9 m: heights 0.1, 0.45, 0.75, 1.1
  for (int k : {0, 59})
    for (int q = 0; q < kSceneProbes; ++q) BOOST_TEST(out[size_t(k) * kSceneProbes + q] == expect[q / 12], boost::test_tools::tolerance(1e-5f));
  // NaN reads as free space
  sceneProbeFeatures(frames(0.f, Vec3::Zero()).data(), rest, [](const Vec3&) { return std::nanf(""); }, out.data());
  BOOST_TEST(out[0] == 2.f);
  sceneProbeFeatures(frames(0.3f, Vec3::Zero()).data(), rest, [](const Vec3& p) { return p.y(); }, out.data());  // floor only again: the reference below
  // a box 0.4 m in front of the pelvis: the same probe values whatever the heading, box turned alike
  auto withBox = [&](float h) {
    OrientedBox b;
    b.center = rest + rotationY<float>(h) * Vec3(0.1f, -0.5f, 0.4f);
    b.half = Vec3(0.3f, 0.25f, 0.1f);
    b.headingDeg = h * 180.f / 3.14159265358979f;
    std::vector<OrientedBox> boxes{b};
    std::vector<float> o(size_t(kSegT) * kSceneProbes);
    sceneProbeFeatures(frames(h, Vec3::Zero()).data(), rest, [&](const Vec3& p) { return recipeSceneSdf(boxes, p); }, o.data());
    return o;
  };
  const auto a = withBox(0.f), c = withBox(2.1f);
  double worst = 0, spread = 0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, double(std::abs(a[i] - c[i])));
  for (int q = 0; q < kSceneProbes; ++q) spread = std::max(spread, double(std::abs(a[size_t(q)] - out[size_t(q)])));
  BOOST_TEST(worst < 1e-4);
  BOOST_TEST(spread > 0.5);  // the box shows: some probe is inside it or right next to it
  // the probe points themselves: heading 0 = forward +Z, lateral +X
  const Vec3 p0 = sceneProbePoint(Vec3(1, 0.9f, 2), 0.f, 2 + 3 * 3);  // lateral +0.25, forward +0.5, height -0.8
  BOOST_TEST((p0 - Vec3(1.25f, 0.1f, 2.5f)).norm() < 1e-6f);
  const Vec3 p1 = sceneProbePoint(Vec3(0, 0.9f, 0), 1.57079632679f, 3 * 3 + 1);  // facing +X: forward 0.5 → +X
  BOOST_TEST((p1 - Vec3(0.5f, 0.1f, 0)).norm() < 1e-6f);
}

BOOST_AUTO_TEST_CASE(segment_networks_with_probes_read_them_and_refuse_a_batch_without) {
  const TrainingData d = syntheticData(2, 0);
  BatchOptions bo;
  bo.points = 32;
  SegmentBatch b;
  makeSegmentBatch(d, {0, 1}, body(), bo, nullptr, b);
  BOOST_TEST(b.probes.shape == nn::Shape({2, kSegT, kSceneProbes}));
  NetConfig c;
  c.points = 32, c.channels = 16, c.blocks = 1, c.probes = true;
  BOOST_TEST(NetConfig::fromJson(c.toJson(), "t").probes);
  NetConfig plain = c;
  plain.probes = false;
  BOOST_TEST(!NetConfig::fromJson(plain.toJson(), "t").probes);
  BOOST_TEST(plain.toJson().find("scene_probes") == std::string::npos);  // old files keep their bytes
  RouteNet route(c, 1);
  PoseNet pose(c, 2);
  const nn::Tensor y0 = predictSegments(route, pose, b);
  SegmentBatch moved = b;
  for (int i = 0; i < int(moved.probes.numel()); ++i) moved.probes.ptr()[i] += 0.5f;
  const nn::Tensor y1 = predictSegments(route, pose, moved);
  double diff = 0;
  for (int i = 0; i < int(y0.numel()); ++i) diff = std::max(diff, double(std::abs(y0.ptr()[i] - y1.ptr()[i])));
  BOOST_TEST(diff > 1e-5);
  SegmentBatch none = b;
  none.probes = nn::Tensor();
  BOOST_CHECK_THROW(predictSegments(route, pose, none), lm::Error);
  // a network without probes ignores them
  RouteNet r2(plain, 1);
  PoseNet p2(plain, 2);
  const nn::Tensor z0 = predictSegments(r2, p2, b), z1 = predictSegments(r2, p2, moved);
  BOOST_TEST(z0.data.isApprox(z1.data, 0.f));
}

BOOST_AUTO_TEST_CASE(ours_starts_at_linear_interpolation) {
  // the residual head is small at initialization: the untrained net is close to the baseline
  const TrainingData d = syntheticData(4, 0);
  BatchOptions bo;
  bo.points = 32;
  SegmentBatch b;
  makeSegmentBatch(d, {0, 1, 2, 3}, body(), bo, nullptr, b);
  NetConfig c;
  c.points = 32;
  RouteNet route(c, 1);
  nn::Tape t;
  const nn::Tensor y = route.forward(t, b).value();
  double dev = 0;
  for (int i = 0; i < b.size() * kSegT; ++i)
    for (int k = 0; k < kRouteDim; ++k) dev = std::max(dev, double(std::abs(y.data(i, k) - b.interp.data(i, k))));
  BOOST_TEST(dev < 0.5);
  BOOST_TEST(dev > 0.0);
}

BOOST_AUTO_TEST_CASE(segment_inference_in_chunks_matches_one_row_at_a_time) {
  // predictSegments runs a long request's segments a few at a time: each row's result must be
  // the one it gets alone (rows do not interact), and the rows come back in order.
  const TrainingData d = syntheticData(9, 0);
  BatchOptions bo;
  bo.points = 32;
  SegmentBatch b;
  std::vector<int> all(9);
  for (int i = 0; i < 9; ++i) all[i] = i;
  makeSegmentBatch(d, all, body(), bo, nullptr, b);
  NetConfig c;
  c.points = 32;
  RouteNet route(c, 1);
  PoseNet pose(c, 2);
  const nn::Tensor y = predictSegments(route, pose, b);
  BOOST_TEST(y.shape == nn::Shape({9, kSegT, kBodyVec}));
  double worst = 0, spread = 0;
  for (int i = 0; i < 9; ++i) {
    SegmentBatch one;
    makeSegmentBatch(d, {i}, body(), bo, nullptr, one);
    const nn::Tensor yi = predictSegments(route, pose, one);
    const std::size_t per = std::size_t(kSegT) * kBodyVec;
    for (std::size_t k = 0; k < per; ++k) {
      worst = std::max(worst, double(std::abs(y.ptr()[per * i + k] - yi.ptr()[k])));
      if (i > 0) spread = std::max(spread, double(std::abs(y.ptr()[per * i + k] - y.ptr()[k])));
    }
  }
  BOOST_TEST(worst < 1e-5, "chunked vs single-row inference differ by " << worst);
  BOOST_TEST(spread > 1e-3);  // the rows are different segments (an order mix-up would show)
}

BOOST_AUTO_TEST_CASE(cvae_training_with_body_and_scene_terms) {
  const TrainingData d = syntheticData(0, 8);
  const auto idx = d.subgoalIndices(Split::Train);
  PosePrior prior(5);
  prior.load(std::string(LM_SOURCE_DIR) + "/models/pose_prior.safetensors");
  auto ctx = std::make_shared<BodyOpContext>(body(), BodyOpConfig{cvaeVertexSubset(body(), 64), false});
  for (NetVariant v : {NetVariant::Ours, NetVariant::Paper}) {
    NetConfig c;
    c.variant = v;
    c.points = 32;
    c.channels = 32;
    SubgoalBatch b;
    BatchOptions bo;
    bo.points = 32;
    makeSubgoalBatch(d, idx, body(), bo, nullptr, b);
    SubgoalCVAE net(c, 4);
    CvaeLossWeights w;
    w.kl = 0.01f;
    nn::Rng rng(9);
    double pen0 = -1;
    auto r = trainFew(net.params(), 100, 1e-3f, [&](nn::Tape& t) {
      CvaeLossParts p = cvaeLoss(t, net, b, prior, ctx, w, rng);
      if (pen0 < 0) pen0 = p.penetration.value().item();
      BOOST_TEST(std::isfinite(p.contact.value().item()));
      return p.total;
    });
    BOOST_TEST_MESSAGE(netVariantName(v) << " cvae loss " << r.first << " -> " << r.second);
    BOOST_TEST(r.second < 0.85 * r.first);
    // sampling is deterministic per seed and differs across seeds
    nn::Rng s1(42), s2(42), s3(43);
    const nn::Tensor a = sampleSubgoals(net, b, &s1), a2 = sampleSubgoals(net, b, &s2), a3 = sampleSubgoals(net, b, &s3);
    BOOST_TEST((a.data - a2.data).cwiseAbs().maxCoeff() == 0.f);
    BOOST_TEST((a.data - a3.data).cwiseAbs().maxCoeff() > 0.f);
  }
}

BOOST_AUTO_TEST_CASE(parallel_step_equals_single_replica) {
  const TrainingData d = syntheticData(8, 0);
  const auto idx = d.segmentIndices(Split::Train);
  NetConfig c;
  c.points = 32;
  c.channels = 16;
  c.blocks = 2;
  BatchOptions bo;
  bo.points = 32;
  RouteNet a(c, 1), b1(c, 1), b2(c, 1);
  auto lossOn = [&](RouteNet& net, int first, int count) {
    SegmentBatch b;
    makeSegmentBatch(d, std::vector<int>(idx.begin() + first, idx.begin() + first + count), body(), bo, nullptr, b);
    nn::Tape t;
    nn::Var l = routeLoss(t, net, b);
    t.backward(l);
    return double(l.value().item());
  };
  const int B = int(idx.size());
  a.params().zeroGrad();
  const double l1 = parallelStep({&a.params()}, B, [&](int, int f, int n) { return lossOn(a, f, n); });
  RouteNet* nets[2] = {&b1, &b2};
  const double l2 = parallelStep({&b1.params(), &b2.params()}, B, [&](int r, int f, int n) { return lossOn(*nets[r], f, n); });
  BOOST_TEST(l1 == l2, boost::test_tools::tolerance(1e-5));
  for (size_t i = 0; i < a.params().all().size(); ++i) {
    const auto& g1 = a.params().all()[i]->grad.data;
    const auto& g2 = b1.params().all()[i]->grad.data;
    BOOST_TEST((g1 - g2).cwiseAbs().maxCoeff() <= 1e-5f + 1e-3f * g1.cwiseAbs().maxCoeff());
  }
}

BOOST_AUTO_TEST_CASE(weights_round_trip) {
  NetConfig c;
  c.points = 32;
  c.channels = 24;
  c.useScene = false;
  RouteNet a(c, 7);
  const std::string path = std::string(LM_BINARY_DIR) + "/net_roundtrip.safetensors";
  saveNet(a.params(), c, "route", path, nn::Dtype::F32);
  std::ifstream f(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), {});
  const NetConfig c2 = loadNetConfig(bytes, "route", path);
  BOOST_TEST(c2.toJson() == c.toJson());
  RouteNet b(c2, 99);
  nn::decodeParams(b.params(), bytes, path);
  const TrainingData d = syntheticData(2, 0);
  BatchOptions bo;
  bo.points = 32;
  SegmentBatch batch;
  makeSegmentBatch(d, {0, 1}, body(), bo, nullptr, batch);
  nn::Tape t1, t2;
  BOOST_TEST((a.forward(t1, batch).value().data - b.forward(t2, batch).value().data).cwiseAbs().maxCoeff() == 0.f);
  BOOST_CHECK_THROW(loadNetConfig(bytes, "pose", path), Error);
}

// An ensemble file: member files packed under "m<k>/", loaded back member by member with the same
// weights; the ensemble's prediction is the mean of the pairs'; bad packs are refused.
BOOST_AUTO_TEST_CASE(ensemble_members_pack_load_and_average) {
  NetConfig c;
  c.points = 32;
  c.channels = 24;
  c.useScene = false;
  RouteNet r0(c, 3), r1(c, 4);
  PoseNet p0(c, 5), p1(c, 6);
  const std::string dir = std::string(LM_BINARY_DIR) + "/";
  saveNet(r0.params(), c, "route", dir + "ens_r0.safetensors", nn::Dtype::F32);
  saveNet(r1.params(), c, "route", dir + "ens_r1.safetensors", nn::Dtype::F32);
  saveNet(p0.params(), c, "pose", dir + "ens_p0.safetensors", nn::Dtype::F32);
  saveNet(p1.params(), c, "pose", dir + "ens_p1.safetensors", nn::Dtype::F32);
  packNetMembers({dir + "ens_r0.safetensors", dir + "ens_r1.safetensors"}, dir + "ens_route.safetensors", nn::Dtype::F32);
  packNetMembers({dir + "ens_p0.safetensors", dir + "ens_p1.safetensors"}, dir + "ens_pose.safetensors");  // Q8, the default
  const std::string rb = readNetFile(dir + "ens_route.safetensors");
  BOOST_TEST(netMemberCount(rb, "route") == 2);
  BOOST_TEST(netMemberCount(readNetFile(dir + "ens_r0.safetensors"), "r0") == 1);
  auto routes = netMembersFromBytes<RouteNet>(rb, "route", "route");
  auto poses = loadNetMembersIfExists<PoseNet>(dir + "ens_pose.safetensors", "pose");
  BOOST_TEST_REQUIRE(routes.size() == 2u);
  BOOST_TEST_REQUIRE(poses.size() == 2u);
  // F32 route members: each member equals its own file loaded alone
  auto alone = loadNetIfExists<RouteNet>(dir + "ens_r1.safetensors", "route");
  for (size_t i = 0; i < alone->params().all().size(); ++i)
    BOOST_TEST((alone->params().all()[i]->value.data - routes[1]->params().all()[i]->value.data).cwiseAbs().maxCoeff() == 0.f);
  // loadNetIfExists on an ensemble file gives its first member
  auto first = loadNetIfExists<RouteNet>(dir + "ens_route.safetensors", "route");
  BOOST_TEST((first->params().all()[0]->value.data - routes[0]->params().all()[0]->value.data).cwiseAbs().maxCoeff() == 0.f);

  const TrainingData d = syntheticData(3, 0);
  BatchOptions bo;
  bo.points = 32;
  SegmentBatch b;
  makeSegmentBatch(d, {0, 1, 2}, body(), bo, nullptr, b);
  const nn::Tensor a = predictSegments(*routes[0], *poses[0], b), bb = predictSegments(*routes[1], *poses[1], b);
  const nn::Tensor m = predictSegments({routes[0].get(), routes[1].get()}, {poses[0].get(), poses[1].get()}, b);
  BOOST_TEST(((a.data + bb.data) * 0.5f - m.data).cwiseAbs().maxCoeff() <= 1e-6f);
  BOOST_TEST((a.data - bb.data).cwiseAbs().maxCoeff() > 1e-3f);  // the members differ
  BOOST_CHECK_THROW(predictSegments({routes[0].get(), routes[1].get()}, {poses[0].get()}, b), Error);
  // packing refuses mixed kinds and another variant or crop size
  BOOST_CHECK_THROW(packNetMembers({dir + "ens_r0.safetensors", dir + "ens_p0.safetensors"}, dir + "bad.safetensors"), Error);
  {
    NetConfig pc = c;
    pc.variant = NetVariant::Paper;
    RouteNet rp(pc, 7);
    saveNet(rp.params(), pc, "route", dir + "ens_rpaper.safetensors", nn::Dtype::F32);
    BOOST_CHECK_THROW(packNetMembers({dir + "ens_r0.safetensors", dir + "ens_rpaper.safetensors"}, dir + "bad.safetensors"), Error);
  }
  // mixed configs (the committed ours: members with and without scene input), an ensemble input
  // contributing all its members: 2 without scene + 1 with probes = 3, each with its own config
  NetConfig sc = c;
  sc.useScene = true, sc.probes = true;
  RouteNet rs(sc, 8);
  PoseNet ps(sc, 9);
  saveNet(rs.params(), sc, "route", dir + "ens_rs.safetensors", nn::Dtype::F32);
  saveNet(ps.params(), sc, "pose", dir + "ens_ps.safetensors", nn::Dtype::F32);
  packNetMembers({dir + "ens_route.safetensors", dir + "ens_rs.safetensors"}, dir + "ens_route3.safetensors", nn::Dtype::F32);
  packNetMembers({dir + "ens_pose.safetensors", dir + "ens_ps.safetensors"}, dir + "ens_pose3.safetensors", nn::Dtype::F32);
  const std::string r3 = readNetFile(dir + "ens_route3.safetensors");
  const auto cs = loadNetMemberConfigs(r3, "route", "r3");
  BOOST_TEST_REQUIRE(cs.size() == 3u);
  BOOST_TEST(!cs[0].useScene);
  BOOST_TEST(!cs[1].useScene);
  BOOST_TEST(cs[2].useScene);
  BOOST_TEST(cs[2].probes);
  auto routes3 = netMembersFromBytes<RouteNet>(r3, "route", "r3");
  auto poses3 = loadNetMembersIfExists<PoseNet>(dir + "ens_pose3.safetensors", "pose");
  BOOST_TEST_REQUIRE(poses3.size() == 3u);
  for (size_t i = 0; i < routes[1]->params().all().size(); ++i)  // the ensemble's members kept, in order
    BOOST_TEST((routes3[1]->params().all()[i]->value.data - routes[1]->params().all()[i]->value.data).cwiseAbs().maxCoeff() == 0.f);
  for (size_t i = 0; i < rs.params().all().size(); ++i)
    BOOST_TEST((routes3[2]->params().all()[i]->value.data - rs.params().all()[i]->value.data).cwiseAbs().maxCoeff() == 0.f);
  // one batch feeds them all (the scene member reads points and probes, the others do not)
  const nn::Tensor m3 = predictSegments({routes3[0].get(), routes3[1].get(), routes3[2].get()},
                                        {poses3[0].get(), poses3[1].get(), poses3[2].get()}, b);
  const nn::Tensor s3 = predictSegments(rs, ps, b);
  BOOST_TEST((((a.data + bb.data + s3.data) * (1.f / 3.f)) - m3.data).cwiseAbs().maxCoeff() <= 1e-5f);
  // Q8 re-packing of a Q8 pack is lossless (the committed ensemble was repacked from Q8 files)
  packNetMembers({dir + "ens_pose.safetensors"}, dir + "ens_pose_again.safetensors");
  auto again = loadNetMembersIfExists<PoseNet>(dir + "ens_pose_again.safetensors", "pose");
  for (size_t k = 0; k < 2; ++k)
    for (size_t i = 0; i < again[k]->params().all().size(); ++i)
      BOOST_TEST((again[k]->params().all()[i]->value.data - poses[k]->params().all()[i]->value.data).cwiseAbs().maxCoeff() == 0.f);
}
