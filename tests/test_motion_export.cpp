// Motion exports: motion JSON round trip, AMASS-style .npz read back with our
// npz reader, BVH read back with our BVH reader (joint positions), GLB of scene + body + sub-goal
// bodies through the Khronos validator; atomic writes and NaN rejection.
#define BOOST_TEST_MODULE motion_export
#include <boost/test/unit_test.hpp>

#include <tiny_gltf.h>

#include <array>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <sys/stat.h>
#include <sys/wait.h>

#include "error_of.h"
#include "longmotion/atomic_write.h"
#include "longmotion/mannequin.h"
#include "longmotion/motion_export.h"
#include "longmotion/npz.h"
#include "longmotion/rotations.h"

using namespace lm;

namespace {

const BodyModel& mannequin() {
  static const BodyModel m = buildMannequin();
  return m;
}

Vec6 rot6(const Vec3& w) {
  Vec6 x;
  matrixToRot6d<float>(axisAngleToMatrix<float>(w), x.data());
  return x;
}

// A seeded motion: random t, heading-ish root, joint rotations up to ~0.6 rad, random hands/β.
Motion randomMotion(int frames, uint32_t seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Motion m;
  m.fps = 30;
  for (int k = 0; k < kBetas; ++k) m.beta[k] = 0.5f * u(g);
  for (int f = 0; f < frames; ++f) {
    BodyParams p;
    p.t = Vec3(u(g), 0.05f * u(g), u(g));
    p.r = rot6(Vec3(0.2f * u(g), 3.0f * u(g), 0.2f * u(g)));
    for (int j = 0; j < kBodyJoints; ++j) p.pose.segment<6>(6 * j) = rot6(Vec3(0.6f * u(g), 0.6f * u(g), 0.6f * u(g)));
    for (int k = 0; k < 2 * kHandPca; ++k) p.hands[k] = u(g);
    p.beta = m.beta;
    m.frames.push_back(p);
  }
  return m;
}

std::string outPath(const std::string& name) { return std::string(LM_BINARY_DIR) + "/test_motion_export_" + name; }

bool exists(const std::string& p) {
  struct stat st;
  return stat(p.c_str(), &st) == 0;
}

std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor> jointsOf(const BodyParams& p0, const Eigen::Matrix<float, kBetas, 1>& beta,
                                                        BodyWorkspace& ws) {
  BodyParams p = p0;
  p.beta = beta;
  ForwardOptions o;
  o.vertices = false;
  bodyForward(mannequin(), p, ws, o);
  return ws.joints;
}

using testing_errors::errorOf;

}  // namespace

// ------------------------------------------------------------------ JSON

BOOST_AUTO_TEST_CASE(motion_json_round_trip_is_exact) {
  MotionDocument d;
  d.motion = randomMotion(7, 1);
  d.subgoalFrames = {0, 3, 6};
  d.metrics = {{"non_collision", 0.995}, {"sit_success", true}, {"timings_s", {{"cvae", 0.12}}}};
  const std::string path = outPath("motion.json");
  writeMotionJson(path, d);
  BOOST_TEST(!exists(path + ".tmp"));
  MotionDocument r = readMotionJson(path);
  BOOST_TEST(r.motion.fps == d.motion.fps);
  BOOST_TEST(r.body == "mannequin");
  BOOST_TEST(r.subgoalFrames == d.subgoalFrames);
  BOOST_TEST(r.metrics == d.metrics);
  BOOST_TEST((r.motion.beta == d.motion.beta));
  BOOST_REQUIRE_EQUAL(r.motion.numFrames(), 7);
  for (int f = 0; f < 7; ++f) {
    const BodyParams &a = d.motion.frames[size_t(f)], &b = r.motion.frames[size_t(f)];
    BOOST_TEST((a.t == b.t));
    BOOST_TEST((a.r == b.r));
    BOOST_TEST((a.pose == b.pose));
    BOOST_TEST((a.hands == b.hands));
    BOOST_TEST((b.beta == d.motion.beta));
  }
  // Short float text: 0.1f is written as 0.1, not 0.10000000149011612.
  MotionDocument s;
  s.motion.frames.resize(1);
  s.motion.frames[0].t = Vec3(0.1f, 0, 0);
  const std::string text = encodeMotionJson(s);
  BOOST_TEST(text.find("0.1") != std::string::npos);
  BOOST_TEST(text.find("0.10000000149") == std::string::npos);
  BOOST_TEST(text.find("\"format\": \"longmotion.motion\"") != std::string::npos);
  BOOST_TEST(text.find("metrics") == std::string::npos);  // empty metrics are left out
}

