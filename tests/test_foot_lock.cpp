// Foot contact labels on a captured walk, analytic two-bone IK (reach, clamp, hinge side), the
// foot-lock stage (planted feet stay put, legs keep their lengths, errors) and the seated posture.
#define BOOST_TEST_MODULE foot_lock
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <cstdlib>
#include <random>

#include "committed_models.h"
#include "longmotion/bvh.h"
#include "longmotion/foot_contact.h"
#include "longmotion/foot_lock.h"
#include "longmotion/metrics.h"
#include "longmotion/retarget.h"
#include "longmotion/rotations.h"
#include "longmotion/seated_pose.h"

using namespace lm;
using testing_models::mannequin;

namespace {

std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e ? e : std::string(LM_SOURCE_DIR) + "/../shared/data";
}

// A captured walk (test subject 7) retargeted onto the mannequin at 30 fps.
const Motion& capturedWalk() {
  static const Motion m = [] {
    RetargetOptions o;
    RetargetReport rep;
    const std::string path = dataDir() + "/mocap/cmu/daz_friendly/07_01.bvh";
    return retargetBvh(loadBvh(path), mannequin(), o, &rep, path);
  }();
  return m;
}

std::vector<Points> jointsOf(const Motion& m) { return poseMotion(mannequin(), m, false).joints; }

}  // namespace

BOOST_AUTO_TEST_CASE(contact_labels_of_a_captured_walk_match_hand_checked_frames) {
  const Motion& m = capturedWalk();
  BodyWorkspace ws = makeWorkspace(mannequin());
  const FootRest rest = footRest(mannequin(), m.beta, ws);
  BOOST_TEST(rest.heel > 0.05f);
  BOOST_TEST(rest.heel < 0.12f);
  BOOST_TEST(rest.toe < rest.heel);
  const FootContacts c = footContactLabels(jointsOf(m), m.fps, 0.f, rest);
  BOOST_REQUIRE_EQUAL(c.numFrames(), m.numFrames());
  // Checked by printing heights and speeds of 07_01 at 30 fps: the right foot stands during frames
  // 1-9 and 33-40 while the left swings (ankle 5-15 cm up, 2-4 m/s) during 2-12 and 34-45; the left
  // stands during 19-28 while the right swings during 18-27.
  for (int f = 2; f <= 9; ++f) BOOST_TEST(c.foot(f, 1), "right planted at frame " << f);
  for (int f = 33; f <= 40; ++f) BOOST_TEST(c.foot(f, 1), "right planted at frame " << f);
  for (int f = 19; f <= 27; ++f) BOOST_TEST(c.foot(f, 0), "left planted at frame " << f);
  for (int f = 2; f <= 11; ++f) BOOST_TEST(!c.foot(f, 0), "left swings at frame " << f);
  for (int f = 35; f <= 44; ++f) BOOST_TEST(!c.foot(f, 0), "left swings at frame " << f);
  for (int f = 19; f <= 26; ++f) BOOST_TEST(!c.foot(f, 1), "right swings at frame " << f);
  // runs alternate and cover a walking share of the frames
  int on = 0;
  for (int f = 0; f < c.numFrames(); ++f) on += c.foot(f, 0) + c.foot(f, 1);
  const double frac = on / (2.0 * c.numFrames());
  BOOST_TEST(frac > 0.45);
  BOOST_TEST(frac < 0.8);
  BOOST_TEST(contactRuns(c).size() >= 4u);
}

