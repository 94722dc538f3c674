// MotionOptimizer: each term moves a constructed case the right way, anchors hold, energies fall,
// and the full energy's gradient matches finite differences.
#define BOOST_TEST_MODULE motion_optimizer
#include <boost/test/unit_test.hpp>
#include <chrono>
#include <cmath>
#include <ctime>

#include "committed_models.h"
#include "longmotion/body_ops.h"
#include "longmotion/mannequin.h"
#include "longmotion/motion_optimizer.h"
#include "longmotion/rotations.h"

using namespace lm;

namespace {

using testing_models::mannequin;
const PosePrior& prior() { return testing_models::committedPrior(); }

Scene boxesScene(const std::vector<std::pair<Vec3, Vec3>>& boxes) {
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  for (const auto& b : boxes) appendBoxMesh(b.first, b.second, v, f);
  Scene s;
  s.source = "boxes";
  s.vertices.resize(Eigen::Index(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) s.vertices.row(Eigen::Index(i)) = v[i].transpose();
  s.faces.resize(Eigen::Index(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) s.faces.row(Eigen::Index(i)) = f[i].transpose();
  s.faceObject.assign(f.size(), 0);
  SceneObject o;
  o.name = "boxes";
  o.triangleCount = int(f.size());
  s.objects.push_back(o);
  s.updateObjectBounds();
  return s;
}

SceneSDF buildSdf(const Scene& s) {
  SdfOptions o;
  o.voxel = 0.03f;
  o.threads = 1;
  o.room = SdfOptions::Room::No;
  return SceneSDF::build(s, o);
}
ContactIndex buildContacts(const Scene& s) {
  ContactOptions o;
  o.spacing = 0.03f;
  o.threads = 1;
  return ContactIndex::build(s, o);
}

// Relaxed standing pose (arms down 70°), as the prior reproduces it.
BodyParams standing() {
  BodyParams p;
  auto setJoint = [&](int joint, const Vec3& aa) { matrixToRot6d<float>(axisAngleToMatrix<float>(aa), p.pose.data() + 6 * (joint - 1)); };
  setJoint(16, Vec3(0, 0, -1.2f));  // left shoulder down
  setJoint(17, Vec3(0, 0, 1.2f));
  return p;
}

// Body vertices of decoded frames (all vertices), for measurements.
std::vector<Points> posedVertices(const std::vector<BodyParams>& bodies) {
  BodyWorkspace ws = makeWorkspace(mannequin());
  std::vector<Points> out;
  for (const BodyParams& b : bodies) {
    bodyForward(mannequin(), b, ws);
    out.push_back(ws.vertices);
  }
  return out;
}

float lowestSole(const Points& v) {
  float lo = 1e9f;
  for (const char* part : {"left_foot_sole", "right_foot_sole"})
    for (int i : mannequin().contactParts.at(part)) lo = std::min(lo, v(i, 1));
  return lo;
}

MotionProblem problemFor(std::vector<MotionFrame> frames) {
  MotionProblem pb;
  pb.model = &mannequin();
  pb.prior = &prior();
  pb.frames = std::move(frames);
  return pb;
}

bool sameFrame(const MotionFrame& a, const MotionFrame& b) {
  return a.t == b.t && a.r == b.r && a.p == b.p && a.h == b.h;
}

}  // namespace

BOOST_AUTO_TEST_CASE(body_half_inside_a_box_is_pushed_out) {
  // A box whose face cuts the standing body front to back (body faces +Z, box from z = 0 on).
  Scene s = boxesScene({{Vec3(-0.6f, 0.3f, 0.0f), Vec3(0.6f, 1.4f, 0.8f)}});
  SceneSDF sdf = buildSdf(s);
  std::vector<BodyParams> bodies(12, standing());
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), bodies));
  pb.sdf = &sdf;
  pb.anchors = {0};
  pb.frames[0].t.z() -= 0.4f;  // the anchor stands clear of the box
  MotionOptimizerOptions opt;
  int calls = 0;
  MotionOptimizerResult r = optimizeMotion(pb, opt, [&](const MotionEnergies&) { ++calls; });
  BOOST_TEST_MESSAGE("collision " << r.before.collision << " -> " << r.after.collision << ", penetrating "
                                  << r.before.penetratingFraction << " -> " << r.after.penetratingFraction << " ("
                                  << r.seconds << " s)");
  BOOST_TEST(calls == 70);
  BOOST_TEST(r.history.size() == 70u);
  BOOST_TEST(r.before.penetratingFraction > 0.2);
  BOOST_TEST(r.after.collision < 0.3 * r.before.collision);
  BOOST_TEST(r.after.penetratingFraction < 0.3 * r.before.penetratingFraction);
  BOOST_TEST(sameFrame(r.frames[0], pb.frames[0]));  // hard anchor
  // energies decrease over each stage
  BOOST_TEST(r.history[19].total < r.history[0].total);
  BOOST_TEST(r.history[69].total < r.history[20].total);
  // deterministic
  MotionOptimizerResult r2 = optimizeMotion(pb, opt);
  bool same = true;
  for (size_t f = 0; f < r.frames.size(); ++f) same = same && sameFrame(r.frames[f], r2.frames[f]);
  BOOST_TEST(same);
  // skipping the lookups of vertices that provably stayed outside changes nothing
  opt.sdfSkip = false;
  MotionOptimizerResult r3 = optimizeMotion(pb, opt);
  same = true;
  for (size_t f = 0; f < r.frames.size(); ++f) same = same && sameFrame(r.frames[f], r3.frames[f]);
  BOOST_TEST(same);
}

