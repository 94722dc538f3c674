// Seated posture: feet flat in front of the knees, hands on the thighs (seated_pose.h).
#include "longmotion/seated_pose.h"

#include <cmath>
#include <string>

#include "longmotion/foot_contact.h"
#include "longmotion/foot_lock.h"
#include "longmotion/portable_math.h"
#include "longmotion/rotations.h"

namespace lm {

namespace {

void setLocal(BodyParams& p, const BodyWorkspace& ws, int joint, const Mat3& global, const Mat3& parentGlobal) {
  (void)ws;
  matrixToRot6d<float>(Mat3(parentGlobal.transpose() * global), p.pose.data() + 6 * (joint - 1));
}

Mat3 yaw(float rad) {
  const float c = pm::cos(rad), s = pm::sin(rad);
  Mat3 R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}

}  // namespace

void seatedPose(const BodyModel& model, BodyParams& p, const SeatedPoseOptions& o, BodyWorkspace& ws) {
  if (!p.t.allFinite() || !p.r.allFinite() || !p.pose.allFinite()) throw Error("seated pose: body parameters are not finite");
  if (!std::isfinite(o.floorY) || !std::isfinite(o.handAlongThigh) || !std::isfinite(o.handAbove) || !std::isfinite(o.handOutward))
    throw Error("seated pose: options are not finite");
  const FootRest rest = footRest(model, p.beta, ws);
  if (o.legs) {
    for (int k = 0; k < 2; ++k) {
      bodyForward(model, p, ws, ForwardOptions{false});
      const int h = 1 + k, kn = 4 + k, an = 7 + k;
      const Vec3 a = ws.joints.row(h).transpose(), b = ws.joints.row(kn).transpose(), c = ws.joints.row(an).transpose();
      const float lb = (c - b).norm();
      // forward = the thigh's heading on the floor
      Vec3 fwd(b.x() - a.x(), 0.f, b.z() - a.z());
      if (fwd.norm() < 1e-4f) fwd = ws.globalR[0] * Vec3::UnitZ(), fwd.y() = 0.f;
      if (fwd.norm() < 1e-4f) continue;
      fwd.normalize();
      const float drop = b.y() - (o.floorY + rest.heel);
      const float ahead = drop < lb ? std::sqrt(std::max(0.f, lb * lb - drop * drop)) : 0.f;
      const Vec3 target = drop < lb ? Vec3(b + ahead * fwd - Vec3(0.f, drop, 0.f)) : Vec3(b - Vec3(0.f, lb, 0.f));
      const Mat3 Rpel = ws.globalR[0], Rhip = ws.globalR[size_t(h)], Rknee = ws.globalR[size_t(kn)];
      const TwoBoneIkResult ik = twoBoneIk(a, b, c, target, Rknee.col(0), 0.999f);
      const Mat3 hip2 = ik.rootRot * Rhip, knee2 = ik.midRot * Rknee;
      // flat foot: the rest foot (flat, toes +Z) turned to the thigh's heading
      const Mat3 ankle2 = yaw(pm::atan2(fwd.x(), fwd.z()));
      setLocal(p, ws, h, hip2, Rpel);
      setLocal(p, ws, kn, knee2, hip2);
      setLocal(p, ws, an, ankle2, knee2);
    }
  }
  if (o.arms) {
    for (int k = 0; k < 2; ++k) {
      bodyForward(model, p, ws, ForwardOptions{false});
      const int sh = 16 + k, el = 18 + k, wr = 20 + k, hip = 1 + k, knee = 4 + k, collar = 13 + k;
      const Vec3 a = ws.joints.row(sh).transpose(), b = ws.joints.row(el).transpose(), c = ws.joints.row(wr).transpose();
      const Vec3 hp = ws.joints.row(hip).transpose(), kp = ws.joints.row(knee).transpose();
      // outward: from the body's midline (pelvis) toward this side, on the floor plane
      Vec3 out = hp - Vec3(ws.joints.row(0).transpose());
      out.y() = 0.f;
      if (out.norm() > 1e-5f) out.normalize();
      const Vec3 target = hp + o.handAlongThigh * (kp - hp) + Vec3(0.f, o.handAbove, 0.f) + o.handOutward * out;
      const Mat3 Rcol = ws.globalR[size_t(collar)], Rsh = ws.globalR[size_t(sh)], Rel = ws.globalR[size_t(el)];
      // the elbow flexes about the forearm's local y axis in the rest T-pose (palms down)
      const Vec3 hinge = (k == 0 ? -1.f : 1.f) * Vec3(Rel.col(1));
      const TwoBoneIkResult ik = twoBoneIk(a, b, c, target, hinge, 0.999f);
      const Mat3 sh2 = ik.rootRot * Rsh, el2 = ik.midRot * Rel;
      setLocal(p, ws, sh, sh2, Rcol);
      setLocal(p, ws, el, el2, sh2);
    }
  }
}

}  // namespace lm
