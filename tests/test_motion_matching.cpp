// The MotionMatcher: database file round trip and errors, building from a captured walk, walking
// committed-database routes (ends, staying on the route, walking speed, a gait with lifted feet,
// determinism), and synthesis with matched walking.
#define BOOST_TEST_MODULE motion_matching
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <cstdlib>

#include "committed_models.h"
#include "longmotion/bvh.h"
#include "longmotion/foot_contact.h"
#include "longmotion/gait_metrics.h"
#include "longmotion/metrics.h"
#include "longmotion/motion_database_build.h"
#include "longmotion/motion_matching.h"
#include "longmotion/room_generator.h"
#include "longmotion/rotations.h"
#include "longmotion/synthesizer.h"
#include "longmotion/training_data.h"

using namespace lm;
using testing_models::committedPrior;
using testing_models::mannequin;

namespace {

std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e ? e : std::string(LM_SOURCE_DIR) + "/../shared/data";
}

const MotionDatabase& committedDb() {
  static const MotionDatabase db = MotionDatabase::load(std::string(LM_SOURCE_DIR) + "/models/motion_db.safetensors");
  return db;
}

Vec3 restOf(const Eigen::Matrix<float, kBetas, 1>& beta) {
  BodyWorkspace ws = makeWorkspace(mannequin());
  return restPelvis(mannequin(), beta, ws);
}

Motion decode(const std::vector<BodyVec>& frames) {
  Motion m;
  for (const BodyVec& v : frames) m.frames.push_back(bodyParamsOf(v.data(), committedPrior(), m.beta));
  return m;
}

FloorXZ pelvisXZ(const BodyVec& v, const Vec3& rest) { return FloorXZ(v[0] + rest.x(), v[2] + rest.z()); }

// Distance of p to the polyline.
float routeDistance(const std::vector<FloorXZ>& route, const FloorXZ& p) {
  float best = 1e9f;
  for (size_t i = 0; i + 1 < route.size(); ++i) {
    const FloorXZ a = route[i], ab = route[i + 1] - a;
    const float u = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.f, 1.f);
    best = std::min(best, (a + u * ab - p).norm());
  }
  return best;
}

}  // namespace