BOOST_AUTO_TEST_CASE(sliding_stance_foot_gets_planted) {
  // The right leg swings (hip flexion) while the whole body glides 1 cm per frame: the left foot is
  // the pivot and slides. Stage with E_foot only (plus smoothness and the defaults).
  const int F = 31;
  std::vector<BodyParams> bodies(F, standing());
  for (int f = 0; f < F; ++f) {
    const float th = 0.45f * std::sin(2.f * float(M_PI) * f / 30.f);
    matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(-th, 0, 0)), bodies[f].pose.data() + 6 * (2 - 1));
    bodies[f].t = Vec3(0.01f * f, 0, 0);
  }
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), bodies));
  MotionOptimizerOptions opt;
  opt.stages = {{40, 0.02f, 0.f, 0.f, 0.5f, 1.f}};
  MotionOptimizerResult r = optimizeMotion(pb, opt);
  int left = 0;
  for (int p : r.pivot) left += p == 0;
  BOOST_TEST(left > F * 3 / 4);
  // left sole spread: mean distance of its vertices from their mean over the sequence
  auto spread = [&](const std::vector<BodyParams>& b) {
    std::vector<Points> V = posedVertices(b);
    const std::vector<int>& sole = mannequin().contactParts.at("left_foot_sole");
    double s = 0;
    for (int i : sole) {
      Vec3 m = Vec3::Zero();
      for (const Points& v : V) m += v.row(i).transpose();
      m /= float(V.size());
      for (const Points& v : V) s += (v.row(i).transpose() - m).norm();
    }
    return s / (sole.size() * V.size());
  };
  const double before = spread(decodeMotionFrames(prior(), pb.frames, pb.beta)), after = spread(r.bodies);
  BOOST_TEST_MESSAGE("left sole spread " << before << " -> " << after << " m; E_foot " << r.before.foot << " -> "
                                         << r.after.foot);
  BOOST_TEST(before > 0.05);
  BOOST_TEST(after < 0.5 * before);
  BOOST_TEST(r.after.foot < 0.3 * r.before.foot);
}

