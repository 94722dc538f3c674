// Evaluation metrics (see metrics.h for the contracts, docs/metrics.md for the definitions).
// Sums are accumulated in double.
#include "longmotion/metrics.h"
#include "longmotion/portable_math.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "longmotion/dataset.h"

namespace lm {
namespace {

static_assert(kBodyVec == 65, "body vector layout changed: update bodyVectorL1x100");

[[noreturn]] void fail(const char* metric, const std::string& reason) {
  throw Error(std::string("metric ") + metric + ": " + reason);
}

// Non-empty, every frame the same row count (≥ minRows), all finite. Returns the row count.
Eigen::Index checkSeq(const char* metric, const PointSeq& s, const char* name, Eigen::Index minRows = 1) {
  if (s.empty()) fail(metric, std::string(name) + " has no frames");
  const Eigen::Index n = s[0].rows();
  if (n < minRows) fail(metric, std::string(name) + " has " + std::to_string(n) + " points per frame, needs " +
                                    std::to_string(minRows));
  for (size_t f = 0; f < s.size(); ++f) {
    if (s[f].rows() != n)
      fail(metric, std::string(name) + " frame " + std::to_string(f) + " has " + std::to_string(s[f].rows()) +
                       " points, frame 0 has " + std::to_string(n));
    if (!s[f].allFinite()) fail(metric, std::string(name) + " frame " + std::to_string(f) + " has a NaN or infinite value");
  }
  return n;
}

void checkPair(const char* metric, const PointSeq& a, const PointSeq& b) {
  const Eigen::Index na = checkSeq(metric, a, "prediction"), nb = checkSeq(metric, b, "ground truth");
  if (a.size() != b.size())
    fail(metric, "prediction has " + std::to_string(a.size()) + " frames, ground truth " + std::to_string(b.size()));
  if (na != nb)
    fail(metric, "prediction has " + std::to_string(na) + " points per frame, ground truth " + std::to_string(nb));
}

// Mean Euclidean distance over frames and the first `rows` rows.
double meanDistance(const PointSeq& a, const PointSeq& b, Eigen::Index rows) {
  double s = 0;
  for (size_t f = 0; f < a.size(); ++f)
    for (Eigen::Index i = 0; i < rows; ++i) s += double((a[f].row(i) - b[f].row(i)).norm());
  return s / (double(a.size()) * double(rows));
}

void checkFps(const char* metric, float fps) {
  if (!(fps > 0) || !std::isfinite(fps)) fail(metric, "fps must be positive, got " + std::to_string(fps));
}

}  // namespace

PosedMotion poseMotion(const BodyModel& model, const Motion& motion, bool withVertices) {
  PosedMotion out;
  BodyWorkspace ws = makeWorkspace(model);
  ForwardOptions opts;
  opts.vertices = withVertices;
  out.joints.reserve(motion.frames.size());
  if (withVertices) out.vertices.reserve(motion.frames.size());
  for (size_t f = 0; f < motion.frames.size(); ++f) {
    BodyParams p = motion.frames[f];
    p.beta = motion.beta;
    bodyForward(model, p, ws, opts);
    out.joints.push_back(ws.joints);
    if (withVertices) out.vertices.push_back(ws.vertices);
  }
  return out;
}

double meanAbsX100(const Eigen::MatrixXf& pred, const Eigen::MatrixXf& gt) {
  if (pred.size() == 0) fail("l1", "empty input");
  if (pred.rows() != gt.rows() || pred.cols() != gt.cols())
    fail("l1", "prediction is " + std::to_string(pred.rows()) + "x" + std::to_string(pred.cols()) +
                   ", ground truth " + std::to_string(gt.rows()) + "x" + std::to_string(gt.cols()));
  if (!pred.allFinite() || !gt.allFinite()) fail("l1", "input has a NaN or infinite value");
  return 100.0 * (pred.cast<double>() - gt.cast<double>()).cwiseAbs().mean();
}

BodyVectorL1 bodyVectorL1x100(const Eigen::MatrixXf& pred, const Eigen::MatrixXf& gt) {
  if (pred.cols() != kBodyVec || gt.cols() != kBodyVec)
    fail("l1", "body vectors must have 65 columns (t 3, r 6, p 32, h 24), got " + std::to_string(pred.cols()) +
                   " and " + std::to_string(gt.cols()));
  BodyVectorL1 r;
  r.t = meanAbsX100(pred.middleCols(0, 3), gt.middleCols(0, 3));
  r.r = meanAbsX100(pred.middleCols(3, 6), gt.middleCols(3, 6));
  r.p = meanAbsX100(pred.middleCols(9, 32), gt.middleCols(9, 32));
  r.h = meanAbsX100(pred.middleCols(41, 24), gt.middleCols(41, 24));
  return r;
}

double mpjpeMm(const PointSeq& pred, const PointSeq& gt, int joints) {
  checkPair("mpjpe", pred, gt);
  const Eigen::Index n = pred[0].rows();
  if (joints == 0 || joints < -1) fail("mpjpe", "joints must be positive or -1 (all), got " + std::to_string(joints));
  const Eigen::Index rows = joints < 0 ? n : Eigen::Index(joints);
  if (rows > n) fail("mpjpe", "frames have " + std::to_string(n) + " joints, " + std::to_string(rows) + " requested");
  return 1000.0 * meanDistance(pred, gt, rows);
}

double mpvpeMm(const PointSeq& pred, const PointSeq& gt) {
  checkPair("mpvpe", pred, gt);
  return 1000.0 * meanDistance(pred, gt, pred[0].rows());
}

double neighbourV2vX100(const PointSeq& segment) {
  const Eigen::Index n = checkSeq("neighbour v2v", segment, "segment");
  const size_t F = segment.size();
  if (F < 3) fail("neighbour v2v", "a segment needs start, >= 1 generated frame and end, got " + std::to_string(F) + " frames");
  double s = 0, e = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    s += double((segment[1].row(i) - segment[0].row(i)).norm());
    e += double((segment[F - 2].row(i) - segment[F - 1].row(i)).norm());
  }
  return 100.0 * 0.5 * (s + e) / double(n);
}

