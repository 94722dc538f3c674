// Metrics: every metric on a constructed case with a known answer.
#define BOOST_TEST_MODULE metrics
#include <boost/test/unit_test.hpp>

#include <cmath>

#include "longmotion/mannequin.h"
#include "longmotion/metrics.h"
#include "longmotion/scene.h"
#include "longmotion/scene_sdf.h"

using namespace lm;

namespace {

// 4 m × 4 m single-sided floor at y = 0 (normal +Y), optionally with a box seat.
Scene floorScene(bool withSeat) {
  std::vector<Vec3> v = {Vec3(-2, 0, -2), Vec3(-2, 0, 2), Vec3(2, 0, 2), Vec3(2, 0, -2)};
  std::vector<Eigen::Vector3i> f = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(0, 2, 3)};
  if (withSeat) appendBoxMesh(Vec3(-0.3f, 0.0f, -0.3f), Vec3(0.3f, 0.45f, 0.3f), v, f);
  Scene s;
  s.source = withSeat ? "floor+seat" : "floor";
  s.vertices.resize(Eigen::Index(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) s.vertices.row(Eigen::Index(i)) = v[i].transpose();
  s.faces.resize(Eigen::Index(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) s.faces.row(Eigen::Index(i)) = f[i].transpose();
  s.faceObject.assign(f.size(), 0);
  SceneObject o;
  o.name = s.source;
  o.triangleCount = int(f.size());
  s.objects.push_back(o);
  s.updateObjectBounds();
  return s;
}

const SceneSDF& floorSdf() {
  static const SceneSDF sdf = SceneSDF::build(floorScene(false));
  return sdf;
}

const BodyModel& mannequin() {
  static const BodyModel m = buildMannequin();
  return m;
}

// 10 × 10 grid of points at height y, spread over ±0.5 m in x and z.
Points gridAt(float y) {
  Points p(100, 3);
  for (int i = 0; i < 10; ++i)
    for (int k = 0; k < 10; ++k) p.row(i * 10 + k) << -0.5f + 0.1f * float(i), y, -0.5f + 0.1f * float(k);
  return p;
}

Points shifted(const Points& p, const Vec3& d) {
  Points q = p;
  q.rowwise() += d.transpose();
  return q;
}

Points restVertices(Points* joints = nullptr) {
  BodyWorkspace ws = makeWorkspace(mannequin());
  bodyForward(mannequin(), BodyParams{}, ws);
  if (joints) *joints = ws.joints;
  return ws.vertices;
}

}  // namespace

BOOST_AUTO_TEST_CASE(points_one_cm_inside_a_plane) {
  // Frame 0: 100 points 1 cm below the floor → penetration 100 × 0.01 = 1 m, no vertex free,
  // in contact. Frame 1: 2 cm above → no penetration, all free, not in contact (≥ 0.01 m).
  PointSeq seq = {gridAt(-0.01f), gridAt(0.02f)};
  SceneScores s = sceneScores(floorSdf(), seq);
  BOOST_TEST(s.penetrationMax == 1.0, boost::test_tools::tolerance(1e-3));
  BOOST_TEST(s.penetrationMean == 0.5, boost::test_tools::tolerance(1e-3));
  BOOST_TEST(s.nonCollision == 0.5);
  BOOST_TEST(s.contact == 0.5);
}

BOOST_AUTO_TEST_CASE(mannequin_one_cm_inside_the_floor) {
  // The rest mannequin (feet on y = 0) lowered by 1 cm: the floor's SDF is y, so the known
  // penetration is Σ_v max(0, 0.01 − y_v) over the rest vertices, and the non-collision score is
  // the fraction of vertices with y_v ≥ 0.01.
  const Points rest = restVertices();
  BOOST_TEST(rest.col(1).minCoeff() > -1e-3f);
  BOOST_TEST(rest.col(1).minCoeff() < 1e-2f);
  double pen = 0;
  int free = 0;
  for (Eigen::Index v = 0; v < rest.rows(); ++v) {
    pen += std::max(0.0, 0.01 - double(rest(v, 1)));
    free += rest(v, 1) >= 0.01f;
  }
  BOOST_REQUIRE(pen > 0.05);  // enough sole vertices touch the floor for a meaningful check
  SceneScores s = sceneScores(floorSdf(), {shifted(rest, Vec3(0, -0.01f, 0))});
  BOOST_TEST_MESSAGE("mannequin 1 cm down: penetration " << s.penetrationMean << " m (expected " << pen << ")");
  BOOST_TEST(s.penetrationMean == pen, boost::test_tools::tolerance(0.02));
  BOOST_TEST(s.penetrationMax == s.penetrationMean);
  BOOST_TEST(s.nonCollision == double(free) / double(rest.rows()), boost::test_tools::tolerance(0.005));
  BOOST_TEST(s.contact == 1.0);
  // Lifted 5 cm: no penetration, all free, no contact.
  SceneScores up = sceneScores(floorSdf(), {shifted(rest, Vec3(0, 0.05f, 0))});
  BOOST_TEST(up.penetrationMax == 0.0);
  BOOST_TEST(up.nonCollision == 1.0);
  BOOST_TEST(up.contact == 0.0);
}

BOOST_AUTO_TEST_CASE(contact_score_threshold) {
  // Lowest point heights 0.005, 0.009 (contact), 0.011, 0.5 (not) → 0.5; threshold 0.02 → 0.75.
  PointSeq seq = {gridAt(0.005f), gridAt(0.009f), gridAt(0.011f), gridAt(0.5f)};
  BOOST_TEST(sceneScores(floorSdf(), seq).contact == 0.5);
  BOOST_TEST(sceneScores(floorSdf(), seq, 0.02f).contact == 0.75);
}

BOOST_AUTO_TEST_CASE(foot_skating_on_points) {
  // Left foot slides along +x at 0.5 m/s on the floor (weight 1); right foot planted → mean
  // over the two feet 0.25. At h = 1.5 cm the weight is 2 − √2; above 3 cm it is 0.
  const float fps = 30;
  auto run = [&](float h) {
    PointSeq feet;
    for (int f = 0; f < 31; ++f) {
      Points p(2, 3);
      p << 0.5f * float(f) / fps, h, 0.1f, 0.3f, h, -0.1f;
      feet.push_back(p);
    }
    return footSkatingMps(feet, fps);
  };
  BOOST_TEST(run(0.0f) == 0.25, boost::test_tools::tolerance(1e-5));
  BOOST_TEST(run(0.015f) == 0.25 * (2 - std::sqrt(2.0)), boost::test_tools::tolerance(1e-5));
  BOOST_TEST(run(0.05f) == 0.0);
  // Below the floor counts as on the floor (clamp at 0).
  BOOST_TEST(run(-0.01f) == 0.25, boost::test_tools::tolerance(1e-5));
  // A single frame has no step.
  BOOST_TEST(footSkatingMps(PointSeq{Points::Zero(2, 3)}, fps) == 0.0);
}

BOOST_AUTO_TEST_CASE(foot_skating_on_body_vertices) {
  // The rest mannequin translated along +z at 0.5 m/s: both stance feet slide at 0.5 m/s, each
  // weighted by its lowest sole vertex height h: skating = 0.5 · mean_feet (2 − 2^(h/0.03)).
  const Points rest = restVertices();
  const auto& L = mannequin().contactParts.at("left_foot_sole");
  const auto& R = mannequin().contactParts.at("right_foot_sole");
  auto lowest = [&](const std::vector<int>& idx) {
    float y = 1e9f;
    for (int v : idx) y = std::min(y, rest(v, 1));
    return double(y);
  };
  auto w = [](double h) { return 2 - std::pow(2.0, std::clamp(h / 0.03, 0.0, 1.0)); };
  const double expected = 0.5 * 0.5 * (w(lowest(L)) + w(lowest(R)));
  PointSeq seq;
  for (int f = 0; f < 10; ++f) seq.push_back(shifted(rest, Vec3(0, 0, 0.5f * float(f) / 30.0f)));
  const double s = footSkatingMps(seq, {L, R}, 30.0f);
  BOOST_TEST_MESSAGE("mannequin sliding at 0.5 m/s: skating " << s << " m/s");
  BOOST_TEST(s == expected, boost::test_tools::tolerance(1e-4));
  BOOST_TEST(s > 0.45);  // feet on the floor: weight ≈ 1
  // Standing still: 0.
  PointSeq still(5, rest);
  BOOST_TEST(footSkatingMps(still, {L, R}, 30.0f) == 0.0);
}

BOOST_AUTO_TEST_CASE(jerk_of_a_cubic) {
  // x(t) = 0.5 t³, y(t) = −0.2 t³ + 0.1 t (every joint): third derivative (3, −1.2, 0), so the
  // mean jerk is √(9 + 1.44) m/s³ exactly (a cubic's third finite difference is exact).
  const float fps = 30;
  PointSeq seq;
  for (int f = 0; f < 12; ++f) {
    const double t = f / double(fps);
    Points p(3, 3);
    for (int j = 0; j < 3; ++j) p.row(j) << float(0.5 * t * t * t + 0.1 * j), float(-0.2 * t * t * t + 0.1 * t), 0.2f * j;
    seq.push_back(p);
  }
  BOOST_TEST(meanJerk(seq, fps) == std::sqrt(10.44), boost::test_tools::tolerance(2e-3));
  // Constant velocity: zero jerk.
  PointSeq lin;
  for (int f = 0; f < 8; ++f) lin.push_back(Points::Constant(2, 3, 0.01f * float(f)));
  BOOST_TEST(meanJerk(lin, fps) < 1e-3);
  BOOST_CHECK_THROW(meanJerk(PointSeq(3, Points::Zero(2, 3)), fps), Error);
}

BOOST_AUTO_TEST_CASE(mpjpe_mpvpe_of_a_rigid_shift) {
  Points joints;
  const Points verts = restVertices(&joints);
  const Vec3 d(0.06f, 0.0f, 0.08f);  // |d| = 10 cm
  PointSeq gtJ = {joints, joints}, prJ = {shifted(joints, d), shifted(joints, d)};
  BOOST_TEST(mpjpeMm(prJ, gtJ) == 100.0, boost::test_tools::tolerance(1e-4));
  BOOST_TEST(mpjpeMm(prJ, gtJ, -1) == 100.0, boost::test_tools::tolerance(1e-4));
  BOOST_TEST(mpvpeMm({shifted(verts, d)}, {verts}) == 100.0, boost::test_tools::tolerance(1e-4));
  // Moving only the hand joints (22..54) changes the all-joint MPJPE, not the 22-joint one.
  Points hands = joints;
  hands.bottomRows(kJoints - kMetricBodyJoints).rowwise() += d.transpose();
  BOOST_TEST(mpjpeMm({hands}, {joints}) == 0.0);
  BOOST_TEST(mpjpeMm({hands}, {joints}, -1) == 100.0 * 33.0 / 55.0, boost::test_tools::tolerance(1e-4));
  BOOST_CHECK_THROW(mpjpeMm({joints}, {joints, joints}), Error);
  BOOST_CHECK_THROW(mpjpeMm({joints.topRows(10)}, {joints.topRows(10)}), Error);  // < 22 joints
}

BOOST_AUTO_TEST_CASE(body_vector_l1) {
  Eigen::MatrixXf gt = Eigen::MatrixXf::Zero(4, 65), pr = gt;
  pr.middleCols(0, 3).setConstant(0.02f);   // t off by 2 cm → 2
  pr.middleCols(3, 6).col(0).setConstant(0.6f);  // one of six r components off by 0.6 → 10
  pr.middleCols(9, 32).setConstant(-0.5f);  // p → 50
  BodyVectorL1 l = bodyVectorL1x100(pr, gt);
  BOOST_TEST(l.t == 2.0, boost::test_tools::tolerance(1e-5));
  BOOST_TEST(l.r == 10.0, boost::test_tools::tolerance(1e-5));
  BOOST_TEST(l.p == 50.0, boost::test_tools::tolerance(1e-5));
  BOOST_TEST(l.h == 0.0);
  BOOST_CHECK_THROW(bodyVectorL1x100(Eigen::MatrixXf::Zero(4, 64), Eigen::MatrixXf::Zero(4, 64)), Error);
  pr(1, 1) = std::nanf("");
  BOOST_CHECK_THROW(bodyVectorL1x100(pr, gt), Error);
}

BOOST_AUTO_TEST_CASE(neighbour_v2v) {
  // First generated frame 2 cm from the start body, last 4 cm from the end body → 3 (cm).
  const Points b = gridAt(0.5f);
  PointSeq seg = {b, shifted(b, Vec3(0.02f, 0, 0)), shifted(b, Vec3(0.5f, 0, 0)), shifted(b, Vec3(0.96f, 0, 0)),
                  shifted(b, Vec3(1.0f, 0, 0))};
  BOOST_TEST(neighbourV2vX100(seg) == 3.0, boost::test_tools::tolerance(1e-4));
  BOOST_CHECK_THROW(neighbourV2vX100({b, b}), Error);
}

BOOST_AUTO_TEST_CASE(goal_error) {
  BOOST_TEST(goalErrorM(Vec3(1.3f, 0.9f, 2.4f), Eigen::Vector2f(1.0f, 2.0f)) == 0.5, boost::test_tools::tolerance(1e-5));
}

BOOST_AUTO_TEST_CASE(sit_success_true_and_false) {
  const SceneSDF sdf = SceneSDF::build(floorScene(true));  // 0.6 m box seat, top at 0.45 m
  const auto& glute = mannequin().contactParts.at("gluteus");
  const Points rest = restVertices();
  float gy = 1e9f;
  for (int v : glute) gy = std::min(gy, rest(v, 1));
  auto at = [&](float lift, float x) { return shifted(rest, Vec3(x, 0.45f + lift - gy, 0.05f)); };
  // Gluteus 1 cm above the seat top: success.
  SitCheck ok = sitCheck(sdf, at(0.01f, 0), glute, 0.0f);
  BOOST_TEST_MESSAGE("sit: min gluteus SDF " << ok.minSdf << " m, " << ok.heightAboveFloor << " m above the floor");
  BOOST_TEST(ok.success);
  BOOST_TEST(ok.minSdf == 0.01, boost::test_tools::tolerance(0.2));
  // Floating 20 cm above the seat: fail; sunk 10 cm into it: fail; 4 cm sunk: success.
  BOOST_TEST(!sitCheck(sdf, at(0.2f, 0), glute, 0.0f).success);
  BOOST_TEST(!sitCheck(sdf, at(-0.1f, 0), glute, 0.0f).success);
  BOOST_TEST(sitCheck(sdf, at(-0.03f, 0), glute, 0.0f).success);
  // A wider threshold accepts the floating body.
  BOOST_TEST(sitCheck(sdf, at(0.2f, 0), glute, 0.0f, 0.25f).success);
  // Sitting on the floor beside the seat (gluteus 1 cm above the floor): in contact but not on a seat.
  Points onFloor = shifted(rest, Vec3(1.2f, 0.01f - gy, 0));
  SitCheck fl = sitCheck(sdf, onFloor, glute, 0.0f);
  BOOST_TEST(std::abs(fl.minSdf) < 0.05);
  BOOST_TEST(!fl.success);
}

BOOST_AUTO_TEST_CASE(apd_of_known_samples) {
  Points j;
  restVertices(&j);
  PointSeq a = {j, j}, b = {shifted(j, Vec3(0.3f, 0, 0)), shifted(j, Vec3(0.3f, 0, 0))};
  BOOST_TEST(apdM({a, b}) == 0.3, boost::test_tools::tolerance(1e-5));
  // Offsets 0, 0.3, 0.5 along x: pair distances 0.3, 0.5, 0.2 → mean 1/3.
  PointSeq c = {shifted(j, Vec3(0.5f, 0, 0)), shifted(j, Vec3(0.5f, 0, 0))};
  BOOST_TEST(apdM({a, b, c}) == 1.0 / 3.0, boost::test_tools::tolerance(1e-5));
  BOOST_CHECK_THROW(apdM({a}), Error);
}

BOOST_AUTO_TEST_CASE(pose_motion_and_bad_input) {
  Motion m;
  m.frames.resize(3);
  for (int f = 0; f < 3; ++f) m.frames[size_t(f)].t = Vec3(0.1f * float(f), 0, 0);
  PosedMotion pm = poseMotion(mannequin(), m);
  BOOST_REQUIRE_EQUAL(pm.joints.size(), 3u);
  BOOST_REQUIRE_EQUAL(pm.vertices.size(), 3u);
  BOOST_TEST(pm.joints[2](0, 0) - pm.joints[0](0, 0) == 0.2f, boost::test_tools::tolerance(1e-5f));
  PosedMotion jo = poseMotion(mannequin(), m, false);
  BOOST_TEST(jo.vertices.empty());
  // NaN is rejected with the metric's name.
  PointSeq bad = pm.joints;
  bad[1](3, 1) = std::nanf("");
  try {
    meanJerk(PointSeq{bad[0], bad[1], bad[2], bad[0]}, 30);
    BOOST_FAIL("no throw");
  } catch (const Error& e) {
    BOOST_TEST(std::string(e.what()).find("jerk") != std::string::npos);
    BOOST_TEST(std::string(e.what()).find("NaN") != std::string::npos);
  }
  BOOST_CHECK_THROW(footSkatingMps(pm.joints, 0.0f), Error);
  BOOST_CHECK_THROW(sceneScores(SceneSDF(), pm.vertices), Error);
}