BOOST_AUTO_TEST_CASE(pivot_labels_once_keeps_the_input_labels) {
  // The sliding case above, in two stages: with pivotLabelsOnce the last stage's labels are the
  // input's (a 0-iteration run labels the input itself), and the stance foot is still planted.
  const int F = 31;
  std::vector<BodyParams> bodies(F, standing());
  for (int f = 0; f < F; ++f) {
    const float th = 0.45f * std::sin(2.f * float(M_PI) * f / 30.f);
    matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(-th, 0, 0)), bodies[f].pose.data() + 6 * (2 - 1));
    bodies[f].t = Vec3(0.01f * f, 0, 0);
  }
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), bodies));
  MotionOptimizerOptions zero;
  zero.stages = {{0, 0.02f, 0.f, 0.f, 0.5f, 1.f}};
  const std::vector<int> inputLabels = optimizeMotion(pb, zero).pivot;
  MotionOptimizerOptions once;
  once.pivotLabelsOnce = true;
  once.stages = {{20, 0.02f, 0.f, 0.f, 0.5f, 1.f}, {20, 0.02f, 0.f, 0.f, 0.5f, 1.f}};
  MotionOptimizerResult r = optimizeMotion(pb, once);
  BOOST_TEST(r.pivot == inputLabels, boost::test_tools::per_element());
  BOOST_TEST(r.after.foot < 0.3 * r.before.foot);
}

BOOST_AUTO_TEST_CASE(floating_body_comes_down_to_contact) {
  Scene s = boxesScene({{Vec3(-2, -0.3f, -2), Vec3(2, 0, 2)}});  // floor top at y = 0
  SceneSDF sdf = buildSdf(s);
  ContactIndex ci = buildContacts(s);
  const int F = 10;
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), std::vector<BodyParams>(F, standing())));
  const float lo = lowestSole(posedVertices(decodeMotionFrames(prior(), pb.frames, pb.beta))[0]);
  for (MotionFrame& f : pb.frames) f.t.y() += 0.05f - lo;
  pb.sdf = &sdf;
  pb.contacts = &ci;
  MotionOptimizerResult r = optimizeMotion(pb, MotionOptimizerOptions());
  std::vector<Points> V = posedVertices(r.bodies);
  double mean = 0, worst = -1;
  for (const Points& v : V) {
    mean += lowestSole(v) / F;
    worst = std::max(worst, double(std::abs(lowestSole(v))));
  }
  BOOST_TEST_MESSAGE("lowest sole vertex " << 0.05 << " -> mean " << mean << ", E_cont " << r.before.contact << " -> "
                                           << r.after.contact);
  BOOST_TEST(std::abs(mean) < 0.02);
  BOOST_TEST(worst < 0.03);
  BOOST_TEST(r.after.contact < r.before.contact);
}

BOOST_AUTO_TEST_CASE(seated_body_settles_onto_the_seat_with_gluteus_contact) {
  // Sitting pose (hips and knees bent 90°) hovering 6 cm above a seat; feet + gluteus + thighs active.
  BodyParams sit = standing();
  for (int hip : {1, 2}) matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(-1.5f, 0, 0)), sit.pose.data() + 6 * (hip - 1));
  for (int knee : {4, 5}) matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(1.5f, 0, 0)), sit.pose.data() + 6 * (knee - 1));
  const int F = 6;
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), std::vector<BodyParams>(F, sit)));
  const Points v0 = posedVertices(decodeMotionFrames(prior(), pb.frames, pb.beta))[0];
  const std::vector<int>& glute = mannequin().contactParts.at("gluteus");
  float low = 1e9f;
  Vec3 c = Vec3::Zero();
  for (int i : glute) low = std::min(low, v0(i, 1)), c += v0.row(i).transpose() / float(glute.size());
  const float seat = low - 0.06f;  // seat top 6 cm below the lowest gluteus vertex
  Scene s = boxesScene({{Vec3(c.x() - 0.3f, seat - 0.45f, c.z() - 0.25f), Vec3(c.x() + 0.3f, seat, c.z() + 0.2f)}});
  SceneSDF sdf = buildSdf(s);
  ContactIndex ci = buildContacts(s);
  pb.sdf = &sdf;
  pb.contacts = &ci;
  auto gap = [&](const std::vector<BodyParams>& b) {
    double g = 0;
    for (const Points& v : posedVertices(b)) {
      float lo = 1e9f;
      for (int i : glute) lo = std::min(lo, v(i, 1));
      g += (lo - seat) / F;
    }
    return g;
  };
  // No contact part: nothing pulls the body to the seat. (Feet only is no baseline here: the soles'
  // nearest scene point is the seat block itself, whose front face the hanging shins reach.)
  pb.contactParts.assign(F, 0u);
  MotionOptimizerResult none = optimizeMotion(pb);
  pb.contactParts.assign(F, kContactSeated);
  MotionOptimizerResult seated = optimizeMotion(pb);
  BOOST_TEST_MESSAGE("gluteus gap above the seat: 0.06 -> " << gap(seated.bodies) << " (seated parts), "
                                                            << gap(none.bodies) << " (no contact part)");
  BOOST_TEST(std::abs(gap(seated.bodies)) < 0.025);
  BOOST_TEST(gap(seated.bodies) < gap(none.bodies) - 0.02);
}