SceneScores sceneScores(const SceneSDF& sdf, const PointSeq& vertices, float contactThreshold) {
  const Eigen::Index n = checkSeq("scene scores", vertices, "vertices");
  if (sdf.size() == 0) fail("scene scores", "the SDF is empty (not built)");
  if (!std::isfinite(contactThreshold)) fail("scene scores", "contact threshold must be finite");
  SceneScores r;
  double freeSum = 0, penSum = 0;
  size_t contactFrames = 0;
  for (const Points& P : vertices) {
    size_t free = 0;
    double pen = 0;
    float minD = std::numeric_limits<float>::infinity();
    for (Eigen::Index i = 0; i < n; ++i) {
      const float d = sdf.distance(Vec3(P.row(i).transpose()));
      if (d >= 0) ++free;
      else pen -= double(d);
      minD = std::min(minD, d);
    }
    freeSum += double(free) / double(n);
    penSum += pen;
    r.penetrationMax = std::max(r.penetrationMax, pen);
    if (minD < contactThreshold) ++contactFrames;
  }
  const double F = double(vertices.size());
  r.nonCollision = freeSum / F;
  r.contact = double(contactFrames) / F;
  r.penetrationMean = penSum / F;
  return r;
}

namespace {
double skateWeight(double h, double H) { return 2.0 - pm::pow(2.0, std::clamp(h / H, 0.0, 1.0)); }

void checkSkate(const char* metric, float fps, float floorY, float H) {
  checkFps(metric, fps);
  if (!std::isfinite(floorY)) fail(metric, "floorY must be finite");
  if (!(H > 0) || !std::isfinite(H)) fail(metric, "height threshold must be positive");
}
}  // namespace

double footSkatingMps(const PointSeq& footPoints, float fps, float floorY, float heightThreshold) {
  const char* m = "foot skating";
  const Eigen::Index K = checkSeq(m, footPoints, "foot points");
  checkSkate(m, fps, floorY, heightThreshold);
  if (footPoints.size() < 2) return 0.0;
  double s = 0;
  for (size_t f = 0; f + 1 < footPoints.size(); ++f)
    for (Eigen::Index k = 0; k < K; ++k) {
      const auto a = footPoints[f].row(k), b = footPoints[f + 1].row(k);
      const double dx = double(b(0)) - a(0), dz = double(b(2)) - a(2);
      const double h = 0.5 * (double(a(1)) + b(1)) - floorY;
      s += std::sqrt(dx * dx + dz * dz) * fps * skateWeight(h, heightThreshold);
    }
  return s / (double(footPoints.size() - 1) * double(K));
}