BOOST_AUTO_TEST_CASE(contact_labels_refuse_bad_input) {
  const FootRest rest{0.08f, 0.02f};
  auto fails = [&](const std::vector<Points>& j, float fps, const FootContactOptions& o, const char* mention) {
    try {
      footContactLabels(j, fps, 0.f, rest, o);
      BOOST_ERROR("no error for " << mention);
    } catch (const Error& e) {
      BOOST_TEST(std::string(e.what()).find(mention) != std::string::npos, e.what());
    }
  };
  fails({}, 30.f, {}, "no frames");
  Points p = Points::Zero(55, 3);
  fails({p}, 0.f, {}, "fps");
  FootContactOptions bad;
  bad.speedMps = -1;
  fails({p}, 30.f, bad, "out of range");
  p(10, 1) = NAN;
  fails({p}, 30.f, {}, "not finite");
  fails({Points::Zero(5, 3)}, 30.f, {}, "fewer than 12");
}

BOOST_AUTO_TEST_CASE(two_bone_ik_reaches_reachable_targets_within_a_millimetre) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-1.f, 1.f);
  int tried = 0;
  for (int i = 0; i < 500; ++i) {
    const Vec3 a(U(rng), U(rng), U(rng));
    const Vec3 b = a + Vec3(U(rng), U(rng), U(rng)).normalized() * (0.3f + 0.2f * std::abs(U(rng)));
    const Vec3 c = b + Vec3(U(rng), U(rng), U(rng)).normalized() * (0.3f + 0.2f * std::abs(U(rng)));
    const float la = (b - a).norm(), lb = (c - b).norm();
    const float d = std::abs(la - lb) + 0.01f + (0.98f * (la + lb) - std::abs(la - lb) - 0.01f) * (0.5f + 0.5f * U(rng));
    const Vec3 target = a + Vec3(U(rng), U(rng), U(rng)).normalized() * d;
    const TwoBoneIkResult r = twoBoneIk(a, b, c, target, Vec3::UnitX());
    ++tried;
    BOOST_TEST(r.reached);
    BOOST_TEST((r.end - target).norm() < 1e-3f);
    // the rotations are rotations and move the bones rigidly onto the result
    BOOST_TEST((r.rootRot * r.rootRot.transpose() - Mat3::Identity()).norm() < 1e-4f);
    const Vec3 b2 = a + r.rootRot * (b - a);
    const Vec3 c2 = b2 + r.midRot * (c - b);
    BOOST_TEST((c2 - r.end).norm() < 1e-4f);
    BOOST_TEST(std::abs((b2 - a).norm() - la) < 1e-4f);
    BOOST_TEST(std::abs((c2 - b2).norm() - lb) < 1e-4f);
  }
  BOOST_TEST(tried == 500);
}

BOOST_AUTO_TEST_CASE(two_bone_ik_clamps_unreachable_targets_and_keeps_the_knee_side) {
  // a leg: hip at 1 m, knee bent forward (+Z), ankle below
  const Vec3 a(0, 1, 0), b(0, 0.55f, 0.08f), c(0, 0.1f, 0);
  const float la = (b - a).norm(), lb = (c - b).norm();
  const Vec3 far(0.f, -2.f, 0.3f);
  const TwoBoneIkResult r = twoBoneIk(a, b, c, far, Vec3::UnitX(), 0.995f);
  BOOST_TEST(!r.reached);
  BOOST_TEST(std::abs((r.end - a).norm() - 0.995f * (la + lb)) < 1e-4f);
  BOOST_TEST(((r.end - a).normalized() - (far - a).normalized()).norm() < 1e-4f);
  // a nearer target: the knee still points forward (+Z side of the hip–ankle line)
  const Vec3 near(0.f, 0.3f, 0.05f);
  const TwoBoneIkResult q = twoBoneIk(a, b, c, near, Vec3::UnitX());
  BOOST_TEST(q.reached);
  const Vec3 knee = a + q.rootRot * (b - a);
  BOOST_TEST(knee.z() > 0.1f);
  // straight chain: the fallback hinge decides the side (positive rotation about +X flexes)
  const Vec3 sb(0, 0.55f, 0), sc(0, 0.1f, 0);
  const TwoBoneIkResult s = twoBoneIk(a, sb, sc, Vec3(0, 0.3f, 0), Vec3::UnitX());
  BOOST_TEST(s.reached);
  // (R_x(+θ) swings the shin's −Y toward −Z: the knee ends in front of the hip–ankle line)
  BOOST_TEST((a + s.rootRot * (sb - a)).z() > 0.05f);
}