BOOST_AUTO_TEST_CASE(anchors_and_contact_selection) {
  Scene s = boxesScene({{Vec3(-2, -0.3f, -2), Vec3(2, 0, 2)}});
  ContactIndex ci = buildContacts(s);
  const int F = 8;
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), std::vector<BodyParams>(F, standing())));
  for (MotionFrame& f : pb.frames) f.t.y() += 0.1f;
  pb.contacts = &ci;
  pb.anchors = {0, F - 1};
  MotionOptimizerOptions opt;
  opt.stages = {{15, 0.02f, 2.f, 0.f, 0.5f, 0.f}};
  MotionOptimizerResult r = optimizeMotion(pb, opt);
  BOOST_TEST(sameFrame(r.frames[0], pb.frames[0]));
  BOOST_TEST(sameFrame(r.frames[F - 1], pb.frames[F - 1]));
  BOOST_TEST(r.frames[F / 2].t.y() < pb.frames[F / 2].t.y() - 0.02f);
  // soft anchors: anchored frames move, but less than the free ones
  opt.hardAnchors = false;
  opt.anchor = 10.f;
  MotionOptimizerResult soft = optimizeMotion(pb, opt);
  BOOST_TEST(std::abs(soft.frames[0].t.y() - pb.frames[0].t.y()) <
             std::abs(soft.frames[F / 2].t.y() - pb.frames[F / 2].t.y()));
  // no active parts → no contact energy, no pull
  pb.contactParts.assign(F, 0u);
  MotionOptimizerResult none = optimizeMotion(pb, opt);
  BOOST_TEST(none.before.contact == 0.0);
  BOOST_TEST(std::abs(none.frames[F / 2].t.y() - pb.frames[F / 2].t.y()) < 0.01f);
}