double footSkatingMps(const PointSeq& vertices, const std::vector<std::vector<int>>& feet, float fps, float floorY,
                      float heightThreshold) {
  const char* m = "foot skating";
  const Eigen::Index n = checkSeq(m, vertices, "vertices");
  checkSkate(m, fps, floorY, heightThreshold);
  if (feet.empty()) fail(m, "no foot vertex lists given");
  for (size_t k = 0; k < feet.size(); ++k) {
    if (feet[k].empty()) fail(m, "foot " + std::to_string(k) + " has no vertices");
    for (int v : feet[k])
      if (v < 0 || v >= n) fail(m, "foot " + std::to_string(k) + " vertex " + std::to_string(v) + " is out of range");
  }
  if (vertices.size() < 2) return 0.0;
  double s = 0;
  for (size_t f = 0; f + 1 < vertices.size(); ++f)
    for (const auto& foot : feet) {
      int low = foot[0];
      for (int v : foot)
        if (vertices[f](v, 1) < vertices[f](low, 1)) low = v;
      const auto a = vertices[f].row(low), b = vertices[f + 1].row(low);
      const double dx = double(b(0)) - a(0), dz = double(b(2)) - a(2);
      const double h = 0.5 * (double(a(1)) + b(1)) - floorY;
      s += std::sqrt(dx * dx + dz * dz) * fps * skateWeight(h, heightThreshold);
    }
  return s / (double(vertices.size() - 1) * double(feet.size()));
}

double meanJerk(const PointSeq& joints, float fps) {
  const Eigen::Index n = checkSeq("jerk", joints, "joints");
  checkFps("jerk", fps);
  if (joints.size() < 4) fail("jerk", "needs >= 4 frames, got " + std::to_string(joints.size()));
  const double f3 = double(fps) * fps * fps;
  double s = 0;
  for (size_t f = 0; f + 3 < joints.size(); ++f)
    for (Eigen::Index i = 0; i < n; ++i) {
      Eigen::Vector3d d = joints[f + 3].row(i).cast<double>().transpose() -
                          3.0 * joints[f + 2].row(i).cast<double>().transpose() +
                          3.0 * joints[f + 1].row(i).cast<double>().transpose() -
                          joints[f].row(i).cast<double>().transpose();
      s += d.norm() * f3;
    }
  return s / (double(joints.size() - 3) * double(n));
}

double goalErrorM(const Vec3& finalPelvis, const Eigen::Vector2f& goalXZ) {
  if (!finalPelvis.allFinite() || !goalXZ.allFinite()) fail("goal error", "input has a NaN or infinite value");
  const double dx = double(finalPelvis.x()) - goalXZ.x(), dz = double(finalPelvis.z()) - goalXZ.y();
  return std::sqrt(dx * dx + dz * dz);
}

SitCheck sitCheck(const SceneSDF& sdf, const Points& endVertices, const std::vector<int>& gluteus, float floorY,
                  float threshold, float minAboveFloor) {
  const char* m = "sit success";
  if (sdf.size() == 0) fail(m, "the SDF is empty (not built)");
  if (gluteus.empty()) fail(m, "no gluteus vertices given");
  if (!endVertices.allFinite()) fail(m, "end-frame vertices have a NaN or infinite value");
  if (!(threshold > 0) || !std::isfinite(threshold)) fail(m, "threshold must be positive");
  if (!std::isfinite(floorY) || !std::isfinite(minAboveFloor)) fail(m, "floorY and minAboveFloor must be finite");
  SitCheck r;
  double minD = std::numeric_limits<double>::infinity(), minY = std::numeric_limits<double>::infinity();
  for (int v : gluteus) {
    if (v < 0 || v >= endVertices.rows()) fail(m, "gluteus vertex " + std::to_string(v) + " is out of range");
    const Vec3 p = endVertices.row(v).transpose();
    minD = std::min(minD, double(sdf.distance(p)));
    minY = std::min(minY, double(p.y()));
  }
  r.minSdf = minD;
  r.heightAboveFloor = minY - floorY;
  r.success = std::abs(minD) <= threshold && r.heightAboveFloor >= minAboveFloor;
  return r;
}

double apdM(const std::vector<PointSeq>& samples) {
  if (samples.size() < 2) fail("apd", "needs >= 2 samples, got " + std::to_string(samples.size()));
  for (size_t i = 1; i < samples.size(); ++i) checkPair("apd", samples[0], samples[i]);
  const Eigen::Index n = samples[0][0].rows();
  double s = 0;
  size_t pairs = 0;
  for (size_t i = 0; i < samples.size(); ++i)
    for (size_t j = i + 1; j < samples.size(); ++j, ++pairs) s += meanDistance(samples[i], samples[j], n);
  return s / double(pairs);
}

}  // namespace lm