BOOST_AUTO_TEST_CASE(motion_json_rejects_bad_input) {
  MotionDocument d;
  d.motion = randomMotion(3, 2);
  const std::string good = encodeMotionJson(d);
  auto decodeErr = [&](const std::string& text) { return errorOf([&] { decodeMotionJson(text, "m.json"); }); };
  BOOST_TEST(decodeErr("{").find("m.json: not valid JSON") == 0);
  BOOST_TEST(decodeErr("[]").find("top level") != std::string::npos);
  nlohmann::json j = nlohmann::json::parse(good);
  auto with = [&](const char* key, nlohmann::json v) {
    nlohmann::json k = j;
    if (v.is_null()) k.erase(key);
    else k[key] = v;
    return decodeErr(k.dump());
  };
  BOOST_TEST(with("version", 2).find("newer") != std::string::npos);
  BOOST_TEST(with("format", "other").find("format") != std::string::npos);
  BOOST_TEST(with("frames", 4).find("\"t\" must be an array of 4 frames") != std::string::npos);
  BOOST_TEST(with("beta", nlohmann::json::array({1, 2})).find("beta") != std::string::npos);
  BOOST_TEST(with("pose", nullptr).find("missing \"pose\"") != std::string::npos);
  BOOST_TEST(with("subgoal_frames", nlohmann::json::array({0, 5})).find("subgoal_frames") != std::string::npos);
  BOOST_TEST(with("metrics", 3).find("metrics") != std::string::npos);
  nlohmann::json k = j;
  k["r"][1][2] = 1e300;  // overflows float
  BOOST_TEST(decodeErr(k.dump()).find("r[1]") != std::string::npos);
  // NaN in the motion: the writer names the file, frame and field, and writes nothing.
  d.motion.frames[2].hands[5] = std::nanf("");
  const std::string path = outPath("nan.json");
  std::remove(path.c_str());
  const std::string e = errorOf([&] { writeMotionJson(path, d); });
  BOOST_TEST_MESSAGE("NaN error: " << e);
  BOOST_TEST(e.find(path) == 0);
  BOOST_TEST(e.find("frame 2 hands") != std::string::npos);
  BOOST_TEST(!exists(path));
  BOOST_TEST(errorOf([&] { readMotionJson(outPath("missing.json")); }).find("cannot open") != std::string::npos);
}

// ------------------------------------------------------------------ AMASS npz