namespace {
// The full energy's gradient against central differences, with E_foot from pivot runs (no
// footContacts) or from the given per-frame foot contact bits.
void checkEnergyGradient(const std::vector<std::uint8_t>& footContacts) {
  Scene s = boxesScene({{Vec3(-2, -0.3f, -2), Vec3(2, 0, 2)}, {Vec3(0.05f, 0.2f, -0.5f), Vec3(0.8f, 1.2f, 0.5f)}});
  SceneSDF sdf = buildSdf(s);
  ContactIndex ci = buildContacts(s);
  const int F = 3;
  std::vector<BodyParams> bodies(F, standing());
  for (int f = 0; f < F; ++f) {  // right leg swinging, body gliding: the left foot is the (sliding) pivot
    bodies[f].t = Vec3(0.03f * f, 0.04f, 0.02f * f);
    matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(-0.3f * f, 0, 0)), bodies[f].pose.data() + 6 * (2 - 1));
  }
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), bodies));
  pb.sdf = &sdf;
  pb.contacts = &ci;
  pb.anchors = {0};
  pb.contactParts = {kContactFeet, kContactSeated | kContactLeftHand, kContactFeet | kContactBack};
  pb.footContacts = footContacts;
  MotionOptimizerOptions opt;
  opt.sampleVertices = 60;
  opt.partVertices = 6;
  opt.hardAnchors = false;
  const MotionStage st{1, 0.02f, 1.f, 1.f, 0.5f, 1.f};
  // evaluate away from the input (the L1 input term has a kink there)
  std::vector<MotionFrame> x = pb.frames;
  nn::Rng rng(3);
  for (MotionFrame& f : x) {
    for (int k = 0; k < 3; ++k) f.t[k] += rng.uniform(-0.02f, 0.02f);
    for (int k = 0; k < 6; ++k) f.r[k] += rng.uniform(-0.05f, 0.05f);
    for (int k = 0; k < kPoseLatent; ++k) f.p[k] += rng.uniform(-0.2f, 0.2f);
    for (int k = 0; k < 2 * kHandPca; ++k) f.h[k] += rng.uniform(-0.2f, 0.2f);
  }
  std::vector<MotionFrame> g;
  MotionEnergies e = evaluateMotion(pb, x, st, opt, &g, true);  // pivot targets from pb.frames: constants
  BOOST_TEST_MESSAGE("energies: total " << e.total << " foot " << e.foot << " col " << e.collision << " cont "
                                        << e.contact << " smooth " << e.smooth << " anchor " << e.anchor);
  BOOST_TEST(e.collision > 0);
  BOOST_TEST(e.foot > 0);
  // directional derivatives along random directions, one block (t, r, p, h) of one frame at a time
  const float eps = 2e-4f;
  int checked = 0, failed = 0;
  for (int f = 0; f < F; ++f)
    for (int block = 0; block < 4; ++block) {
      std::vector<MotionFrame> xp = x, xm = x;
      double an = 0;
      auto dir = [&](float* p, float* m, const float* gg, int n) {
        for (int k = 0; k < n; ++k) {
          const float u = rng.uniform(-1.f, 1.f);
          p[k] += eps * u;
          m[k] -= eps * u;
          an += double(gg[k]) * u;
        }
      };
      if (block == 0) dir(xp[f].t.data(), xm[f].t.data(), g[f].t.data(), 3);
      if (block == 1) dir(xp[f].r.data(), xm[f].r.data(), g[f].r.data(), 6);
      if (block == 2) dir(xp[f].p.data(), xm[f].p.data(), g[f].p.data(), kPoseLatent);
      if (block == 3) dir(xp[f].h.data(), xm[f].h.data(), g[f].h.data(), 2 * kHandPca);
      const double fd =
          (evaluateMotion(pb, xp, st, opt, nullptr, true).total - evaluateMotion(pb, xm, st, opt, nullptr, true).total) /
          (2.0 * eps);
      ++checked;
      const bool ok = std::abs(fd - an) <= 2e-3 + 3e-2 * std::max(std::abs(fd), std::abs(an));
      if (!ok) ++failed;
      BOOST_TEST_MESSAGE("frame " << f << " block " << block << ": analytic " << an << " fd " << fd);
      BOOST_TEST(ok, "frame " << f << " block " << block << ": analytic " << an << " vs finite difference " << fd);
    }
  BOOST_TEST(checked == 12);
}
}  // namespace

BOOST_AUTO_TEST_CASE(energy_gradient_matches_finite_differences) { checkEnergyGradient({}); }

BOOST_AUTO_TEST_CASE(energy_gradient_with_foot_contacts_matches_finite_differences) {
  // both feet held in frames 0 and 2, the left alone in frame 1: two runs of the left foot's
  // targets, two one-frame runs of the right
  checkEnergyGradient({3, 1, 3});
}

