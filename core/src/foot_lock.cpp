// Foot-lock stage: planted feet, lifted swings, two-bone leg IK (foot_lock.h).
#include "longmotion/foot_lock.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "longmotion/portable_math.h"
#include "longmotion/rotations.h"

namespace lm {

namespace {

// Rotation by angle about a unit axis (Rodrigues; portable sin / cos).
Mat3 axisAngle(const Vec3& n, float angle) {
  const float s = pm::sin(angle), c = pm::cos(angle);
  Mat3 K;
  K << 0, -n.z(), n.y(), n.z(), 0, -n.x(), -n.y(), n.x(), 0;
  return Mat3::Identity() + s * K + (1.f - c) * (K * K);
}

// Minimal rotation taking direction u onto direction v (both non-zero), from the quaternion
// (1 + û·v̂, û × v̂); antiparallel: a half turn about an axis perpendicular to u.
Mat3 rotationBetween(const Vec3& u, const Vec3& v) {
  const Vec3 a = u.normalized(), b = v.normalized();
  float w = 1.f + a.dot(b);
  Vec3 x = a.cross(b);
  if (w < 1e-6f) {
    x = std::abs(a.x()) < 0.9f ? a.cross(Vec3::UnitX()) : a.cross(Vec3::UnitY());
    w = 0.f;
  }
  const float n = std::sqrt(w * w + x.squaredNorm());
  w /= n, x /= n;
  Mat3 R;
  const float xx = x.x() * x.x(), yy = x.y() * x.y(), zz = x.z() * x.z();
  const float xy = x.x() * x.y(), xz = x.x() * x.z(), yz = x.y() * x.z();
  const float wx = w * x.x(), wy = w * x.y(), wz = w * x.z();
  R << 1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
       2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
       2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy);
  return R;
}

float smoothstep(float s) { return s * s * (3.f - 2.f * s); }

// Lowest y (before + t) of the given vertices, skinned with the workspace's joint transforms
// (linear blend skinning of the shaped rest vertices; the feet have no pose correctives that matter).
float lowestSkinnedY(const BodyModel& model, const BodyWorkspace& ws, const std::vector<int>& verts) {
  float low = std::numeric_limits<float>::infinity();
  for (int v : verts) {
    const Eigen::Vector4f x(ws.vShaped(v, 0), ws.vShaped(v, 1), ws.vShaped(v, 2), 1.f);
    float y = 0.f;
    for (int i = 0; i < kMaxInfluences; ++i) {
      const float w = model.skinWeights(v, i);
      if (w != 0.f) y += w * ws.skin[size_t(model.skinJoints(v, i))].row(1).dot(x);
    }
    low = std::min(low, y);
  }
  return low;
}

constexpr int kHip[2] = {1, 2}, kKnee[2] = {4, 5}, kAnkle[2] = {7, 8}, kToe[2] = {10, 11};

}  // namespace

TwoBoneIkResult twoBoneIk(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& target, const Vec3& hingeFallback,
                          float maxReach) {
  TwoBoneIkResult r;
  const Vec3 u = a - b, v = c - b;
  const float la = u.norm(), lb = v.norm();
  if (!(la > 1e-6f) || !(lb > 1e-6f)) {
    r.end = c;
    r.reached = (c - target).norm() < 1e-4f;
    return r;
  }
  const float lo = std::abs(la - lb) + 1e-4f, hi = maxReach * (la + lb);
  const float want = (target - a).norm();
  const float d = std::min(std::max(want, lo), std::max(lo, hi));
  // interior angle at the middle joint, now and wanted (law of cosines)
  const float cos0 = std::min(1.f, std::max(-1.f, u.dot(v) / (la * lb)));
  const float cos1 = std::min(1.f, std::max(-1.f, (la * la + lb * lb - d * d) / (2.f * la * lb)));
  const float th0 = pm::acos(cos0), th1 = pm::acos(cos1);
  Vec3 n = u.cross(v);
  if (n.norm() < 1e-6f * la * lb) n = -hingeFallback;  // straight chain: u × v of a slightly flexed one
  n.normalize();
  r.midRot = axisAngle(n, th1 - th0);
  const Vec3 c1 = b + r.midRot * v;
  const Vec3 toTarget = target - a;
  r.rootRot = toTarget.norm() > 1e-6f ? rotationBetween(c1 - a, toTarget) : Mat3::Identity();
  r.midRot = r.rootRot * r.midRot;
  r.end = a + r.rootRot * (c1 - a);
  r.reached = (r.end - target).norm() < 1e-4f;
  return r;
}