BOOST_AUTO_TEST_CASE(foot_lock_plants_sliding_feet) {
  // a sliding copy of the captured walk: the whole body sways ±4 cm along the walk at 1.5 Hz,
  // so every planted foot slides
  Motion m = capturedWalk();
  for (int f = 0; f < m.numFrames(); ++f) m.frames[size_t(f)].t.z() += 0.04f * std::sin(2.f * 3.14159265f * 1.5f * f / m.fps);
  const std::vector<Points> before = jointsOf(m);
  BodyWorkspace ws = makeWorkspace(mannequin());
  FootLockOptions o;
  const FootLockReport rep = footLock(mannequin(), m, o, ws);
  BOOST_TEST(rep.runs >= 4);
  const std::vector<Points> after = jointsOf(m);
  const std::vector<ContactRun> runs = contactRuns(rep.labels);
  BOOST_REQUIRE(!runs.empty());
  for (const ContactRun& r : runs) {
    const int toe = r.foot == 0 ? 10 : 11;
    float maxDrift = 0, maxDriftBefore = 0;
    for (int f = r.begin; f < r.end; ++f)
      for (int g = r.begin; g < r.end; ++g) {
        const Eigen::Vector2f d(after[size_t(f)](toe, 0) - after[size_t(g)](toe, 0), after[size_t(f)](toe, 2) - after[size_t(g)](toe, 2));
        const Eigen::Vector2f e(before[size_t(f)](toe, 0) - before[size_t(g)](toe, 0), before[size_t(f)](toe, 2) - before[size_t(g)](toe, 2));
        maxDrift = std::max(maxDrift, d.norm());
        maxDriftBefore = std::max(maxDriftBefore, e.norm());
      }
    BOOST_TEST(maxDrift < 0.01f, "foot " << r.foot << " run " << r.begin << "-" << r.end << " drifts " << maxDrift
                                         << " m (before " << maxDriftBefore << ")");
  }
  // pelvis, spine and arms only come down with the pelvis (pelvisDrop, a few cm at most); the
  // legs keep their bone lengths
  BOOST_TEST(rep.unreached == 0);
  BOOST_TEST(rep.maxPelvisDropM < 0.05);
  for (int f = 0; f < m.numFrames(); ++f) {
    const float dy = after[size_t(f)](0, 1) - before[size_t(f)](0, 1);
    BOOST_TEST(dy <= 0.f);
    BOOST_TEST(dy >= -float(rep.maxPelvisDropM) - 1e-6f);
    for (int j : {0, 3, 6, 9, 12, 15, 16, 17, 20, 21})
      BOOST_TEST((after[size_t(f)].row(j) - before[size_t(f)].row(j) - Eigen::RowVector3f(0.f, dy, 0.f)).norm() < 1e-5f);
    for (int k = 0; k < 2; ++k) {
      const float thigh0 = (before[size_t(f)].row(4 + k) - before[size_t(f)].row(1 + k)).norm();
      const float thigh1 = (after[size_t(f)].row(4 + k) - after[size_t(f)].row(1 + k)).norm();
      BOOST_TEST(std::abs(thigh0 - thigh1) < 1e-4f);
    }
  }
  // the sliding is gone on the sole-vertex skating metric
  Motion slid = capturedWalk();
  for (int f = 0; f < slid.numFrames(); ++f) slid.frames[size_t(f)].t.z() += 0.04f * std::sin(2.f * 3.14159265f * 1.5f * f / slid.fps);
  const std::vector<std::vector<int>> feet = {mannequin().contactParts.at("left_foot_sole"), mannequin().contactParts.at("right_foot_sole")};
  const double skateBefore = footSkatingMps(poseMotion(mannequin(), slid, true).vertices, feet, m.fps);
  const double skateAfter = footSkatingMps(poseMotion(mannequin(), m, true).vertices, feet, m.fps);
  const double skateCaptured = footSkatingMps(poseMotion(mannequin(), capturedWalk(), true).vertices, feet, m.fps);
  BOOST_TEST_MESSAGE("sole skating: captured " << skateCaptured << ", swaying copy " << skateBefore << ", after foot lock "
                                               << skateAfter << " m/s");
  // the lock removes the added slide: the copy skates no more than the capture it was made from
  BOOST_TEST(skateBefore > skateCaptured + 0.05);
  BOOST_TEST(skateAfter < skateCaptured);
}

