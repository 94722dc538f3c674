// eval_synthesis.h: the exchangeable-segment synthesis gives synthesize()'s motion bit for bit
// with RouteNet + PoseNet and with linear interpolation (useNetworks = false), so every baseline
// of `longmotion eval` sees the same plan and sub-goal bodies; the Route+CVAE and retrieval
// stages produce finite, well-shaped segments that start and end at the sub-goal bodies' frames;
// a stage returning the wrong shape is an error. Weights: $LONGMOTION_MODELS (default <repo>/models).
#define BOOST_TEST_MODULE eval_synthesis
#include <boost/test/unit_test.hpp>

#include "longmotion/eval_synthesis.h"
#include "longmotion/mannequin.h"
#include "longmotion/room_generator.h"

using namespace lm;

namespace {
std::string modelsDir() {
  const char* e = std::getenv("LONGMOTION_MODELS");
  return e && *e ? e : std::string(LM_SOURCE_DIR) + "/models";
}
const BodyModel& body() {
  static const BodyModel m = buildMannequin();
  return m;
}
const SynthesisModels& models() {
  static const SynthesisModels m = SynthesisModels::load(modelsDir());
  return m;
}
const PreparedScene& room() {
  static const PreparedScene p = [] {
    RoomOptions o;
    o.seed = 1001;
    return prepareScene(generateRoom(o).scene);
  }();
  return p;
}
SynthesisRequest walk() {
  SynthesisRequest rq;
  rq.locomotion = Locomotion::Networks;  // segment methods fill the 2-s segments of the paper's stages
  const WalkableMap& m = room().walk;
  // two walkable points about 2.5 m apart, found deterministically
  for (int k = 0; k < m.nz(); ++k)
    for (int i = 0; i < m.nx(); ++i)
      if (m.walkable(i, k) && m.component(i, k) == 0) {
        rq.start = Eigen::Vector2f(m.x0() + (i + 0.5f) * m.cell(), m.z0() + (k + 0.5f) * m.cell());
        for (int k2 = m.nz() - 1; k2 >= 0; --k2)
          for (int i2 = m.nx() - 1; i2 >= 0; --i2) {
            const Eigen::Vector2f e(m.x0() + (i2 + 0.5f) * m.cell(), m.z0() + (k2 + 0.5f) * m.cell());
            if (m.walkable(i2, k2) && m.component(i2, k2) == 0 && (e - rq.start).norm() > 2.2f && (e - rq.start).norm() < 2.8f) {
              rq.end = e;
              rq.seed = 5;
              return rq;
            }
          }
      }
  BOOST_FAIL("no walk request in room 1001");
  return rq;
}
void sameMotion(const SynthesisResult& a, const SynthesisResult& b) {
  BOOST_REQUIRE(a.motion.frames.size() == b.motion.frames.size());
  BOOST_TEST(a.subgoalFrames == b.subgoalFrames);
  for (size_t f = 0; f < a.motion.frames.size(); ++f) {
    const BodyParams &x = a.motion.frames[f], &y = b.motion.frames[f];
    BOOST_REQUIRE(x.t == y.t);
    BOOST_REQUIRE(x.r == y.r);
    BOOST_REQUIRE(x.pose == y.pose);
    BOOST_REQUIRE(x.hands == y.hands);
  }
}
}  // namespace

BOOST_AUTO_TEST_CASE(route_pose_and_linear_equal_synthesize_bit_for_bit) {
  SynthesisRequest rq = walk();
  rq.optimize = false;
  sameMotion(synthesize(models(), room(), body(), rq),
             synthesizeWith(models(), room(), body(), rq, segmentsRoutePose(models().routeMembers(), models().poseMembers(), "ours")));
  rq.useNetworks = false;
  sameMotion(synthesize(models(), room(), body(), rq), synthesizeWith(models(), room(), body(), rq, segmentsLinear()));
  rq.useNetworks = true;
  rq.optimize = true;
  rq.optimizer.stages[0].iterations = 3;
  rq.optimizer.stages[1].iterations = 3;
  sameMotion(synthesize(models(), room(), body(), rq),
             synthesizeWith(models(), room(), body(), rq, segmentsRoutePose(models().routeMembers(), models().poseMembers(), "ours")));
}

BOOST_AUTO_TEST_CASE(route_cvae_and_retrieval_segments) {
  SynthesisRequest rq = walk();
  rq.optimize = false;
  const SynthesisResult ref = synthesize(models(), room(), body(), rq);
  MotionBank bank;
  {  // a bank of one straight 2-second walk: linear in t, constant pose
    std::vector<BodyVec> seg(kSegmentFrames, BodyVec::Zero());
    for (int k = 0; k < kSegmentFrames; ++k) {
      seg[size_t(k)][2] = 1.2f * k / (kSegmentFrames - 1);
      seg[size_t(k)][3] = 1, seg[size_t(k)][7] = 1;  // 6D identity: columns (1,0,0), (0,1,0)
    }
    bank.add(seg, 7);
  }
  for (const SegmentMethod& m : {segmentsRouteCvae(*models().routes[0], *models().cvae, 3), segmentsRetrieval(bank)}) {
    BOOST_TEST_CONTEXT(m.name) {
      const SynthesisResult r = synthesizeWith(models(), room(), body(), rq, m);
      BOOST_REQUIRE(r.motion.frames.size() == ref.motion.frames.size());
      BOOST_TEST(r.subgoalFrames == ref.subgoalFrames);
      for (int f : r.subgoalFrames) {  // the sub-goal bodies are the same as synthesize's
        BOOST_TEST((r.motion.frames[size_t(f)].t - ref.motion.frames[size_t(f)].t).norm() < 1e-6f);
        BOOST_TEST((r.motion.frames[size_t(f)].pose - ref.motion.frames[size_t(f)].pose).norm() < 1e-6f);
      }
      for (const BodyParams& p : r.motion.frames) BOOST_REQUIRE(p.t.allFinite() && p.pose.allFinite() && p.r.allFinite());
      // the route stays between the sub-goal bodies: pelvis steps below 20 cm per frame (6 m/s)
      for (size_t f = 1; f < r.motion.frames.size(); ++f)
        BOOST_TEST((r.motion.frames[f].t - r.motion.frames[f - 1].t).norm() < 0.2f);
    }
  }
  SegmentMethod bad{"bad", false, 512, [](const SegmentBatch& b) { return nn::Tensor::zeros(nn::Shape{b.size(), 3}); }};
  BOOST_CHECK_EXCEPTION(synthesizeWith(models(), room(), body(), rq, bad), Error,
                        [](const Error& e) { return std::string(e.what()).find("'bad' returned shape") != std::string::npos; });
}