BOOST_AUTO_TEST_CASE(amass_npz_round_trip) {
  const Motion m = randomMotion(6, 3);
  const std::string path = outPath("amass.npz");
  writeAmassNpz(path, mannequin(), m);
  const auto a = readNpz(path);
  for (const char* key : {"trans", "root_orient", "pose_body", "pose_hand", "pose_jaw", "pose_eye", "poses", "betas",
                          "num_betas", "mocap_framerate", "mocap_frame_rate"})
    BOOST_TEST_CONTEXT(key) BOOST_TEST(a.count(key) == 1u);
  BOOST_TEST((a.at("trans").shape == std::vector<int64_t>{6, 3}));
  BOOST_TEST((a.at("pose_body").shape == std::vector<int64_t>{6, 63}));
  BOOST_TEST((a.at("pose_hand").shape == std::vector<int64_t>{6, 90}));
  BOOST_TEST((a.at("poses").shape == std::vector<int64_t>{6, 165}));
  BOOST_TEST((a.at("betas").shape == std::vector<int64_t>{10}));
  BOOST_TEST(a.at("mocap_framerate").shape.empty());
  BOOST_TEST(a.at("mocap_framerate").data[0] == 30.0);
  BOOST_TEST(a.at("num_betas").dtype == "<i8");
  BOOST_TEST(a.at("num_betas").data[0] == 10.0);
  const float eps = 1e-6f;
  for (int f = 0; f < 6; ++f) {
    const BodyParams& p = m.frames[size_t(f)];
    const double* tr = a.at("trans").data.data() + f * 3;
    for (int k = 0; k < 3; ++k) BOOST_TEST(float(tr[k]) == p.t[k]);
    // axis-angle → matrix equals the 6D rotation (root and every body joint)
    auto check = [&](const double* w, const float* six) {
      Mat3 R = axisAngleToMatrix<double>(V3<double>(w[0], w[1], w[2])).cast<float>();
      BOOST_TEST((R - rot6dToMatrix<float>(six)).cwiseAbs().maxCoeff() < 2e-6f);
    };
    check(a.at("root_orient").data.data() + f * 3, p.r.data());
    for (int j = 0; j < kBodyJoints; ++j) check(a.at("pose_body").data.data() + f * 63 + 3 * j, p.pose.data() + 6 * j);
    // pose_hand = mean + basisᵀ h (the hand model's per-joint axis-angle)
    HandPose l = mannequin().handMeanLeft + mannequin().handBasisLeft.transpose() * p.hands.head<kHandPca>();
    HandPose r = mannequin().handMeanRight + mannequin().handBasisRight.transpose() * p.hands.tail<kHandPca>();
    const double* ph = a.at("pose_hand").data.data() + f * 90;
    for (int k = 0; k < 45; ++k) {
      BOOST_TEST(std::abs(float(ph[k]) - l[k]) < eps);
      BOOST_TEST(std::abs(float(ph[45 + k]) - r[k]) < eps);
    }
    // poses = root | body | jaw | eyes | hands
    const double* P = a.at("poses").data.data() + f * 165;
    BOOST_TEST(P[0] == a.at("root_orient").data[size_t(f * 3)]);
    BOOST_TEST(P[3 + 62] == a.at("pose_body").data[size_t(f * 63 + 62)]);
    BOOST_TEST(P[66] == 0.0);
    BOOST_TEST(P[75 + 89] == ph[89]);
  }
  for (int k = 0; k < kBetas; ++k) BOOST_TEST(float(a.at("betas").data[size_t(k)]) == m.beta[k]);
  // Back to a Motion: same joints (axis-angle → 6D and the hand PCA projection are exact up to float).
  const Motion b = readAmassNpz(path, mannequin());
  BOOST_REQUIRE_EQUAL(b.numFrames(), 6);
  BOOST_TEST(b.fps == 30.0f);
  BodyWorkspace w1 = makeWorkspace(mannequin()), w2 = makeWorkspace(mannequin());
  double worst = 0, worstHand = 0;
  for (int f = 0; f < 6; ++f) {
    worst = std::max(worst, double((jointsOf(m.frames[size_t(f)], m.beta, w1) - jointsOf(b.frames[size_t(f)], b.beta, w2))
                                       .cwiseAbs().maxCoeff()));
    worstHand = std::max(worstHand, double((m.frames[size_t(f)].hands - b.frames[size_t(f)].hands).cwiseAbs().maxCoeff()));
  }
  BOOST_TEST_MESSAGE("npz -> motion: max joint error " << worst << " m, max hand coefficient error " << worstHand);
  BOOST_TEST(worst < 1e-5);
  BOOST_TEST(worstHand < 1e-3);
  // Errors name the file.
  BOOST_TEST(errorOf([&] { writeAmassNpz("/proc/no/such/dir/x.npz", mannequin(), m); }).find("/proc/no/such/dir/x.npz") == 0);
  auto arrays = a;
  arrays.erase("pose_body");
  BOOST_TEST(errorOf([&] { amassToMotion(arrays, mannequin(), "x.npz"); }).find("x.npz: missing array 'pose_body'") == 0);
}

// ------------------------------------------------------------------ BVH