BOOST_AUTO_TEST_CASE(foot_lock_is_deterministic_and_refuses_bad_input) {
  Motion a = capturedWalk(), b = capturedWalk();
  BodyWorkspace ws = makeWorkspace(mannequin());
  footLock(mannequin(), a, {}, ws);
  footLock(mannequin(), b, {}, ws);
  for (int f = 0; f < a.numFrames(); ++f) BOOST_TEST((a.frames[size_t(f)].pose - b.frames[size_t(f)].pose).norm() == 0.f);
  Motion empty;
  BOOST_CHECK_THROW(footLock(mannequin(), empty, {}, ws), Error);
  FootLockOptions bad;
  bad.maxReach = 2.f;
  Motion c = capturedWalk();
  BOOST_CHECK_THROW(footLock(mannequin(), c, bad, ws), Error);
  c.frames[3].t.x() = NAN;
  try {
    footLock(mannequin(), c, {}, ws);
    BOOST_ERROR("NaN frame accepted");
  } catch (const Error& e) {
    BOOST_TEST(std::string(e.what()).find("frame 3") != std::string::npos, e.what());
  }
}

BOOST_AUTO_TEST_CASE(seated_pose_puts_the_feet_flat_and_the_hands_on_the_thighs) {
  // a seated body: hips flexed 90°, knees straight (legs stretched out), arms in the T-pose
  BodyParams p;
  matrixToRot6d<float>(Mat3(Eigen::AngleAxisf(-1.5708f, Vec3::UnitX()).toRotationMatrix()), p.pose.data() + 6 * 0);
  matrixToRot6d<float>(Mat3(Eigen::AngleAxisf(-1.5708f, Vec3::UnitX()).toRotationMatrix()), p.pose.data() + 6 * 1);
  BodyWorkspace ws = makeWorkspace(mannequin());
  bodyForward(mannequin(), p, ws, ForwardOptions{false});
  // the floor 0.45 m below the knees
  const float floorY = ws.joints(4, 1) - 0.45f;
  const FootRest rest = footRest(mannequin(), p.beta, ws);
  SeatedPoseOptions o;
  o.floorY = floorY;
  seatedPose(mannequin(), p, o, ws);
  bodyForward(mannequin(), p, ws, ForwardOptions{false});
  for (int k = 0; k < 2; ++k) {
    BOOST_TEST(std::abs(ws.joints(7 + k, 1) - floorY - rest.heel) < 0.01f, "ankle " << k << " height");
    BOOST_TEST(std::abs(ws.joints(10 + k, 1) - floorY - rest.toe) < 0.01f, "toe " << k << " height (foot flat)");
    BOOST_TEST(ws.joints(7 + k, 2) > ws.joints(1 + k, 2), "ankle ahead of the hip");
    // wrist above the thigh, between hip and knee
    const Vec3 hp = ws.joints.row(1 + k).transpose(), kp = ws.joints.row(4 + k).transpose();
    const Vec3 want = hp + o.handAlongThigh * (kp - hp) + Vec3(0.f, o.handAbove, 0.f);
    BOOST_TEST((Vec3(ws.joints.row(20 + k).transpose()) - want).norm() < 0.06f, "wrist " << k);
  }
}
