// BVH parsing (channel orders, Euler orders, malformed files), writing, and retargeting: an exact
// round trip on a BVH written from our own skeleton, mirroring, and real CMU clips.
#define BOOST_TEST_MODULE bvh
#include <boost/test/unit_test.hpp>
#include <cstdlib>
#include <random>

#include "longmotion/bvh.h"
#include "longmotion/mannequin.h"
#include "longmotion/retarget.h"
#include "longmotion/rotations.h"

using namespace lm;

namespace {

const BodyModel& mannequin() {
  static const BodyModel m = buildMannequin();
  return m;
}

std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e ? e : std::string(LM_SOURCE_DIR) + "/../shared/data";
}

const char* kTwoJoint =
    "HIERARCHY\n"
    "ROOT root\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
    "  JOINT child\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Xrotation Yrotation Zrotation\n"
    "    End Site\n    {\n      OFFSET 0 0 5\n    }\n  }\n}\n"
    "MOTION\nFrames: 2\nFrame Time: 0.0333333\n"
    "1 2 3 0 0 0 0 0 0\n"
    "1 2 3 30 40 50 10 20 70\n";

Mat3d rx(double d) { return Eigen::AngleAxisd(d * M_PI / 180, Vec3d::UnitX()).toRotationMatrix(); }
Mat3d ry(double d) { return Eigen::AngleAxisd(d * M_PI / 180, Vec3d::UnitY()).toRotationMatrix(); }
Mat3d rz(double d) { return Eigen::AngleAxisd(d * M_PI / 180, Vec3d::UnitZ()).toRotationMatrix(); }

void expectError(const std::string& text, const std::string& mention) {
  try {
    parseBvh(text, "bad.bvh");
    BOOST_FAIL("no error for: " << mention);
  } catch (const Error& e) {
    const std::string w = e.what();
    BOOST_TEST(w.rfind("bad.bvh: line ", 0) == 0, w);
    BOOST_TEST(w.find(mention) != std::string::npos, w);
    BOOST_TEST(w.find('\n') == std::string::npos);
  }
}

}  // namespace

BOOST_AUTO_TEST_CASE(parses_channels_and_euler_orders) {
  BvhClip c = parseBvh(kTwoJoint, "two.bvh");
  BOOST_TEST(c.joints.size() == 2u);
  BOOST_TEST(c.numChannels == 9);
  BOOST_TEST(c.numFrames() == 2);
  BOOST_TEST(std::abs(c.frameTime - 0.0333333) < 1e-12);
  BOOST_TEST(c.joints[1].parent == 0);
  BOOST_TEST(c.joints[1].hasEndSite);
  BvhPose p;
  bvhPose(c, 1, 0.5, p);
  // root: ZYX order listed → R = Rz·Ry·Rx; child: XYZ listed → R = Rx·Ry·Rz
  const Mat3d R0 = rz(30) * ry(40) * rx(50);
  const Mat3d R1 = R0 * (rx(10) * ry(20) * rz(70));
  BOOST_TEST((p.position[0] - Vec3d(0.5, 1.0, 1.5)).norm() < 1e-12);
  BOOST_TEST((p.rotation[0] - R0).norm() < 1e-12);
  BOOST_TEST((p.position[1] - (p.position[0] + R0 * Vec3d(0, 5, 0))).norm() < 1e-12);
  BOOST_TEST((p.rotation[1] - R1).norm() < 1e-12);
  BOOST_TEST((p.tip[1] - (p.position[1] + R1 * Vec3d(0, 0, 2.5))).norm() < 1e-12);
  // rest pose ignores channels
  bvhPose(c, -1, 1.0, p);
  BOOST_TEST((p.position[1] - Vec3d(0, 10, 0)).norm() < 1e-12);
}

BOOST_AUTO_TEST_CASE(write_parse_round_trip) {
  BvhClip c = parseBvh(kTwoJoint, "two.bvh");
  BvhClip d = parseBvh(writeBvh(c), "again.bvh");
  BOOST_TEST(d.joints.size() == c.joints.size());
  BOOST_TEST((d.frames - c.frames).cwiseAbs().maxCoeff() < 1e-9);
  for (size_t j = 0; j < c.joints.size(); ++j) {
    BOOST_TEST(d.joints[j].name == c.joints[j].name);
    BOOST_TEST((d.joints[j].offset - c.joints[j].offset).norm() < 1e-12);
    BOOST_TEST(int(d.joints[j].channels.size()) == int(c.joints[j].channels.size()));
  }
}