BOOST_AUTO_TEST_CASE(bvh_round_trip_joint_positions) {
  Motion m = randomMotion(8, 4);
  // a gimbal-lock rotation (90° about y) on one joint and a big root turn across frames
  m.frames[3].pose.segment<6>(6 * 4) = rot6(Vec3(0, 1.57079633f, 0));
  m.frames[5].r = rot6(Vec3(0, 3.1f, 0));
  m.frames[6].r = rot6(Vec3(0, -3.1f, 0));
  for (double units : {100.0, 1.0}) {
    BvhExportOptions o;
    o.unitsPerMetre = units;
    const std::string path = outPath(units == 1.0 ? "motion_m.bvh" : "motion_cm.bvh");
    writeMotionBvh(path, mannequin(), m, o);
    BvhClip clip = loadBvh(path);
    BOOST_REQUIRE_EQUAL(clip.joints.size(), size_t(kJoints));
    BOOST_REQUIRE_EQUAL(clip.numFrames(), 8);
    BOOST_TEST(clip.frameTime == 1.0 / 30.0, boost::test_tools::tolerance(1e-8));  // 9 digits in the file
    // the file lists joints depth first: map them back by name
    std::array<int, kJoints> idx{};
    for (int j = 0; j < kJoints; ++j) {
      idx[size_t(j)] = clip.find(kJointNames[size_t(j)]);
      BOOST_REQUIRE_MESSAGE(idx[size_t(j)] >= 0, kJointNames[size_t(j)]);
    }
    for (int j = 1; j < kJoints; ++j)
      BOOST_TEST(clip.joints[size_t(idx[size_t(j)])].parent == idx[size_t(kJointParents[size_t(j)])]);
    BodyWorkspace ws = makeWorkspace(mannequin());
    BvhPose pose;
    double worst = 0;
    for (int f = 0; f < 8; ++f) {
      bvhPose(clip, f, 1.0 / units, pose);
      const auto J = jointsOf(m.frames[size_t(f)], m.beta, ws);
      for (int j = 0; j < kJoints; ++j)
        worst = std::max(worst, (pose.position[size_t(idx[size_t(j)])] - J.row(j).transpose().cast<double>()).norm());
    }
    BOOST_TEST_MESSAGE("BVH (" << units << " units/m) round trip: max joint error " << worst << " m");
    BOOST_TEST(worst < 1e-4);
  }
  // Rest pose: offsets are the shaped rest bones.
  BvhClip clip = motionToBvhClip(mannequin(), m);
  BodyWorkspace ws = makeWorkspace(mannequin());
  shapeBody(mannequin(), m.beta, ws);
  const Vec3d bone = (ws.restJoints.row(4) - ws.restJoints.row(1)).transpose().cast<double>() * 100.0;
  BOOST_TEST((clip.joints[4].offset - bone).norm() < 1e-4);
  BOOST_TEST(clip.joints[size_t(kLeftHandFirst + 2)].hasEndSite);  // left_index3 is a leaf
  Motion bad = m;
  bad.frames[1].t.x() = std::nanf("");
  BOOST_TEST(errorOf([&] { writeMotionBvh(outPath("bad.bvh"), mannequin(), bad); }).find("frame 1 t") != std::string::npos);
}

// ------------------------------------------------------------------ GLB