BOOST_AUTO_TEST_CASE(foot_contacts_hold_each_labelled_foot) {
  // a body gliding 3 cm per frame with both feet labelled down: E_foot > 0 from both feet, and
  // zero when no foot is labelled
  std::vector<BodyParams> bodies(4, standing());
  for (int f = 0; f < 4; ++f) bodies[f].t = Vec3(0.03f * f, 0.f, 0.f);
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), bodies));
  const MotionStage st{1, 0.02f, 0.f, 0.f, 0.f, 1.f};
  pb.footContacts.assign(4, 3);
  const double both = evaluateMotion(pb, pb.frames, st, {}, nullptr, true).foot;
  pb.footContacts.assign(4, 1);
  const double left = evaluateMotion(pb, pb.frames, st, {}, nullptr, true).foot;
  pb.footContacts.assign(4, 0);
  const double none = evaluateMotion(pb, pb.frames, st, {}, nullptr, true).foot;
  BOOST_TEST(left > 0.0);
  BOOST_TEST(std::abs(both - 2.0 * left) < 0.05 * both);
  BOOST_TEST(none == 0.0);
  pb.footContacts.assign(3, 1);
  BOOST_CHECK_THROW(evaluateMotion(pb, pb.frames, st, {}, nullptr, true), Error);
}

BOOST_AUTO_TEST_CASE(chunked_evaluation_matches_all_frames_at_once) {
  // chunkFrames splits the frames into equal chunks posed and backpropagated one at a time (one
  // halo frame closes the smoothness pair across each boundary): the energies and the gradient
  // must be those of one pass over all frames, up to float rounding.
  Scene s = boxesScene({{Vec3(-2, -0.3f, -2), Vec3(2, 0, 2)}, {Vec3(0.05f, 0.2f, -0.5f), Vec3(0.8f, 1.2f, 0.5f)}});
  SceneSDF sdf = buildSdf(s);
  ContactIndex ci = buildContacts(s);
  const int F = 7;
  std::vector<BodyParams> bodies(F, standing());
  for (int f = 0; f < F; ++f) {
    bodies[f].t = Vec3(0.03f * f, 0.04f, 0.02f * f);
    matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(-0.2f * f, 0, 0)), bodies[f].pose.data() + 6 * (2 - 1));
  }
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), bodies));
  pb.sdf = &sdf;
  pb.contacts = &ci;
  pb.anchors = {0, 6};
  MotionOptimizerOptions opt;
  opt.sampleVertices = 80;
  opt.partVertices = 6;
  opt.hardAnchors = false;  // the soft anchors' term is per chunk too
  const MotionStage st{1, 0.02f, 1.f, 1.f, 0.5f, 1.f};
  std::vector<MotionFrame> x = pb.frames;
  nn::Rng rng(5);
  for (MotionFrame& f : x) {
    for (int k = 0; k < 3; ++k) f.t[k] += rng.uniform(-0.02f, 0.02f);
    for (int k = 0; k < kPoseLatent; ++k) f.p[k] += rng.uniform(-0.2f, 0.2f);
  }
  opt.chunkFrames = 0;
  std::vector<MotionFrame> g0;
  const MotionEnergies e0 = evaluateMotion(pb, x, st, opt, &g0, true);
  BOOST_TEST(e0.collision > 0);
  BOOST_TEST(e0.smooth > 0);
  BOOST_TEST(e0.foot > 0);
  for (int chunk : {1, 2, 3, 5}) {
    opt.chunkFrames = chunk;
    std::vector<MotionFrame> g;
    const MotionEnergies e = evaluateMotion(pb, x, st, opt, &g, true);
    auto close = [](double a, double b) { return std::abs(a - b) <= 1e-5 * std::max(1.0, std::abs(b)); };
    BOOST_TEST(close(e.total, e0.total), "chunk " << chunk << ": total " << e.total << " vs " << e0.total);
    BOOST_TEST(close(e.collision, e0.collision));
    BOOST_TEST(close(e.contact, e0.contact));
    BOOST_TEST(close(e.smooth, e0.smooth), "chunk " << chunk << ": smooth " << e.smooth << " vs " << e0.smooth);
    BOOST_TEST(close(e.foot, e0.foot));
    BOOST_TEST(close(e.anchor, e0.anchor));
    float worst = 0, scale = 0;
    for (int f = 0; f < F; ++f) {
      worst = std::max({worst, (g[f].t - g0[f].t).cwiseAbs().maxCoeff(), (g[f].r - g0[f].r).cwiseAbs().maxCoeff(),
                        (g[f].p - g0[f].p).cwiseAbs().maxCoeff(), (g[f].h - g0[f].h).cwiseAbs().maxCoeff()});
      scale = std::max({scale, g0[f].t.cwiseAbs().maxCoeff(), g0[f].p.cwiseAbs().maxCoeff()});
    }
    BOOST_TEST(scale > 0);
    BOOST_TEST(worst <= 1e-4f * scale, "chunk " << chunk << ": gradient differs by " << worst << " (scale " << scale << ")");
  }
}

