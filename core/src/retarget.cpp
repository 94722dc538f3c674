// BVH → body retargeting (see retarget.h for the method).
#include "longmotion/retarget.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "longmotion/rotations.h"

namespace lm {

namespace {

// A source point: a joint position, a joint's End Site ("end:<joint>"), or none ("").
struct Spec {
  BvhConvention conv;
  const char* name;
  const char* detect;     // a joint name only this convention has
  double unit;            // file units → metres
  int skip;               // leading T-pose frames
  std::vector<const char*> spine;  // pelvis … neck base, in order (positions)
  const char* head;
  const char* headTip;
  // per side (left, right): hip, knee, ankle, toe ("" = placed on the foot), toeTip, collar,
  // shoulder, elbow, wrist, handTip
  const char* side[2][10];
};

// The joint maps. SMPL-X joint ← source joint; spine1–3 are placed along `spine` by arc length.
const std::vector<Spec>& conventions() {
  static const std::vector<Spec> k = {
      {BvhConvention::CmuAsf, "cmu-asf", "lfemur", 0.056444, 0,
       {"hip", "lowerback", "upperback", "thorax", "lowerneck"}, "head", "end:head",
       {{"lfemur", "ltibia", "lfoot", "ltoes", "end:ltoes", "lclavicle", "lhumerus", "lradius", "lwrist", "lfingers"},
        {"rfemur", "rtibia", "rfoot", "rtoes", "end:rtoes", "rclavicle", "rhumerus", "rradius", "rwrist", "rfingers"}}},
      {BvhConvention::CmuMotionBuilder, "cmu-motionbuilder", "LeftUpLeg", 0.056444, 1,
       {"Hips", "LowerBack", "Spine", "Spine1", "Neck"}, "Head", "end:Head",
       {{"LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "end:LeftToeBase", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftHandIndex1"},
        {"RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "end:RightToeBase", "RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightHandIndex1"}}},
      {BvhConvention::DazFriendly, "daz-friendly", "lThigh", 0.01, 1,
       {"hip", "abdomen", "chest", "neck"}, "head", "",
       {{"lThigh", "lShin", "lFoot", "", "end:lFoot", "lCollar", "lShldr", "lForeArm", "lHand", "lMid1"},
        {"rThigh", "rShin", "rFoot", "", "end:rFoot", "rCollar", "rShldr", "rForeArm", "rHand", "rMid1"}}},
      {BvhConvention::IcloneCC, "iclone-cc", "CC_Base_L_Thigh", 0.01, 0,
       {"CC_Base_Hip", "CC_Base_Waist", "CC_Base_Spine01", "CC_Base_Spine02", "CC_Base_NeckTwist01"}, "CC_Base_Head", "",
       {{"CC_Base_L_Thigh", "CC_Base_L_Calf", "CC_Base_L_Foot", "CC_Base_L_ToeBase", "CC_Base_L_MidToe1", "CC_Base_L_Clavicle",
         "CC_Base_L_Upperarm", "CC_Base_L_Forearm", "CC_Base_L_Hand", "CC_Base_L_Mid1"},
        {"CC_Base_R_Thigh", "CC_Base_R_Calf", "CC_Base_R_Foot", "CC_Base_R_ToeBase", "CC_Base_R_MidToe1", "CC_Base_R_Clavicle",
         "CC_Base_R_Upperarm", "CC_Base_R_Forearm", "CC_Base_R_Hand", "CC_Base_R_Mid1"}}},
  };
  return k;
}

const Spec& specOf(BvhConvention c) {
  for (auto& s : conventions())
    if (s.conv == c) return s;
  return conventions()[0];
}

// Target points: the 22 body joints + 5 tips (left toe, right toe, head, left hand, right hand).
constexpr int kTargets = 27;
constexpr int kTipToe[2] = {22, 23}, kTipHead = 24, kTipHand[2] = {25, 26};

struct SourcePoint {
  int joint = -1;      // source joint index (position, or End Site if end)
  bool end = false;
  int owner = -1;      // source joint whose rotation drives the bone starting here
  // arc-length point on the spine polyline (joint = −1): segment index and fraction
  int seg = -1;
  double frac = 0;
  int lerpA = -1, lerpB = -1;  // toe placed on the foot: lerp(A position, B end, frac)
  bool valid() const { return joint >= 0 || seg >= 0 || lerpA >= 0; }
};

struct Mapping {
  std::vector<int> spineJoints;
  std::array<SourcePoint, kTargets> pt;
};

// Children of each of our 22 body joints, by target index (tips for the leaves).
const std::array<std::vector<int>, 22>& boneChildren() {
  static const std::array<std::vector<int>, 22> c = {{
      {1, 2, 3}, {4}, {5}, {6}, {7}, {8}, {9}, {10}, {11}, {12, 13, 14}, {kTipToe[0]}, {kTipToe[1]},
      {15}, {16}, {17}, {kTipHead}, {18}, {19}, {20}, {21}, {kTipHand[0]}, {kTipHand[1]}}};
  return c;
}

Vec3d pointOf(const SourcePoint& s, const Mapping& m, const BvhPose& p) {
  if (s.joint >= 0) return s.end ? p.tip[s.joint] : p.position[s.joint];
  if (s.lerpA >= 0) return (1 - s.frac) * p.position[s.lerpA] + s.frac * p.tip[s.lerpB];
  const Vec3d a = p.position[m.spineJoints[s.seg]], b = p.position[m.spineJoints[s.seg + 1]];
  return (1 - s.frac) * a + s.frac * b;
}

int need(const BvhClip& clip, const std::string& name, const std::string& what) {
  const int j = clip.find(name);
  if (j < 0) throw Error(what + ": joint '" + name + "' is missing for this skeleton convention");
  return j;
}

SourcePoint named(const BvhClip& clip, const std::string& spec, const std::string& what) {
  SourcePoint s;
  if (spec.empty()) return s;
  if (spec.rfind("end:", 0) == 0) {
    s.joint = need(clip, spec.substr(4), what);
    if (!clip.joints[s.joint].hasEndSite) throw Error(what + ": joint '" + spec.substr(4) + "' has no End Site");
    s.end = true;
  } else {
    s.joint = need(clip, spec, what);
  }
  s.owner = s.joint;
  return s;
}

// our rest positions of the 27 targets (joints + tips) at β
std::array<Vec3d, kTargets> ourRest(const BodyWorkspace& ws) {
  std::array<Vec3d, kTargets> r;
  for (int j = 0; j < 22; ++j) r[j] = ws.restJoints.row(j).transpose().cast<double>();
  for (int s = 0; s < 2; ++s) {
    r[kTipToe[s]] = r[10 + s] + Vec3d(0, -0.01, 0.07);
    const int middle1 = (s == 0 ? kLeftHandFirst : kRightHandFirst) + 3;
    r[kTipHand[s]] = ws.restJoints.row(middle1).transpose().cast<double>();
  }
  r[kTipHead] = r[15] + Vec3d(0, 0.15, 0.02);
  return r;
}

Mat3d minimalRotation(const Vec3d& from, const Vec3d& to) {
  const Vec3d a = from.normalized(), b = to.normalized();
  return Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
}

// Rotation taking a1 exactly onto b1, then turning about b1 so that a2 comes as close to b2
// as possible (used where a joint has a main bone and a side axis: pelvis, upper spine).
Mat3d alignPrimarySecondary(const Vec3d& a1, const Vec3d& b1, const Vec3d& a2, const Vec3d& b2) {
  const Mat3d R1 = minimalRotation(a1, b1);
  const Vec3d axis = b1.normalized();
  Vec3d p = R1 * a2, q = b2;
  p -= axis * axis.dot(p);
  q -= axis * axis.dot(q);
  if (p.norm() < 1e-9 || q.norm() < 1e-9) return R1;
  const double ang = std::atan2(axis.dot(p.cross(q)), p.dot(q));
  return Eigen::AngleAxisd(ang, axis).toRotationMatrix() * R1;
}

Mapping buildMapping(const BvhClip& clip, const Spec& sp, const std::array<Vec3d, kTargets>& rest, const std::string& what) {
  Mapping m;
  for (const char* n : sp.spine) m.spineJoints.push_back(need(clip, n, what));
  m.pt[0] = named(clip, sp.spine[0], what);
  m.pt[12] = named(clip, sp.spine.back(), what);
  m.pt[15] = named(clip, sp.head, what);
  m.pt[kTipHead] = named(clip, sp.headTip, what);
  // spine1..3 at our arc-length fractions along the source spine polyline (rest pose)
  BvhPose p;
  bvhPose(clip, -1, sp.unit, p);
  std::vector<double> cum = {0};
  for (size_t k = 1; k < m.spineJoints.size(); ++k)
    cum.push_back(cum.back() + (p.position[m.spineJoints[k]] - p.position[m.spineJoints[k - 1]]).norm());
  const double ours[4] = {0, (rest[3] - rest[0]).norm(), (rest[6] - rest[3]).norm(), (rest[9] - rest[6]).norm()};
  const double ourTotal = ours[1] + ours[2] + ours[3] + (rest[12] - rest[9]).norm();
  double acc = 0;
  const int spineTargets[3] = {3, 6, 9};
  for (int k = 0; k < 3; ++k) {
    acc += ours[k + 1];
    const double want = acc / ourTotal * cum.back();
    size_t seg = 0;
    // a point at (or within rounding of) a segment's end belongs to the next segment, whose
    // joint is the one that rotates the bone starting there
    while (seg + 2 < cum.size() && cum[seg + 1] < want + 1e-9) ++seg;
    const double len = cum[seg + 1] - cum[seg];
    SourcePoint s;
    s.seg = int(seg);
    s.frac = len > 1e-9 ? std::clamp((want - cum[seg]) / len, 0.0, 1.0) : 0.0;
    s.owner = m.spineJoints[seg];
    m.pt[spineTargets[k]] = s;
  }
  for (int side = 0; side < 2; ++side) {
    const auto& n = sp.side[side];
    m.pt[1 + side] = named(clip, n[0], what);
    m.pt[4 + side] = named(clip, n[1], what);
    m.pt[7 + side] = named(clip, n[2], what);
    m.pt[kTipToe[side]] = named(clip, n[4], what);
    if (std::string(n[3]).empty()) {  // no toe joint: place it on the foot at our proportion
      SourcePoint s;
      s.lerpA = need(clip, n[2], what);
      s.lerpB = m.pt[kTipToe[side]].joint;
      const double a = (rest[10 + side] - rest[7 + side]).norm(), b = (rest[kTipToe[side]] - rest[10 + side]).norm();
      s.frac = a / (a + b);
      s.owner = s.lerpA;
      m.pt[10 + side] = s;
    } else {
      m.pt[10 + side] = named(clip, n[3], what);
    }
    m.pt[13 + side] = named(clip, n[5], what);
    m.pt[16 + side] = named(clip, n[6], what);
    m.pt[18 + side] = named(clip, n[7], what);
    m.pt[20 + side] = named(clip, n[8], what);
    m.pt[kTipHand[side]] = named(clip, n[9], what);
  }
  return m;
}

using Beta = Eigen::Matrix<float, kBetas, 1>;

// Bones whose lengths drive the β fit (our target index pairs).
const std::vector<std::pair<int, int>>& fitBones() {
  static const std::vector<std::pair<int, int>> b = {{1, 4}, {2, 5}, {4, 7}, {5, 8}, {16, 18}, {17, 19}, {18, 20},
                                                     {19, 21}, {0, 3}, {3, 6}, {6, 9}, {9, 12}, {12, 15}, {1, 2},
                                                     {16, 17}, {13, 16}, {14, 17}};
  return b;
}

Beta fitBeta(const BodyModel& model, const std::vector<double>& target, double* rms) {
  // J(β) = J0 + D β is linear (shape blend then regression): Gauss–Newton on bone lengths
  const int V = model.numVertices();
  Eigen::MatrixXf D(kJoints * 3, kBetas);
  for (int b = 0; b < kBetas; ++b) {
    Points dv = Eigen::Map<const Points>(model.shapeDirs.col(b).data(), V, 3);
    Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor> dj = model.jointRegressor * dv;
    for (int j = 0; j < kJoints; ++j)
      for (int c = 0; c < 3; ++c) D(3 * j + c, b) = dj(j, c);
  }
  const Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor> J0 = model.jointRegressor * model.vTemplate;
  Eigen::Matrix<double, kBetas, 1> beta = Eigen::Matrix<double, kBetas, 1>::Zero();
  const auto& bones = fitBones();
  const double lambda = 2e-5;  // keeps β near the mean where the data say little
  for (int it = 0; it < 8; ++it) {
    Eigen::MatrixXd Jac(bones.size(), kBetas);
    Eigen::VectorXd r(bones.size());
    for (size_t k = 0; k < bones.size(); ++k) {
      const int a = bones[k].first, c = bones[k].second;
      Vec3d bv = (J0.row(c) - J0.row(a)).transpose().cast<double>();
      Eigen::Matrix<double, 3, kBetas> B = (D.middleRows<3>(3 * c) - D.middleRows<3>(3 * a)).cast<double>();
      bv += B * beta;
      const double len = bv.norm();
      r[k] = len - target[k];
      Jac.row(k) = (bv / len).transpose() * B;
    }
    if (rms) *rms = std::sqrt(r.squaredNorm() / r.size());
    Eigen::Matrix<double, kBetas, kBetas> H = Jac.transpose() * Jac + lambda * Eigen::Matrix<double, kBetas, kBetas>::Identity();
    Eigen::Matrix<double, kBetas, 1> g = Jac.transpose() * r + lambda * beta;
    beta -= H.ldlt().solve(g);
    beta = beta.cwiseMax(-3.0).cwiseMin(3.0);
  }
  return beta.cast<float>();
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double x = q * (v.size() - 1);
  const size_t i = size_t(std::floor(x));
  const double f = x - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

}  // namespace

const char* conventionName(BvhConvention c) { return specOf(c).name; }

BvhConvention detectConvention(const BvhClip& clip, const std::string& what) {
  for (auto& s : conventions())
    if (clip.find(s.detect) >= 0) return s.conv;
  throw Error(what + ": unknown skeleton (root '" + clip.joints[0].name +
              "'); supported: CMU ASF, CMU MotionBuilder-friendly, DAZ-friendly, iClone CC_Base");
}

Motion retargetBvh(const BvhClip& clip, const BodyModel& model, const RetargetOptions& opts, RetargetReport* report,
                   const std::string& what) {
  const Spec& sp = specOf(detectConvention(clip, what));
  int skip = opts.skipFrames >= 0 ? opts.skipFrames : sp.skip;
  int nSrc = clip.numFrames() - skip;
  if (nSrc < 2) throw Error(what + ": fewer than 2 motion frames");
  if (!(opts.fps >= 1 && opts.fps <= 240)) throw Error(what + ": output fps out of range [1, 240]");
  const double srcFps = 1.0 / clip.frameTime;

  // --- β from the subject's bone lengths (rest pose: offsets only)
  BodyWorkspace ws = makeWorkspace(model);
  shapeBody(model, Beta::Zero(), ws);
  Mapping map = buildMapping(clip, sp, ourRest(ws), what);
  BvhPose pose;
  bvhPose(clip, -1, sp.unit, pose);
  std::array<Vec3d, kTargets> srcRest;
  for (int t = 0; t < kTargets; ++t)
    srcRest[t] = map.pt[t].valid() ? pointOf(map.pt[t], map, pose) : Vec3d::Zero();
  std::vector<double> lengths;
  for (auto [a, c] : fitBones()) lengths.push_back((srcRest[c] - srcRest[a]).norm());
  double rms = 0;
  Beta beta = opts.fitBeta ? fitBeta(model, lengths, &rms) : Beta::Zero();
  shapeBody(model, beta, ws);
  const std::array<Vec3d, kTargets> rest = ourRest(ws);
  if (!opts.fitBeta) {
    double s = 0;
    for (size_t k = 0; k < fitBones().size(); ++k) {
      const double d = (rest[fitBones()[k].second] - rest[fitBones()[k].first]).norm() - lengths[k];
      s += d * d;
    }
    rms = std::sqrt(s / fitBones().size());
  }
  auto legLen = [](const std::array<Vec3d, kTargets>& P) {
    return 0.5 * ((P[4] - P[1]).norm() + (P[7] - P[4]).norm() + (P[5] - P[2]).norm() + (P[8] - P[5]).norm());
  };
  const double legScale = legLen(rest) / std::max(1e-6, legLen(srcRest));

  // --- rest alignment: our rest bone direction → the source's rest bone direction (single-child
  // joints; the pelvis and spine3 are solved from directions alone, below)
  const auto& children = boneChildren();
  // our bone (j → its child) and the source's, when the source bone is not degenerate
  auto boneDirs = [&](int j, const std::array<Vec3d, kTargets>& P, Vec3d& ours, Vec3d& theirs) {
    const int c = children[j][0];
    if (!map.pt[c].valid() || (P[c] - P[j]).norm() < 1e-3) return false;
    ours = rest[c] - rest[j];
    theirs = P[c] - P[j];
    return true;
  };
  std::array<Mat3d, 22> C;
  std::array<bool, 22> hasDir;
  for (int j = 0; j < 22; ++j) {
    Vec3d a, b;
    hasDir[j] = boneDirs(j, srcRest, a, b);
    C[j] = hasDir[j] ? minimalRotation(a, b) : Mat3d::Identity();
  }

  // --- capture glitches at the clip ends (CMU conversions carry a few: a first frame with the
  // root a metre off, an arm still in the T-pose): drop leading / trailing frames from which a
  // mapped point jumps faster than 15 m/s, at most 10 % of the clip at each end.
  int trimmed = 0;
  if (opts.trimGlitches) {
    const double maxStep = 15.0 * clip.frameTime;
    std::array<Vec3d, kTargets> A, B;
    auto points = [&](int f, std::array<Vec3d, kTargets>& P) {
      bvhPose(clip, f + skip, sp.unit, pose);
      for (int t = 0; t < kTargets; ++t) P[t] = map.pt[t].valid() ? pointOf(map.pt[t], map, pose) : Vec3d::Zero();
    };
    auto jump = [&](int f) {  // between source frames f and f + 1
      points(f, A);
      points(f + 1, B);
      for (int t = 0; t < kTargets; ++t)
        if ((A[t] - B[t]).norm() > maxStep) return true;
      return false;
    };
    const int limit = std::max(1, nSrc / 10);
    int begin = 0, end = nSrc;
    for (int f = 0; f < limit && f + 1 < nSrc; ++f)
      if (jump(f)) begin = f + 1;
    for (int f = nSrc - 2; f >= std::max(begin, nSrc - 1 - limit); --f)
      if (jump(f)) end = f + 1;
    if (end - begin < 2) throw Error(what + ": fewer than 2 frames without capture glitches");
    trimmed = nSrc - (end - begin);
    skip += begin;
    nSrc = end - begin;
  }

  // --- per source frame: global rotations, then local 6D parameters
  struct Frame {
    std::array<Eigen::Quaterniond, 22> local;
    Vec3d root;
  };
  std::vector<Frame> src(nSrc);
  std::vector<std::array<Vec3d, kTargets>> srcPts(nSrc);
  for (int f = 0; f < nSrc; ++f) {
    bvhPose(clip, f + skip, sp.unit, pose);
    auto& P = srcPts[f];
    for (int t = 0; t < kTargets; ++t) P[t] = map.pt[t].valid() ? pointOf(map.pt[t], map, pose) : Vec3d::Zero();
    std::array<Mat3d, 22> G;
    for (int j = 0; j < 22; ++j) {
      if (j == 0 || j == 9) {  // main bone up the spine exact, side axis (hips / collars) as close as possible
        const int up = j == 0 ? 3 : 12, l = j == 0 ? 1 : 13, r = j == 0 ? 2 : 14;
        G[j] = alignPrimarySecondary(rest[up] - rest[j], P[up] - P[j], rest[l] - rest[r], P[l] - P[r]);
        continue;
      }
      const int owner = map.pt[j].owner >= 0 ? map.pt[j].owner : 0;
      const Mat3d g0 = pose.rotation[owner] * C[j];
      Vec3d a, b;
      if (hasDir[j] && boneDirs(j, P, a, b))
        G[j] = minimalRotation(g0 * a, b) * g0;  // exact direction, twist from the source
      else
        G[j] = g0;
    }
    for (int j = 0; j < 22; ++j) {
      const Mat3d L = j == 0 ? G[0] : Mat3d(G[kJointParents[j]].transpose() * G[j]);
      src[f].local[j] = matrixToQuaternion<double>(L);
    }
    src[f].root = P[0] * legScale;
  }

  // --- resample to the output rate: slerp rotations, lerp the root
  Motion out;
  out.fps = opts.fps;
  out.beta = beta;
  const double duration = (nSrc - 1) / srcFps;
  const int nOut = std::max(2, int(std::floor(duration * opts.fps + 1e-6)) + 1);
  const Vec3d J0 = rest[0];
  std::vector<double> srcIndex(nOut);
  for (int k = 0; k < nOut; ++k) {
    const double u = std::min(double(nSrc - 1), k / double(opts.fps) * srcFps);
    srcIndex[k] = u;
    const int i0 = std::min(int(std::floor(u)), nSrc - 2);
    const double a = u - i0;
    BodyParams p;
    p.beta = beta;
    for (int j = 0; j < 22; ++j) {
      Eigen::Quaterniond q = slerp(src[i0].local[j], src[i0 + 1].local[j], a);
      Eigen::Matrix<float, 6, 1> x;
      matrixToRot6d<float>(q.toRotationMatrix().cast<float>(), x.data());
      if (j == 0) p.r = x; else p.pose.segment<6>(6 * (j - 1)) = x;
    }
    p.t = ((1 - a) * src[i0].root + a * src[i0 + 1].root - J0).cast<float>();
    out.frames.push_back(p);
  }

  // --- floor: shift so the lowest foot points stand on y = 0 (5th percentile over frames)
  std::vector<int> sole[2];
  for (int s = 0; s < 2; ++s) {
    auto it = model.contactParts.find(s == 0 ? "left_foot_sole" : "right_foot_sole");
    if (it != model.contactParts.end()) sole[s] = it->second;
  }
  if (sole[0].empty() || sole[1].empty()) throw Error(what + ": the body has no foot sole vertices");
  std::vector<std::array<double, 2>> footLow(nOut);
  std::vector<std::array<Vec3d, 2>> footC(nOut);
  std::vector<double> lows;
  std::vector<double> cosines, offsetCosines;
  for (int k = 0; k < nOut; ++k) {
    bodyForward(model, out.frames[k], ws);
    for (int s = 0; s < 2; ++s) {
      double lo = 1e9;
      Vec3d c = Vec3d::Zero();
      for (int v : sole[s]) {
        lo = std::min(lo, double(ws.vertices(v, 1)));
        c += ws.vertices.row(v).transpose().cast<double>();
      }
      footLow[k][s] = lo;
      footC[k][s] = c / double(sole[s].size());
    }
    lows.push_back(std::min(footLow[k][0], footLow[k][1]));
    // bone directions of the posed body vs the source at the same instant
    const double u = srcIndex[k];
    const int i0 = std::min(int(std::floor(u)), nSrc - 2);
    const double a = u - i0;
    for (int j = 0; j < 22; ++j)
      for (int c : children[j]) {
        if (c >= 22 || !map.pt[c].valid()) continue;
        const Vec3d sd = (1 - a) * (srcPts[i0][c] - srcPts[i0][j]) + a * (srcPts[i0 + 1][c] - srcPts[i0 + 1][j]);
        if (sd.norm() < 1e-3) continue;
        const Vec3d od = (ws.joints.row(c) - ws.joints.row(j)).transpose().cast<double>();
        // pelvis→hips and spine3→collars are rigid offsets whose directions each skeleton defines
        // its own way (CMU's are zero-DOF "hipjoint"/"clavicle" stubs): reported apart
        const bool offset = (j == 0 && c != 3) || (j == 9 && c != 12);
        (offset ? offsetCosines : cosines).push_back(od.normalized().dot(sd.normalized()));
      }
  }
  const double floorShift = percentile(lows, 0.05);
  // Foot contact clean-up: our thigh/shank proportions differ from the subject's (CMU's femur
  // starts higher than SMPL-X's hip), so a constant shift cannot keep the feet on the floor both
  // standing and seated. At stance frames near the floor the lower foot is put on y = 0; between
  // them the correction is interpolated linearly (flight phases keep their shape), then smoothed.
  std::vector<double> corr(nOut, 0.0);
  std::vector<int> contact;
  std::vector<char> isStance(nOut, 0);
  for (int k = 0; k < nOut; ++k) {
    const int s = footLow[k][0] < footLow[k][1] ? 0 : 1;
    const int kk = k + 1 < nOut ? k + 1 : k - 1;
    Vec3d d = footC[kk][s] - footC[k][s];
    d.y() = 0;
    const double h = footLow[k][s] - floorShift;
    isStance[k] = d.norm() * opts.fps < 0.25;
    if (isStance[k] && h < 0.10) contact.push_back(k);
  }
  if (!contact.empty()) {
    for (int k = 0; k < nOut; ++k) {
      auto it = std::lower_bound(contact.begin(), contact.end(), k);
      const auto value = [&](int c) { return -(std::min(footLow[c][0], footLow[c][1]) - floorShift); };
      if (it == contact.end()) corr[k] = value(contact.back());
      else if (*it == k || it == contact.begin()) corr[k] = value(*it);
      else {
        const int b = *it, a = *(it - 1);
        const double u = double(k - a) / double(b - a);
        corr[k] = (1 - u) * value(a) + u * value(b);
      }
    }
    std::vector<double> sm(nOut, 0.0);
    const int R = 4;  // Gaussian, σ = 2 frames
    for (int k = 0; k < nOut; ++k) {
      double w = 0, acc = 0;
      for (int o = -R; o <= R; ++o) {
        const int q = std::clamp(k + o, 0, nOut - 1);
        const double g = std::exp(-0.5 * (o * o) / 4.0);
        acc += g * corr[q];
        w += g;
      }
      sm[k] = acc / w;
    }
    corr = sm;
  }
  for (int k = 0; k < nOut; ++k) out.frames[k].t.y() += float(corr[k] - floorShift);
  std::vector<double> stance;
  for (int k = 0; k < nOut; ++k)
    if (isStance[k]) stance.push_back(std::min(footLow[k][0], footLow[k][1]) - floorShift + corr[k]);
  for (double c : cosines)
    if (!std::isfinite(c)) throw Error(what + ": retargeting produced non-finite values");
  if (report) {
    report->convention = sp.conv;
    report->unitToMetre = sp.unit;
    report->sourceFrames = clip.numFrames();
    report->sourceFps = srcFps;
    report->trimmedFrames = trimmed;
    report->boneDirectionCosP05 = percentile(cosines, 0.05);
    report->boneDirectionCosMin = cosines.empty() ? 0 : *std::min_element(cosines.begin(), cosines.end());
    report->offsetDirectionCosP05 = percentile(offsetCosines, 0.05);
    report->footFloorErrM = stance.empty() ? 0 : percentile(stance, 0.5);
    report->legScale = legScale;
    report->boneLengthRmsM = rms;
  }
  return out;
}

Motion mirrorMotion(const Motion& m) {
  // mirror by M = diag(−1, 1, 1): R → M R M, i.e. axis-angle (x, y, z) → (x, −y, −z)
  auto mirrorRot = [](const float* x, float* y) {
    Mat3 R = rot6dToMatrix(x);
    Mat3 M = Mat3::Identity();
    M(0, 0) = -1;
    matrixToRot6d<float>(Mat3(M * R * M), y);
  };
  auto swapped = [](int j) {
    const std::string n = kJointNames[j];
    std::string o = n.rfind("left_", 0) == 0 ? "right_" + n.substr(5) : n.rfind("right_", 0) == 0 ? "left_" + n.substr(6) : n;
    for (int k = 0; k < kJoints; ++k)
      if (o == kJointNames[k]) return k;
    return j;
  };
  Motion out = m;
  for (size_t f = 0; f < m.frames.size(); ++f) {
    const BodyParams& a = m.frames[f];
    BodyParams& b = out.frames[f];
    mirrorRot(a.r.data(), b.r.data());
    for (int j = 1; j <= kBodyJoints; ++j) mirrorRot(a.pose.data() + 6 * (j - 1), b.pose.data() + 6 * (swapped(j) - 1));
    b.hands.head<kHandPca>() = a.hands.tail<kHandPca>();  // hand bases are mirror images
    b.hands.tail<kHandPca>() = a.hands.head<kHandPca>();
    b.t.x() = -a.t.x();  // the root joint lies on the symmetry plane (x = 0) of the default body
  }
  return out;
}

}  // namespace lm
