// SubgoalFit: targets snap the floor point and heading exactly, placement lands the support
// vertices on the surface below (or above, when sunk), the fit lowers its energy row by row,
// rows are independent, results are deterministic, bad input is refused with a clear message.
#define BOOST_TEST_MODULE subgoal_fit
#include <boost/test/unit_test.hpp>
#include <cmath>

#include "committed_models.h"
#include "longmotion/box_sdf.h"
#include "longmotion/mannequin.h"
#include "longmotion/rotations.h"
#include "longmotion/subgoal_fit.h"

using namespace lm;

namespace {

using testing_models::mannequin;
const PosePrior& prior() { return testing_models::committedPrior(); }

// floor slab (top y = 0) and a 1 m × 1 m seat block (top y = 0.45) at x ∈ [1.5, 2.5]
std::vector<OrientedBox> room() {
  OrientedBox floor, seat;
  floor.center = Vec3(0, -0.05f, 0), floor.half = Vec3(5, 0.05f, 5);
  seat.center = Vec3(2, 0.225f, 0), seat.half = Vec3(0.5f, 0.225f, 0.5f), seat.seat = true;
  return {floor, seat};
}

// body vectors [B, 65]: the rest pose (hips slightly bent per row), pelvis at (x, y, z) and heading h (deg)
nn::Tensor bodies(const std::vector<Eigen::Vector4f>& rows) {
  nn::Tensor out(nn::Shape{int(rows.size()), kBodyVec});
  for (size_t i = 0; i < rows.size(); ++i) {
    BodyParams p;
    p.t = rows[i].head<3>();
    matrixToRot6d<float>(rotationY<float>(rows[i][3] * 3.14159265f / 180.f), p.r.data());
    matrixToRot6d<float>(Mat3(Eigen::AngleAxisf(-0.3f - 0.1f * float(i), Vec3::UnitX())), p.pose.data() + 6 * 0);  // left hip
    const BodyVec v = bodyVector(p, prior());
    std::copy_n(v.data(), kBodyVec, out.ptr() + i * kBodyVec);
  }
  return out;
}

nn::Tensor zeroBetas() { return nn::Tensor::zeros(nn::Shape{1, kBetas}); }

struct Posed {
  Points vertices, joints;
};
Posed pose(const nn::Tensor& y, int row) {
  BodyWorkspace ws = makeWorkspace(mannequin());
  bodyForward(mannequin(), bodyParamsOf(y.ptr() + size_t(row) * kBodyVec, prior(), Eigen::Matrix<float, kBetas, 1>::Zero()), ws,
              ForwardOptions{true});
  return {ws.vertices, ws.joints};
}

float lowest(const Posed& p, const char* part) {
  float m = 1e9f;
  for (int v : mannequin().contactParts.at(part)) m = std::min(m, p.vertices(v, 1));
  return m;
}

SceneDistanceFn distanceIn(const std::vector<OrientedBox>& boxes, int rows) {
  return [boxes, rows](nn::Tape& t, nn::Var p) { return boxSdfOp(t, p, std::vector<std::vector<OrientedBox>>(size_t(rows), boxes)); };
}

}  // namespace

BOOST_AUTO_TEST_CASE(targets_snap_the_floor_point_and_heading_and_keep_the_posture) {
  const nn::Tensor y = bodies({{0.3f, 0.1f, -0.2f, 10.f}, {1.f, 0.f, 1.f, -150.f}});
  SubgoalFitOptions o;
  o.iterations = 0, o.placementSteps = 0;
  const std::vector<SubgoalTarget> targets = {{2.f, 0.5f, 0.7f}, {NAN, 0.f, 0.f}};
  const SubgoalFitResult r = fitSubgoalBodies(mannequin(), prior(), y, zeroBetas(), {BodyState::Standing, BodyState::Standing},
                                              targets, distanceIn(room(), 2), o);
  const Posed a = pose(r.bodies, 0);
  BOOST_TEST(std::abs(a.joints(0, 0) - 2.f) < 1e-5f);
  BOOST_TEST(std::abs(a.joints(0, 2) - 0.5f) < 1e-5f);
  BOOST_TEST(std::abs(headingOf<float>(rot6dToMatrix<float>(r.bodies.ptr() + 3)) - 0.7f) < 1e-5f);
  for (int k = 9; k < kBodyVec; ++k) BOOST_TEST(r.bodies.ptr()[k] == y.ptr()[k]);  // posture and hands untouched
  for (int k = 0; k < kBodyVec; ++k) BOOST_TEST(r.bodies.ptr()[kBodyVec + k] == y.ptr()[kBodyVec + k]);  // NaN target: row kept
}