BOOST_AUTO_TEST_CASE(malformed_files_fail_with_a_line_number) {
  const std::string good = kTwoJoint;
  auto replace = [&](const std::string& a, const std::string& b) {
    std::string s = good;
    s.replace(s.find(a), a.size(), b);
    return s;
  };
  expectError("", "end of file");
  expectError("HELLO", "HIERARCHY");
  expectError(replace("Xrotation Yrotation Zrotation", "Xrotation Yrotation Wrotation"), "unknown channel");
  expectError(replace("CHANNELS 3 X", "CHANNELS 9 X"), "CHANNELS");
  expectError(replace("Frames: 2", "Frames: 0"), "Frames");
  expectError(replace("Frame Time: 0.0333333", "Frame Time: -1"), "Frame Time");
  expectError(replace("10 20 70\n", "10 20\n"), "truncated");
  expectError(replace("10 20 70", "10 nan 70"), "nan");
  expectError(replace("10 20 70", "10 2x0 70"), "not a number");
  expectError(replace("MOTION", "MOTON"), "MOTION");
  expectError(good + "4 5 6\n", "more values");
  expectError(replace("    OFFSET 0 10 0\n", ""), "OFFSET");
  BOOST_CHECK_THROW(loadBvh("/nonexistent/file.bvh"), Error);
}

BOOST_AUTO_TEST_CASE(retargeting_round_trip_on_our_own_skeleton_is_exact) {
  // A BVH with our rest skeleton (β = 0) under iClone CC_Base names (cm), random local rotations.
  const BodyModel& m = mannequin();
  BodyWorkspace ws = makeWorkspace(m);
  shapeBody(m, Eigen::Matrix<float, kBetas, 1>::Zero(), ws);
  auto J = [&](int j) { return Vec3d(ws.restJoints.row(j).transpose().cast<double>()); };
  struct Node { const char* name; int ours; int parent; Vec3d pos; };
  std::vector<Node> nodes = {{"CC_Base_Hip", 0, -1, J(0)}};
  auto add = [&](const char* n, int ours, int parent, Vec3d pos) { nodes.push_back({n, ours, parent, pos}); return int(nodes.size()) - 1; };
  const int waist = add("CC_Base_Waist", 3, 0, J(3));
  const int sp1 = add("CC_Base_Spine01", 6, waist, J(6));
  const int sp2 = add("CC_Base_Spine02", 9, sp1, J(9));
  const int neck = add("CC_Base_NeckTwist01", 12, sp2, J(12));
  add("CC_Base_Head", 15, neck, J(15));
  for (int s = 0; s < 2; ++s) {
    const std::string L = s == 0 ? "L" : "R";
    static std::vector<std::string> names;  // keep the strings alive
    auto nm = [&](const std::string& x) { names.push_back("CC_Base_" + L + "_" + x); return names.back().c_str(); };
    names.reserve(64);
    const int thigh = add(nm("Thigh"), 1 + s, 0, J(1 + s));
    const int calf = add(nm("Calf"), 4 + s, thigh, J(4 + s));
    const int foot = add(nm("Foot"), 7 + s, calf, J(7 + s));
    const int toe = add(nm("ToeBase"), 10 + s, foot, J(10 + s));
    add(nm("MidToe1"), -1, toe, J(10 + s) + Vec3d(0, -0.01, 0.07));
    const int cla = add(nm("Clavicle"), 13 + s, sp2, J(13 + s));
    const int up = add(nm("Upperarm"), 16 + s, cla, J(16 + s));
    const int fo = add(nm("Forearm"), 18 + s, up, J(18 + s));
    const int hand = add(nm("Hand"), 20 + s, fo, J(20 + s));
    add(nm("Mid1"), -1, hand, J((s == 0 ? kLeftHandFirst : kRightHandFirst) + 3));
  }
  BvhClip clip;
  for (auto& n : nodes) {
    BvhJoint b;
    b.name = n.name;
    b.parent = n.parent;
    b.offset = 100.0 * (n.parent < 0 ? n.pos : Vec3d(n.pos - nodes[n.parent].pos));
    b.firstChannel = clip.numChannels;
    if (n.parent < 0) b.channels = {BvhChannel::Xposition, BvhChannel::Yposition, BvhChannel::Zposition};
    for (auto c : {BvhChannel::Zrotation, BvhChannel::Yrotation, BvhChannel::Xrotation}) b.channels.push_back(c);
    clip.numChannels += int(b.channels.size());
    clip.joints.push_back(b);
  }
  const int F = 40;
  clip.frameTime = 1.0 / 30.0;
  clip.frames.setZero(F, clip.numChannels);
  std::mt19937 rng(21);
  std::normal_distribution<double> n01(0, 1);
  std::vector<std::array<Mat3d, 22>> truth(F);
  for (int f = 0; f < F; ++f) {
    for (size_t j = 0; j < nodes.size(); ++j) {
      Mat3d R = Mat3d::Identity();
      if (nodes[j].ours >= 0) {
        R = axisAngleToMatrix<double>(Vec3d(n01(rng), n01(rng), n01(rng)) * 0.4);
        truth[f][nodes[j].ours] = R;
      }
      const Vec3d e = R.eulerAngles(2, 1, 0) * 180.0 / M_PI;  // R = Rz·Ry·Rx
      int c = clip.joints[j].firstChannel;
      if (j == 0) {
        clip.frames(f, c++) = 100.0 * 0.03 * f;  // walk along +x (the OFFSET holds the rest height)
        clip.frames(f, c++) = 0.0;
        clip.frames(f, c++) = 100.0 * 0.01 * f;
      }
      for (int k = 0; k < 3; ++k) clip.frames(f, c++) = e[k];
    }
  }
  clip = parseBvh(writeBvh(clip), "own.bvh");  // through the text format too
  RetargetOptions o;
  o.fitBeta = false;
  o.trimGlitches = false;  // independent random poses per frame would read as capture glitches
  RetargetReport rep;
  Motion mo = retargetBvh(clip, m, o, &rep, "own.bvh");
  BOOST_TEST((rep.convention == BvhConvention::IcloneCC));
  BOOST_REQUIRE(mo.numFrames() == F);
  BOOST_TEST(std::abs(rep.legScale - 1.0) < 1e-6);
  BOOST_TEST(rep.boneLengthRmsM < 1e-5);
  BOOST_TEST(rep.boneDirectionCosP05 > 0.99999);
  BOOST_TEST(rep.offsetDirectionCosP05 > 0.99999);  // same skeleton: even the offsets agree
  double maxAngle = 0;
  for (int f = 0; f < F; ++f) {
    for (int j = 0; j < 22; ++j) {
      const float* x = j == 0 ? mo.frames[f].r.data() : mo.frames[f].pose.data() + 6 * (j - 1);
      const Mat3d R = rot6dToMatrix(x).cast<double>();
      const double ang = matrixToAxisAngle<double>(Mat3d(R.transpose() * truth[f][j])).norm();
      maxAngle = std::max(maxAngle, ang);
    }
    // horizontal root path unchanged (the vertical is the floor clean-up's)
    const Vec3d root = (mo.frames[f].t.cast<double>() + J(0));
    BOOST_TEST(std::abs(root.x() - 0.03 * f - J(0).x()) < 1e-4);
    BOOST_TEST(std::abs(root.z() - 0.01 * f - J(0).z()) < 1e-4);
  }
  BOOST_TEST(maxAngle < 1e-4, "max rotation error " << maxAngle << " rad");
}