namespace {

bool validatorInstalled() {
  return exists(std::string(LM_SOURCE_DIR) + "/web/node_modules/gltf-validator/package.json");
}

int runValidator(const std::string& glbPath, std::string& output) {
  const std::string log = glbPath + ".validator.txt";
  const std::string cmd = "node '" + std::string(LM_SOURCE_DIR) + "/tests/js/validate_glb.mjs' '" + glbPath + "' > '" +
                          log + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  output = slurp(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

Scene roomScene() {
  std::vector<Vec3> v;
  std::vector<Eigen::Vector3i> f;
  Scene s;
  s.source = "test room";
  auto object = [&](const std::string& name, const std::string& cat, const Vec3& lo, const Vec3& hi) {
    const int first = int(f.size());
    appendBoxMesh(lo, hi, v, f);
    SceneObject o;
    o.name = name;
    o.category = cat;
    o.firstTriangle = first;
    o.triangleCount = int(f.size()) - first;
    s.objects.push_back(o);
  };
  object("floor", "floor", Vec3(-2, -0.05f, -2), Vec3(2, 0, 2));
  object("sofa", "sofa", Vec3(0.5f, 0, 0.5f), Vec3(1.5f, 0.45f, 1.1f));
  SceneObject empty;
  empty.name = "empty";
  s.objects.push_back(empty);  // no triangles: skipped
  s.vertices.resize(Eigen::Index(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) s.vertices.row(Eigen::Index(i)) = v[i].transpose();
  s.faces.resize(Eigen::Index(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) s.faces.row(Eigen::Index(i)) = f[i].transpose();
  s.faceObject.assign(f.size(), 0);
  for (size_t o = 0; o < s.objects.size(); ++o)
    for (int t = 0; t < s.objects[o].triangleCount; ++t) s.faceObject[size_t(s.objects[o].firstTriangle + t)] = int(o);
  s.updateObjectBounds();
  return s;
}

}  // namespace

BOOST_AUTO_TEST_CASE(glb_scene_body_and_subgoals_validate) {
  Motion m = randomMotion(10, 5);
  for (int f = 0; f < 10; ++f) m.frames[size_t(f)].t = Vec3(-1.0f + 0.1f * float(f), 0, 0);
  const Scene scene = roomScene();
  MotionGlbOptions o;
  o.scene = &scene;
  o.subgoalFrames = {0, 9};
  BodyParams extra;
  extra.t = Vec3(1, 0, -1);
  o.subgoalBodies = {extra};
  GlbContent c = makeMotionGlb(mannequin(), m, o);
  BOOST_REQUIRE_EQUAL(c.bodies.size(), 1u);
  BOOST_TEST(c.bodies[0].frames() == 10);
  BOOST_REQUIRE_EQUAL(c.meshes.size(), 5u);  // floor, sofa, 3 sub-goal bodies
  BOOST_TEST(c.meshes[0].name == "floor");
  BOOST_TEST(c.meshes[0].positions.rows() == 24);
  BOOST_TEST(c.meshes[2].name == "subgoal_0");
  BOOST_TEST(c.meshes[2].color[0] == c.meshes[2].color[1]);  // gray
  // the sub-goal body at frame 9 is the posed body of frame 9
  BodyWorkspace ws = makeWorkspace(mannequin());
  BodyParams p9 = m.frames[9];
  p9.beta = m.beta;
  bodyForward(mannequin(), p9, ws);
  BOOST_TEST((c.meshes[3].positions - ws.vertices).cwiseAbs().maxCoeff() < 1e-6f);
  BOOST_TEST((c.meshes[4].positions.colwise().mean() - ws.vertices.colwise().mean()).norm() > 1.0f);

  const std::string path = outPath("scene.glb");
  writeMotionGlb(path, mannequin(), m, o);
  const std::string bytes = slurp(path);
  tinygltf::TinyGLTF t;
  tinygltf::Model model;
  std::string err, warn;
  BOOST_REQUIRE_MESSAGE(t.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                               unsigned(bytes.size())),
                        err);
  BOOST_TEST(model.meshes.size() == 6u);
  BOOST_TEST(model.animations.size() == 1u);
  BOOST_TEST(model.skins.size() == 1u);
  if (!validatorInstalled()) {
    BOOST_TEST_MESSAGE("SKIPPED validator: web/node_modules/gltf-validator is missing (cd web && npm ci)");
  } else {
    std::string out;
    const int rc = runValidator(path, out);
    BOOST_TEST_MESSAGE("validator: " << out.substr(0, out.find('\n')));
    BOOST_CHECK_MESSAGE(rc == 0, out);
  }
  // Bad sub-goal frame and a NaN both fail with the file name.
  o.subgoalFrames = {10};
  BOOST_TEST(errorOf([&] { writeMotionGlb(outPath("bad.glb"), mannequin(), m, o); }).find("out of range") != std::string::npos);
  o.subgoalFrames = {};
  m.frames[4].r[0] = std::nanf("");
  const std::string e = errorOf([&] { writeMotionGlb(outPath("nan.glb"), mannequin(), m, o); });
  BOOST_TEST(e.find(outPath("nan.glb")) == 0);
  BOOST_TEST(e.find("frame 4 r") != std::string::npos);
}

BOOST_AUTO_TEST_CASE(atomic_write_replaces_and_reports) {
  const std::string path = outPath("sub/dir/atomic.txt");
  writeFileAtomically(path, "one");
  writeFileAtomically(path, "two");
  BOOST_TEST(slurp(path) == "two");
  const std::string e = errorOf([] { writeFileAtomically("/proc/no/such/file.txt", "x"); });
  BOOST_TEST(e.find("/proc/no/such/file.txt") == 0);
}