BOOST_AUTO_TEST_CASE(database_round_trip_and_errors) {
  const MotionDatabase& db = committedDb();
  BOOST_TEST(db.frames > 3000);
  BOOST_TEST(db.clips() >= 20);
  BOOST_TEST(int(db.clipNames.size()) == db.clips());
  const MotionDatabase back = MotionDatabase::fromBytes(db.toBytes(), "round trip");
  BOOST_TEST(back.frames == db.frames);
  BOOST_TEST(back.clipStart == db.clipStart);
  BOOST_TEST(back.searchable == db.searchable);
  BOOST_TEST(back.clipNames == db.clipNames);
  // the committed file is F16: a second round trip is exact
  BOOST_TEST(back.data == db.data);
  BOOST_TEST(back.features == db.features);
  BOOST_TEST(db.clipOf(0) == 0);
  BOOST_TEST(db.clipOf(db.frames - 1) == db.clips() - 1);
  BOOST_TEST(db.clipOf(db.clipStart[1]) == 1);
  BOOST_REQUIRE(back.transitions.size() == db.transitions.size());
  int kinds[kTransitionKinds] = {0, 0};
  for (size_t i = 0; i < db.transitions.size(); ++i) {
    BOOST_TEST(back.transitions[i].name == db.transitions[i].name);
    BOOST_TEST(back.transitions[i].data == db.transitions[i].data);
    ++kinds[int(db.transitions[i].kind)];
  }
  BOOST_TEST(kinds[int(TransitionKind::SitDown)] >= 6);
  BOOST_TEST(kinds[int(TransitionKind::StandUp)] >= 6);

  auto message = [](const std::string& bytes) {
    try {
      MotionDatabase::fromBytes(bytes, "db.safetensors");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  BOOST_TEST(message("").find("db.safetensors") != std::string::npos);
  // another safetensors file (no format metadata)
  const nn::Tensor x = nn::Tensor::zeros(nn::Shape{2, 3});
  BOOST_TEST(message(nn::encodeSafetensors({{"x", &x}})).find("not a longmotion motion database") != std::string::npos);
  BOOST_CHECK_THROW(MotionDatabase::load("/nonexistent/motion_db.safetensors"), Error);
}

BOOST_AUTO_TEST_CASE(built_from_a_captured_walk) {
  const std::string path = dataDir() + "/mocap/cmu/02_01.bvh";
  const Motion m = retargetBvh(loadBvh(path), mannequin(), RetargetOptions{}, nullptr, path);
  const MotionDatabase db = motionDatabaseFromMotions(mannequin(), committedPrior(), {{"02_01", m}, {"02_01 mirrored", mirrorMotion(m)}});
  BOOST_TEST(db.clips() == 2);
  BOOST_TEST(db.frames == 2 * m.numFrames());
  // normalized features: mean 0 per feature over the database
  for (int k = 0; k < kMatchFeatures; ++k) {
    double s = 0;
    for (int f = 0; f < db.frames; ++f) s += db.features[size_t(f) * kMatchFeatures + size_t(k)];
    BOOST_TEST(std::abs(s / db.frames) < 1e-3);
  }
  // root motion of a walk: forward (+z in the heading frame) at about the captured speed
  const Vec3 rest = restOf(m.beta);
  double forward = 0;
  for (int f = 0; f < m.numFrames() - 1; ++f) forward += db.data[size_t(f) * kMatchFrame + 8 + kPoseLatent];
  const double speed = forward * rest.y() * 30.0 / (m.numFrames() - 1);
  BOOST_TEST(speed > 0.8);
  BOOST_TEST(speed < 2.0);
  // the last 15 frames of a clip are not searchable, the others are
  BOOST_TEST(db.searchable[size_t(m.numFrames() - 1)] == 0);
  BOOST_TEST(db.searchable[0] == 1);
  // a motion at the wrong rate is refused
  Motion slow = m;
  slow.fps = 15.f;
  BOOST_CHECK_THROW(motionDatabaseFromMotions(mannequin(), committedPrior(), {{"slow", slow}}), Error);
}

BOOST_AUTO_TEST_CASE(transitions_of_a_captured_sit) {
  // train subject 75, "medium sit": stands, sits down, stands up
  const std::string path = dataDir() + "/mocap/cmu/mb_friendly/75_17.bvh";
  const Motion m = retargetBvh(loadBvh(path), mannequin(), RetargetOptions{}, nullptr, path);
  const std::vector<TransitionClip> t = findTransitions(mannequin(), committedPrior(), {"75_17", m});
  BOOST_REQUIRE(t.size() == 2u);
  BOOST_TEST((t[0].kind == TransitionKind::SitDown && t[1].kind == TransitionKind::StandUp));
  for (const TransitionClip& c : t) {
    BOOST_TEST(c.frames >= 20);
    BOOST_TEST(c.frames < 90);  // a sit-down or a stand-up takes 1–3 s
    BOOST_TEST((c.seatedHeight > 0.3f && c.seatedHeight < 0.8f));
    const int seatedRow = c.kind == TransitionKind::SitDown ? c.frames - 1 : 0;
    const int standRow = c.frames - 1 - seatedRow;
    const float* seated = c.data.data() + size_t(seatedRow) * kTransitionFrame;
    const float* stand = c.data.data() + size_t(standRow) * kTransitionFrame;
    // canonical: the seated frame at the origin; the standing end upright, in front of the seat
    BOOST_TEST(std::abs(seated[0]) < 1e-5f);
    BOOST_TEST(std::abs(seated[1]) < 1e-5f);
    BOOST_TEST(stand[2] > 0.95f);
    BOOST_TEST(stand[1] > 0.1f);  // +Z of the seated heading: the person stands in front of where they sit
  }

  // placed on a seat at (2, 1) facing −X with the pelvis 0.5 m above a floor at y = 0.1
  const Vec3 rest = restOf(Eigen::Matrix<float, kBetas, 1>::Zero());
  int chosen = -1;
  const std::vector<BodyVec> f =
      placeTransition(committedDb(), TransitionKind::SitDown, {2.f, 1.f}, -1.5707963f, 0.5f, 0.1f, rest, &chosen);
  BOOST_REQUIRE(chosen >= 0);
  BOOST_TEST((committedDb().transitions[size_t(chosen)].kind == TransitionKind::SitDown));
  BOOST_TEST(int(f.size()) == committedDb().transitions[size_t(chosen)].frames);
  const BodyVec& last = f.back();
  BOOST_TEST(std::abs(last[0] + rest.x() - 2.f) < 1e-4f);
  BOOST_TEST(std::abs(last[2] + rest.z() - 1.f) < 1e-4f);
  BOOST_TEST(std::abs(last[1] + rest.y() - 0.6f) < 1e-4f);
  BOOST_TEST(std::abs(headingOf<float>(rot6dToMatrix<float>(last.data() + 3)) + 1.5707963f) < 0.15f);
  const BodyVec& first = f.front();
  BOOST_TEST(std::abs(first[1] + rest.y() - 0.1f - rest.y()) < 0.1f * rest.y());  // standing on the floor
  BOOST_TEST(first[0] + rest.x() < 2.f - 0.1f);  // in front of the seat, which faces −X
  BOOST_CHECK_THROW(placeTransition(committedDb(), TransitionKind::SitDown, {NAN, 1.f}, 0.f, 0.5f, 0.f, rest), Error);
  BOOST_CHECK_THROW(placeTransition(MotionDatabase{}, TransitionKind::StandUp, {0.f, 0.f}, 0.f, 0.5f, 0.f, rest), Error);
}

BOOST_AUTO_TEST_CASE(walks_a_route_like_captured_walking) {
  const Eigen::Matrix<float, kBetas, 1> beta = Eigen::Matrix<float, kBetas, 1>::Zero();
  const Vec3 rest = restOf(beta);
  const std::vector<FloorXZ> route = {{0.f, 0.f}, {0.f, 3.f}, {2.5f, 3.f}};  // 5.5 m with a right-angle turn
  const LocomotionResult r = matchLocomotion(committedDb(), route, 0.f, rest);
  BOOST_REQUIRE(r.frames.size() > 60u);
  BOOST_TEST((pelvisXZ(r.frames.front(), rest) - route.front()).norm() < 0.01f);
  BOOST_TEST((pelvisXZ(r.frames.back(), rest) - route.back()).norm() < 0.01f);
  float maxOff = 0;
  for (const BodyVec& v : r.frames) maxOff = std::max(maxOff, routeDistance(route, pelvisXZ(v, rest)));
  BOOST_TEST(maxOff < 0.3f);
  BOOST_TEST(r.searches > 5);
  // walking pace: 5.5 m from a standing start to a stop in 4–10 s
  const double seconds = (r.frames.size() - 1) / 30.0;
  BOOST_TEST(seconds > 4.0);
  BOOST_TEST(seconds < 10.0);
  // a gait with lifted feet and real steps, measured on the same ruler as motion capture
  const Motion m = decode(r.frames);
  const std::vector<Points> joints = poseMotion(mannequin(), m, false).joints;
  BodyWorkspace ws = makeWorkspace(mannequin());
  const GaitMetrics g = gaitMetrics(joints, 30.f, 0.f, footRest(mannequin(), beta, ws));
  BOOST_TEST_MESSAGE("matched walk: step " << g.stepLengthM << " m, clearance " << g.swingClearanceM << " m, knee range "
                                           << g.kneeFlexionRangeDeg << " deg, contact " << g.contactFraction);
  BOOST_TEST(g.steps >= 6);
  BOOST_TEST(g.stepLengthM > 0.45);
  BOOST_TEST(g.swingClearanceM > 0.05);
  BOOST_TEST(g.kneeFlexionRangeDeg > 40.0);
  // the body stays upright: pelvis between 0.8 and 1.1 rest heights
  for (const BodyVec& v : r.frames) {
    const float h = (v[1] + rest.y()) / rest.y();
    BOOST_TEST((h > 0.8f && h < 1.1f));
  }
  // deterministic
  const LocomotionResult again = matchLocomotion(committedDb(), route, 0.f, rest);
  BOOST_REQUIRE(again.frames.size() == r.frames.size());
  for (size_t f = 0; f < r.frames.size(); ++f) BOOST_TEST((again.frames[f].array() == r.frames[f].array()).all());
}

BOOST_AUTO_TEST_CASE(end_heading_and_errors) {
  const Vec3 rest = restOf(Eigen::Matrix<float, kBetas, 1>::Zero());
  LocomotionOptions o;
  o.endHeadingRad = 1.5707963f;  // arrive facing +X after walking along +Z
  const LocomotionResult r = matchLocomotion(committedDb(), {{0.f, 0.f}, {0.f, 3.f}}, 0.f, rest, o);
  const Mat3 R = rot6dToMatrix<float>(r.frames.back().data() + 3);
  BOOST_TEST(std::abs(headingOf<float>(R) - 1.5707963f) < 0.6f);
  BOOST_CHECK_THROW(matchLocomotion(committedDb(), {{0.f, 0.f}}, 0.f, rest), Error);
  BOOST_CHECK_THROW(matchLocomotion(committedDb(), {{0.f, 0.f}, {NAN, 1.f}}, 0.f, rest), Error);
  BOOST_CHECK_THROW(matchLocomotion(MotionDatabase{}, {{0.f, 0.f}, {0.f, 1.f}}, 0.f, rest), Error);
  LocomotionOptions bad;
  bad.cruiseSpeed = 0;
  BOOST_CHECK_THROW(matchLocomotion(committedDb(), {{0.f, 0.f}, {0.f, 1.f}}, 0.f, rest, bad), Error);
}

BOOST_AUTO_TEST_CASE(synthesis_walks_with_matching_and_sits_after) {
  const std::string models = std::string(LM_SOURCE_DIR) + "/models";
  const SynthesisModels sm = SynthesisModels::load(models);
  BOOST_REQUIRE(sm.motion);
  RoomOptions ro;
  ro.seed = 7;
  const GeneratedRoom room = generateRoom(ro);
  const PreparedScene ps = prepareScene(room.scene);
  const Affordance* seat = nullptr;
  for (const SceneObject& o : room.scene.objects)
    for (const Affordance& a : o.affordances)
      if (a.kind == Affordance::Kind::Seat && (!seat || o.category == "sofa")) seat = &a;
  BOOST_REQUIRE(seat);
  SynthesisRequest rq;
  rq.start = FloorXZ(room.targets[0].x(), room.targets[0].z());
  rq.end = FloorXZ(seat->center.x(), seat->center.z());
  rq.action = EndAction::Sit;
  const SynthesisResult res = synthesize(sm, ps, mannequin(), rq);
  BOOST_REQUIRE(res.walking);
  BOOST_TEST(res.walking->frames > 30);
  // anchors: the start, the walk's last frame, the seated end
  BOOST_TEST(res.subgoalFrames.size() == 3u);
  BOOST_TEST(res.subgoalFrames[1] == res.walking->frames - 1);
  const SynthesisScores sc = scoreSynthesis(mannequin(), ps, rq, res);
  BOOST_TEST(sc.sitSuccess);
  BOOST_TEST(sc.nonCollision > 0.99);
  BOOST_TEST(sc.realism.stepLengthM > 0.25);  // the median includes the short steps of turning in front of the sofa
  // the seated end is the captured seated frame on the seat: the gluteus on its top
  BOOST_TEST(std::abs(sc.sitGluteusSdf) < 0.03);
  // the paper's locomotion still runs and differs
  rq.locomotion = Locomotion::Networks;
  const SynthesisResult net = synthesize(sm, ps, mannequin(), rq);
  BOOST_TEST(!net.walking);
  BOOST_TEST(net.subgoalFrames.size() > 3u);
}