BOOST_AUTO_TEST_CASE(mirror_twice_is_identity_and_swaps_sides) {
  const BodyModel& m = mannequin();
  Motion mo;
  std::mt19937 rng(4);
  std::normal_distribution<float> n01(0, 1);
  for (int f = 0; f < 5; ++f) {
    BodyParams p;
    for (int j = 0; j <= kBodyJoints; ++j) {
      float* x = j == 0 ? p.r.data() : p.pose.data() + 6 * (j - 1);
      matrixToRot6d<float>(axisAngleToMatrix<float>(0.5f * Vec3(n01(rng), n01(rng), n01(rng))), x);
    }
    p.t = Vec3(n01(rng), 0, n01(rng));
    for (int k = 0; k < 2 * kHandPca; ++k) p.hands[k] = n01(rng);
    mo.frames.push_back(p);
  }
  Motion mm = mirrorMotion(mirrorMotion(mo));
  for (int f = 0; f < 5; ++f) {
    BOOST_TEST((mm.frames[f].pose - mo.frames[f].pose).cwiseAbs().maxCoeff() < 1e-5f);
    BOOST_TEST((mm.frames[f].t - mo.frames[f].t).norm() < 1e-6f);
    BOOST_TEST((mm.frames[f].hands - mo.frames[f].hands).norm() < 1e-6f);
  }
  // the mirrored body's joints are the mirror image of the original's (symmetric default body)
  Motion mi = mirrorMotion(mo);
  BodyWorkspace a = makeWorkspace(m), b = makeWorkspace(m);
  ForwardOptions jo;
  jo.vertices = false;
  bodyForward(m, mo.frames[2], a, jo);
  bodyForward(m, mi.frames[2], b, jo);
  for (int j = 0; j < kJoints; ++j) {
    const std::string n = kJointNames[j];
    std::string o = n.rfind("left_", 0) == 0 ? "right_" + n.substr(5) : n.rfind("right_", 0) == 0 ? "left_" + n.substr(6) : n;
    int k = 0;
    while (o != kJointNames[k]) ++k;
    const Vec3 pa = a.joints.row(j).transpose(), pb = b.joints.row(k).transpose();
    BOOST_TEST((Vec3(-pa.x(), pa.y(), pa.z()) - pb).norm() < 1e-4f, n);
  }
}