BOOST_AUTO_TEST_CASE(placement_lands_soles_on_the_floor_and_the_gluteus_on_the_seat) {
  // standing 0.3 m too high, standing 0.08 m sunk into the floor, "seated" 0.4 m above the seat
  const nn::Tensor y0 = bodies({{0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}});
  const Posed rest = pose(y0, 0);
  const float soleRest = lowest(rest, "left_foot_sole");
  const float gluteRest = lowest(rest, "gluteus");
  nn::Tensor y = y0;
  y.ptr()[1] = 0.3f - soleRest;
  y.ptr()[kBodyVec + 1] = -0.08f - std::min(soleRest, lowest(rest, "right_foot_sole"));
  y.ptr()[2 * kBodyVec + 0] = 2.f, y.ptr()[2 * kBodyVec + 1] = 0.85f - gluteRest;
  SubgoalFitOptions o;
  o.iterations = 0;
  o.placementSteps = 12;
  const SubgoalFitResult r = fitSubgoalBodies(mannequin(), prior(), y, zeroBetas(),
                                              {BodyState::Standing, BodyState::Standing, BodyState::Seated}, {}, distanceIn(room(), 3), o);
  for (int row = 0; row < 2; ++row) {
    const Posed p = pose(r.bodies, row);
    const float sole = std::min(lowest(p, "left_foot_sole"), lowest(p, "right_foot_sole"));
    BOOST_TEST(std::abs(sole) < 2e-3f, "row " << row << ": lowest sole at " << sole << " m");
  }
  BOOST_TEST(r.placementDy[0] < -0.25f);
  BOOST_TEST(r.placementDy[1] > 0.05f);
  const Posed s = pose(r.bodies, 2);
  BOOST_TEST(std::abs(lowest(s, "gluteus") - 0.45f) < 2e-3f, "lowest gluteus at " << lowest(s, "gluteus"));
}

BOOST_AUTO_TEST_CASE(fit_lowers_each_rows_energy_rows_are_independent_and_results_repeat) {
  // feet 3 cm above the floor and one body half a metre over the seat (seated)
  nn::Tensor y = bodies({{0, 0, 0, 30}, {2, 0, 0, 180}});
  const Posed rest = pose(y, 0);
  y.ptr()[1] = 0.03f - std::min(lowest(rest, "left_foot_sole"), lowest(rest, "right_foot_sole"));
  y.ptr()[kBodyVec + 1] = 0.95f - lowest(pose(y, 1), "gluteus");
  SubgoalFitOptions o;
  o.iterations = 20;
  o.placementSteps = 0;  // the fit alone must pull the soles down
  const std::vector<BodyState> st = {BodyState::Standing, BodyState::Seated};
  const SubgoalFitResult r = fitSubgoalBodies(mannequin(), prior(), y, zeroBetas(), st, {}, distanceIn(room(), 2), o);
  for (int b = 0; b < 2; ++b) BOOST_TEST(r.energyAfter[size_t(b)] < r.energyBefore[size_t(b)]);
  const Posed p = pose(r.bodies, 0);
  BOOST_TEST(std::min(lowest(p, "left_foot_sole"), lowest(p, "right_foot_sole")) < 0.02f);
  // the same call again: the same bits
  const SubgoalFitResult r2 = fitSubgoalBodies(mannequin(), prior(), y, zeroBetas(), st, {}, distanceIn(room(), 2), o);
  BOOST_TEST((r2.bodies.data.array() == r.bodies.data.array()).all());
  // row 0 alone gives row 0 of the pair (up to the GEMM's rounding, which may block rows together)
  nn::Tensor y0(nn::Shape{1, kBodyVec});
  std::copy_n(y.ptr(), kBodyVec, y0.ptr());
  const SubgoalFitResult r1 = fitSubgoalBodies(mannequin(), prior(), y0, zeroBetas(), {st[0]}, {}, distanceIn(room(), 1), o);
  for (int k = 0; k < kBodyVec; ++k) BOOST_TEST(std::abs(r1.bodies.ptr()[k] - r.bodies.ptr()[k]) < 1e-4f);
}

BOOST_AUTO_TEST_CASE(bad_input_is_refused_with_a_clear_message) {
  const nn::Tensor y = bodies({{0, 0, 0, 0}});
  const auto dist = distanceIn(room(), 1);
  auto refuses = [&](const nn::Tensor& yy, const std::vector<BodyState>& st, const SubgoalFitOptions& o, const char* what) {
    try {
      fitSubgoalBodies(mannequin(), prior(), yy, zeroBetas(), st, {}, dist, o);
      BOOST_ERROR("no error for " << what);
    } catch (const Error& e) {
      BOOST_TEST(std::string(e.what()).find("fitSubgoalBodies: ") == 0, e.what());
      BOOST_TEST(std::string(e.what()).find(what) != std::string::npos, e.what());
    }
  };
  refuses(y, {}, {}, "one state per body row");
  refuses(nn::Tensor(nn::Shape{1, 64}), {BodyState::Standing}, {}, "bodies must be [B, 65]");
  nn::Tensor bad = y;
  bad.ptr()[5] = NAN;
  refuses(bad, {BodyState::Standing}, {}, "non-finite");
  SubgoalFitOptions o;
  o.iterations = -1;
  refuses(y, {BodyState::Standing}, o, "iterations");
  o = {};
  o.lrT = 0;
  refuses(y, {BodyState::Standing}, o, "learning rates");
}