FootLockReport footLock(const BodyModel& model, Motion& motion, const FootLockOptions& o, BodyWorkspace& ws) {
  const std::string what = "foot lock: ";
  const int F = motion.numFrames();
  if (F == 0) throw Error(what + "empty motion");
  if (!(motion.fps > 0)) throw Error(what + "fps must be positive");
  if (!std::isfinite(o.floorY) || !(o.maxReach > 0.5f && o.maxReach <= 1.f) || !(o.maxClearance >= 0 && o.maxClearance < 0.5f) ||
      !(o.clearancePerStep >= 0 && o.clearancePerStep < 10.f) || o.minSwingFrames < 1 || !(o.supportHeightM >= 0 && o.supportHeightM < 1.f))
    throw Error(what + "options out of range (reach in (0.5, 1], clearance in [0, 0.5), swing ≥ 1 frame)");
  FootLockReport rep;
  const FootRest rest = footRest(model, motion.beta, ws);
  const std::vector<int>* soles[2] = {&model.contactParts.at("left_foot_sole"), &model.contactParts.at("right_foot_sole")};
  // joints and each foot's lowest sole vertex (skinned from the joint transforms) of the input motion
  std::vector<Points> joints(static_cast<size_t>(F));
  std::vector<float> lowSole[2] = {std::vector<float>(size_t(F)), std::vector<float>(size_t(F))};
  for (int f = 0; f < F; ++f) {
    const BodyParams& p = motion.frames[size_t(f)];
    if (!p.t.allFinite() || !p.r.allFinite() || !p.pose.allFinite()) throw Error(what + "frame " + std::to_string(f) + " is not finite");
    bodyForward(model, p, ws, ForwardOptions{false});
    joints[size_t(f)] = ws.joints.topRows(12);
    for (int k = 0; k < 2; ++k) lowSole[k][size_t(f)] = lowestSkinnedY(model, ws, *soles[k]) + p.t.y();
  }
  rep.labels = footContactLabels(joints, motion.fps, o.floorY, rest, o.contact);
  if (o.keepSupport) {
    // walking has no flight phase: a frame with neither foot labelled keeps the lower foot on the
    // floor when its sole is within supportHeightM of it (its heel and toe both count as in contact)
    for (int f = 0; f < F; ++f) {
      if (rep.labels.foot(f, 0) || rep.labels.foot(f, 1)) continue;
      const int k = lowSole[0][size_t(f)] <= lowSole[1][size_t(f)] ? 0 : 1;
      if (lowSole[k][size_t(f)] - o.floorY < o.supportHeightM) rep.labels.bits[size_t(f)] |= std::uint8_t(3u << (2 * k));
    }
  }
  const std::vector<ContactRun> runs = contactRuns(rep.labels);
  rep.runs = int(runs.size());

  // displacement of each foot per frame
  std::vector<Vec3> D[2];
  for (int k = 0; k < 2; ++k) {
    D[k].assign(size_t(F), Vec3::Zero());
    std::vector<const ContactRun*> mine;
    for (const ContactRun& r : runs)
      if (r.foot == k) mine.push_back(&r);
    if (mine.empty()) continue;
    auto toe = [&](int f) { return Vec3(joints[size_t(f)].row(kToe[k]).transpose()); };
    for (const ContactRun* r : mine) {
      Vec3 lock = Vec3::Zero();
      for (int f = r->begin; f < r->end; ++f) lock += toe(f);
      lock /= float(r->end - r->begin);
      for (int f = r->begin; f < r->end; ++f)
        D[k][size_t(f)] = Vec3(lock.x() - toe(f).x(), o.floorY - lowSole[k][size_t(f)], lock.z() - toe(f).z());
    }
    // The swings: between two runs, and from the first frame / to the last frame when the
    // motion starts or ends with the foot off the floor (its displacement there is the run's).
    const int b0 = mine.front()->begin, eN = mine.back()->end - 1;
    for (int f = 0; f < b0; ++f) D[k][size_t(f)] = D[k][size_t(b0)];
    for (int f = eN + 1; f < F; ++f) D[k][size_t(f)] = D[k][size_t(eN)];
    std::vector<std::pair<int, int>> swings;  // (last frame before, first frame after); may be −1 / F
    if (b0 > 0) swings.push_back({-1, b0});
    for (size_t i = 0; i + 1 < mine.size(); ++i) swings.push_back({mine[i]->end - 1, mine[i + 1]->begin});
    if (eN < F - 1) swings.push_back({eN, F});
    for (const auto& [e, b] : swings) {
      const int ce = std::max(e, 0), cb = std::min(b, F - 1);
      const Vec3 d0 = D[k][size_t(ce)], d1 = D[k][size_t(cb)];
      const Vec3 from = toe(ce) + d0, to = toe(cb) + d1;
      const float step = Eigen::Vector2f(to.x() - from.x(), to.z() - from.z()).norm();
      const float clear = std::min(o.maxClearance, o.clearancePerStep * step);
      const bool lift = o.lift && b - e >= o.minSwingFrames && clear > 1e-3f;
      if (lift) ++rep.lifted;
      for (int f = e + 1; f < b; ++f) {
        const float s = float(f - e) / float(b - e);
        Vec3 d = d0 + smoothstep(s) * (d1 - d0);
        if (lift) {
          const float want = o.floorY + rest.toe + clear * pm::sin(3.14159265f * s);
          const float have = toe(f).y() + d.y();
          if (have < want) d.y() += want - have;
        }
        D[k][size_t(f)] = d;
      }
    }
  }

  // No sole ends below the floor, whatever the labels said (the motion's first and last frames
  // after a run, a swing that dips): the vertical part is at least what lifts the lowest sole
  // vertex onto the floor.
  for (int k = 0; k < 2; ++k)
    for (int f = 0; f < F; ++f) D[k][size_t(f)].y() = std::max(D[k][size_t(f)].y(), o.floorY - lowSole[k][size_t(f)]);

  // Pelvis drop: where a displaced ankle lies beyond the leg's reach, the pelvis comes down just
  // enough (both feet; widened by ±3 frames and averaged over 7 so it eases in and out).
  std::vector<float> drop(static_cast<size_t>(F), 0.f);
  if (o.pelvisDrop) {
    std::vector<float> need(static_cast<size_t>(F), 0.f);
    for (int f = 0; f < F; ++f) {
      if (D[0][size_t(f)].squaredNorm() < 1e-12f && D[1][size_t(f)].squaredNorm() < 1e-12f) continue;
      const Points& J = joints[size_t(f)];  // the input motion's, posed above
      for (int k = 0; k < 2; ++k) {
        const Vec3 a = J.row(kHip[k]).transpose(), b = J.row(kKnee[k]).transpose(), c = J.row(kAnkle[k]).transpose();
        const float reach = o.maxReach * ((b - a).norm() + (c - b).norm()) - 1e-3f;
        const Vec3 q = c + D[k][size_t(f)] - a;  // target relative to the hip
        const float h2 = q.x() * q.x() + q.z() * q.z();
        if (q.squaredNorm() <= reach * reach || h2 >= reach * reach) continue;
        // lowering the hip by δ: (q.y + δ)² + h2 = reach², q.y < 0
        const float delta = -std::sqrt(reach * reach - h2) - q.y();
        need[size_t(f)] = std::max(need[size_t(f)], delta);
      }
    }
    std::vector<float> wide(need.size());
    for (int f = 0; f < F; ++f) {
      float m = 0.f;
      for (int g = std::max(0, f - 3); g <= std::min(F - 1, f + 3); ++g) m = std::max(m, need[size_t(g)]);
      wide[size_t(f)] = m;
    }
    for (int f = 0; f < F; ++f) {
      float sum = 0.f;
      int n = 0;
      for (int g = std::max(0, f - 3); g <= std::min(F - 1, f + 3); ++g) sum += wide[size_t(g)], ++n;
      drop[size_t(f)] = std::max(need[size_t(f)], sum / float(n));
      motion.frames[size_t(f)].t.y() -= drop[size_t(f)];
      rep.maxPelvisDropM = std::max(rep.maxPelvisDropM, double(drop[size_t(f)]));
    }
  }

  // leg IK per frame
  for (int f = 0; f < F; ++f) {
    BodyParams& p = motion.frames[size_t(f)];
    if (D[0][size_t(f)].squaredNorm() < 1e-12f && D[1][size_t(f)].squaredNorm() < 1e-12f && drop[size_t(f)] == 0.f) continue;
    bodyForward(model, p, ws, ForwardOptions{false});
    for (int k = 0; k < 2; ++k) {
      if (D[k][size_t(f)].squaredNorm() < 1e-12f && drop[size_t(f)] == 0.f) continue;
      const Vec3 d = D[k][size_t(f)] + Vec3(0.f, drop[size_t(f)], 0.f);  // the ankle came down with the pelvis
      rep.maxDisplacementM = std::max(rep.maxDisplacementM, double(d.norm()));
      const int h = kHip[k], kn = kKnee[k], an = kAnkle[k];
      const Vec3 a = ws.joints.row(h).transpose(), b = ws.joints.row(kn).transpose(), c = ws.joints.row(an).transpose();
      const Mat3 Rpelvis = ws.globalR[0], Rhip = ws.globalR[size_t(h)], Rknee = ws.globalR[size_t(kn)], Rankle = ws.globalR[size_t(an)];
      const TwoBoneIkResult ik = twoBoneIk(a, b, c, c + d, Rknee.col(0), o.maxReach);
      if (!ik.reached) ++rep.unreached;
      const Mat3 hip2 = ik.rootRot * Rhip, knee2 = ik.midRot * Rknee;
      matrixToRot6d<float>(Mat3(Rpelvis.transpose() * hip2), p.pose.data() + 6 * (h - 1));
      matrixToRot6d<float>(Mat3(hip2.transpose() * knee2), p.pose.data() + 6 * (kn - 1));
      matrixToRot6d<float>(Mat3(knee2.transpose() * Rankle), p.pose.data() + 6 * (an - 1));
    }
  }
  return rep;
}

}  // namespace lm