BOOST_AUTO_TEST_CASE(real_cmu_clips_of_each_skeleton) {
  const std::string d = dataDir() + "/mocap/cmu/";
  struct Case { std::string file; BvhConvention conv; };
  const std::vector<Case> cases = {{"16_15.bvh", BvhConvention::CmuAsf},
                                   {"mb_friendly/75_18.bvh", BvhConvention::CmuMotionBuilder},
                                   {"daz_friendly/02_04.bvh", BvhConvention::DazFriendly}};
  for (auto& c : cases) {
    const BvhClip clip = loadBvh(d + c.file);
    RetargetReport rep;
    Motion mo = retargetBvh(clip, mannequin(), RetargetOptions{}, &rep, c.file);
    BOOST_TEST((rep.convention == c.conv), c.file);
    BOOST_TEST(rep.boneDirectionCosP05 >= 0.98, c.file << " cos p05 " << rep.boneDirectionCosP05);
    BOOST_TEST(std::abs(rep.footFloorErrM) <= 0.03, c.file << " foot floor " << rep.footFloorErrM);
    BOOST_TEST(mo.fps == 30.0f);
    const double expectS =
        (clip.numFrames() - 1 - (c.conv == BvhConvention::CmuAsf ? 0 : 1) - rep.trimmedFrames) * clip.frameTime;
    BOOST_TEST(rep.trimmedFrames <= clip.numFrames() / 5);
    BOOST_TEST(std::abs(mo.seconds() - expectS) < 1.0 / 30.0 + 1e-9, c.file);
    for (auto& p : mo.frames) {
      BOOST_TEST(p.pose.allFinite());
      BOOST_TEST(p.t.allFinite());
    }
    BOOST_TEST(mo.beta.cwiseAbs().maxCoeff() <= 3.0f);
  }
  // the walk moves forward at walking speed
  Motion w = retargetBvh(loadBvh(d + "16_15.bvh"), mannequin(), RetargetOptions{}, nullptr, "16_15");
  const Vec3 a = w.frames.front().t, b = w.frames.back().t;
  const double speed = Eigen::Vector2f(b.x() - a.x(), b.z() - a.z()).norm() / w.seconds();
  BOOST_TEST(speed > 0.8);
  BOOST_TEST(speed < 1.6);
}

BOOST_AUTO_TEST_CASE(capture_glitches_at_clip_ends_are_dropped) {
  // 16_15's first two frames hold the left arm in the rest pose (a conversion artefact): trimmed
  const BvhClip clip = loadBvh(dataDir() + "/mocap/cmu/16_15.bvh");
  RetargetReport rep;
  Motion m = retargetBvh(clip, mannequin(), RetargetOptions{}, &rep, "16_15");
  BOOST_TEST(rep.trimmedFrames == 2);
  RetargetOptions keep;
  keep.trimGlitches = false;
  RetargetReport rep2;
  Motion all = retargetBvh(clip, mannequin(), keep, &rep2, "16_15");
  BOOST_TEST(rep2.trimmedFrames == 0);
  BOOST_TEST(all.numFrames() >= m.numFrames());
  // the kept first frame has the left elbow below the shoulder (arm down), not out in a T
  BodyWorkspace ws = makeWorkspace(mannequin());
  ForwardOptions jo;
  jo.vertices = false;
  bodyForward(mannequin(), m.frames[0], ws, jo);
  BOOST_TEST(ws.joints(18, 1) < ws.joints(16, 1) - 0.15f);
}

BOOST_AUTO_TEST_CASE(unknown_skeleton_is_a_clear_error) {
  BvhClip c = parseBvh(kTwoJoint, "two.bvh");
  try {
    retargetBvh(c, mannequin(), RetargetOptions{}, nullptr, "two.bvh");
    BOOST_FAIL("no error");
  } catch (const Error& e) {
    BOOST_TEST(std::string(e.what()).find("two.bvh: unknown skeleton") == 0, e.what());
  }
}