BOOST_AUTO_TEST_CASE(bad_input) {
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), std::vector<BodyParams>(3, standing())));
  MotionOptimizerOptions opt;
  opt.stages = {{1, 0.02f, 1, 1, 1, 1}};
  {
    MotionProblem q = pb;
    q.anchors = {3};
    BOOST_CHECK_THROW(optimizeMotion(q, opt), lm::Error);
  }
  {
    MotionProblem q = pb;
    q.frames[1].p[4] = std::nanf("");
    BOOST_CHECK_THROW(optimizeMotion(q, opt), lm::Error);
  }
  {
    MotionProblem q = pb;
    q.contactParts = {kContactFeet};
    BOOST_CHECK_THROW(optimizeMotion(q, opt), lm::Error);
  }
  {
    MotionProblem q = pb;
    q.prior = nullptr;
    BOOST_CHECK_THROW(optimizeMotion(q, opt), lm::Error);
  }
  {
    MotionProblem q = pb;
    q.frames.clear();
    BOOST_CHECK_THROW(optimizeMotion(q, opt), lm::Error);
  }
  MotionOptimizerOptions bad = opt;
  bad.stages[0].lr = 0;
  BOOST_CHECK_THROW(optimizeMotion(pb, bad), lm::Error);
  BOOST_CHECK_NO_THROW(optimizeMotion(pb, opt));  // no scene: only smoothness, foot, prior, input
  for (int n : {1, 2}) {  // too short for pivots (and, at 1, for smoothness)
    MotionProblem q = pb;
    q.frames.resize(n);
    MotionOptimizerResult r = optimizeMotion(q, opt);
    BOOST_TEST(r.frames.size() == size_t(n));
    BOOST_TEST(r.after.foot == 0.0);
  }
}

BOOST_AUTO_TEST_CASE(timing_six_seconds) {
  // 181 frames (6 s) of a body walking past an obstacle on a floor, default options.
  Scene s = boxesScene({{Vec3(-3, -0.3f, -3), Vec3(3, 0, 3)}, {Vec3(0.2f, 0, -0.4f), Vec3(0.9f, 0.45f, 0.4f)}});
  SceneSDF sdf = buildSdf(s);
  ContactIndex ci = buildContacts(s);
  const int F = 181;
  std::vector<BodyParams> bodies(F, standing());
  for (int f = 0; f < F; ++f) {
    const float th = 0.4f * std::sin(2.f * float(M_PI) * f / 30.f);
    matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(-th, 0, 0)), bodies[f].pose.data() + 6 * (1 - 1));
    matrixToRot6d<float>(axisAngleToMatrix<float>(Vec3(th, 0, 0)), bodies[f].pose.data() + 6 * (2 - 1));
    bodies[f].t = Vec3(0.01f * (f - 90), 0.02f, 0);
  }
  MotionProblem pb = problemFor(encodeMotionFrames(prior(), bodies));
  pb.sdf = &sdf;
  pb.contacts = &ci;
  for (int f = 0; f < F; f += 60) pb.anchors.push_back(f);
  const std::clock_t c0 = std::clock();
  MotionOptimizerResult r = optimizeMotion(pb);
  const double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
  BOOST_TEST_MESSAGE("181 frames, 20 + 50 iterations: " << r.seconds << " s wall, " << cpu << " s CPU (single thread); E_col "
                                                         << r.before.collision << " -> " << r.after.collision
                                                         << ", E_foot " << r.before.foot << " -> " << r.after.foot);
  BOOST_TEST(r.after.collision < r.before.collision);
  BOOST_TEST(r.after.foot < r.before.foot);
}
