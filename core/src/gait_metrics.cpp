// The realism ruler: gait metrics of one motion (gait_metrics.h, docs/metrics.md).
#include "longmotion/gait_metrics.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "longmotion/metrics.h"

namespace lm {

namespace {

constexpr int kPelvis = 0;
// a landing is a touchdown when the foot was seen off the floor this long before it (a clip that
// starts a frame or two before the labels settle has no touchdown at its start)
constexpr int kTouchdownSwingFrames = 3;
// steps closer than this are one landing (a jump lands both feet a frame or two apart; walking
// steps are ≥ 0.25 s apart even at 240 steps/min)
constexpr double kMinStepSeconds = 0.2;
constexpr int kHip[2] = {1, 2}, kKnee[2] = {4, 5}, kAnkle[2] = {7, 8}, kToe[2] = {10, 11};

[[noreturn]] void fail(const std::string& reason) { throw Error("gait metrics: " + reason); }

double nan() { return std::nan(""); }

// Linear-interpolation percentile (p in [0, 1]) of a non-empty sample.
double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const double x = p * double(v.size() - 1);
  const size_t i = size_t(std::floor(x));
  if (i + 1 >= v.size()) return v.back();
  return v[i] + (x - double(i)) * (v[i + 1] - v[i]);
}

double median(const std::vector<double>& v) { return v.empty() ? nan() : percentile(v, 0.5); }

double floorDist(const Points& a, const Points& b, int j) {
  return std::hypot(double(a(j, 0)) - double(b(j, 0)), double(a(j, 2)) - double(b(j, 2)));
}

}  // namespace

double kneeFlexionDeg(const Vec3& hip, const Vec3& knee, const Vec3& ankle) {
  const Eigen::Vector3d u = (hip - knee).cast<double>(), w = (ankle - knee).cast<double>();
  const double nu = u.norm(), nw = w.norm();
  if (nu <= 0 || nw <= 0) return 0;
  const double c = std::clamp(u.dot(w) / (nu * nw), -1.0, 1.0);
  return 180.0 - std::acos(c) * 180.0 / M_PI;
}

GaitMetrics gaitMetrics(const std::vector<Points>& joints, float fps, float floorY, const FootRest& rest,
                        const FootContactOptions& contact) {
  if (joints.empty()) fail("no frames");
  if (!(fps > 0) || !std::isfinite(fps)) fail("fps must be positive and finite");
  if (!std::isfinite(floorY) || !std::isfinite(rest.heel) || !std::isfinite(rest.toe)) fail("floor or rest heights are not finite");
  const int F = int(joints.size());
  const Eigen::Index rows = joints[0].rows();
  for (int f = 0; f < F; ++f) {
    const Points& J = joints[size_t(f)];
    if (J.rows() < kMetricBodyJoints || J.cols() != 3)
      fail("frame " + std::to_string(f) + " has " + std::to_string(J.rows()) + "x" + std::to_string(J.cols()) +
           " joints, needs at least 22x3");
    if (J.rows() != rows) fail("frame " + std::to_string(f) + " has a different joint count than frame 0");
    if (!J.allFinite()) fail("frame " + std::to_string(f) + " is not finite");
  }

  GaitMetrics g;
  g.frames = F;
  g.seconds = (F - 1) / double(fps);
  const float toeFloor = floorY + rest.toe;

  // skating of the toe-base joints against their standing height
  PointSeq toes;
  toes.reserve(size_t(F));
  for (const Points& J : joints) {
    Points t(2, 3);
    t.row(0) = J.row(kToe[0]);
    t.row(1) = J.row(kToe[1]);
    toes.push_back(std::move(t));
  }
  g.footSkateToeMps = footSkatingMps(toes, fps, toeFloor);

  // contacts, swings, touchdowns
  const FootContacts c = footContactLabels(joints, fps, floorY, rest, contact);
  long on = 0;
  for (int f = 0; f < F; ++f) on += int(c.foot(f, 0)) + int(c.foot(f, 1));
  g.contactFraction = double(on) / (2.0 * F);
  const std::vector<ContactRun> runs = contactRuns(c);  // by foot, then begin
  std::vector<double> clearance;
  for (size_t r = 0; r + 1 < runs.size(); ++r) {
    if (runs[r].foot != runs[r + 1].foot) continue;
    const int j = kToe[runs[r].foot];
    double peak = -1e30;
    for (int f = runs[r].end; f < runs[r + 1].begin; ++f) peak = std::max(peak, double(joints[size_t(f)](j, 1)) - toeFloor);
    clearance.push_back(peak);
  }
  g.swings = int(clearance.size());
  g.swingClearanceM = median(clearance);
  std::vector<ContactRun> touchdowns;  // runs that follow ≥ kTouchdownSwingFrames frames off the floor
  for (size_t r = 0; r < runs.size(); ++r) {
    const int prevEnd = r > 0 && runs[r - 1].foot == runs[r].foot ? runs[r - 1].end : 0;
    if (runs[r].begin - prevEnd >= kTouchdownSwingFrames) touchdowns.push_back(runs[r]);
  }
  std::sort(touchdowns.begin(), touchdowns.end(),
            [](const ContactRun& a, const ContactRun& b) { return a.begin != b.begin ? a.begin < b.begin : a.foot < b.foot; });
  {  // a touchdown within kMinStepSeconds of the previous step is the same landing (both feet at once)
    const int minFrames = std::max(1, int(std::lround(kMinStepSeconds * fps)));
    std::vector<ContactRun> kept;
    for (const ContactRun& r : touchdowns)
      if (kept.empty() || r.begin - kept.back().begin >= minFrames) kept.push_back(r);
    touchdowns.swap(kept);
  }
  g.steps = int(touchdowns.size());
  std::vector<double> stepLengths;
  for (size_t s = 0; s + 1 < touchdowns.size(); ++s) {
    const ContactRun &a = touchdowns[s], &b = touchdowns[s + 1];
    if (a.foot == b.foot) continue;
    const Points &Ja = joints[size_t(a.begin)], &Jb = joints[size_t(b.begin)];
    stepLengths.push_back(std::hypot(double(Jb(kToe[b.foot], 0)) - double(Ja(kToe[a.foot], 0)),
                                     double(Jb(kToe[b.foot], 2)) - double(Ja(kToe[a.foot], 2))));
  }
  g.stepLengthM = median(stepLengths);
  g.cadenceSpm = nan();
  if (touchdowns.size() >= 2) {
    const int span = touchdowns.back().begin - touchdowns.front().begin;
    if (span > 0) g.cadenceSpm = 60.0 * double(touchdowns.size() - 1) * double(fps) / double(span);
  }

  // pelvis speed and height
  double path = 0;
  for (int f = 0; f + 1 < F; ++f) path += floorDist(joints[size_t(f)], joints[size_t(f + 1)], kPelvis);
  g.speedMps = F > 1 ? path / g.seconds : 0.0;
  std::vector<double> height(static_cast<size_t>(F));
  for (int f = 0; f < F; ++f) height[size_t(f)] = double(joints[size_t(f)](kPelvis, 1)) - floorY;
  g.pelvisHeightRangeM = percentile(height, 0.95) - percentile(height, 0.05);

  // knee flexion over the walking frames (central-difference pelvis speed above the threshold)
  std::vector<double> knee[2];
  for (int f = 0; f < F && F > 1; ++f) {
    const int a = std::max(0, f - 1), b = std::min(F - 1, f + 1);
    const double v = floorDist(joints[size_t(a)], joints[size_t(b)], kPelvis) * fps / double(b - a);
    if (v <= kGaitWalkingSpeedMps) continue;
    const Points& J = joints[size_t(f)];
    for (int k = 0; k < 2; ++k)
      knee[k].push_back(kneeFlexionDeg(J.row(kHip[k]).transpose(), J.row(kKnee[k]).transpose(), J.row(kAnkle[k]).transpose()));
  }
  g.kneeFlexionRangeDeg = knee[0].size() >= 2 ? 0.5 * ((percentile(knee[0], 0.95) - percentile(knee[0], 0.05)) +
                                                        (percentile(knee[1], 0.95) - percentile(knee[1], 0.05)))
                                              : nan();

  // jerk of the 22 body joints
  g.jerkMps3 = nan();
  if (F >= 4) {
    PointSeq body;
    body.reserve(size_t(F));
    for (const Points& J : joints) body.push_back(J.topRows(kMetricBodyJoints));
    g.jerkMps3 = meanJerk(body, fps);
  }
  return g;
}

std::vector<std::pair<std::string, double>> gaitMetricFields(const GaitMetrics& g) {
  return {{"foot_skate_toe_mps", g.footSkateToeMps}, {"contact_fraction", g.contactFraction},
          {"swing_clearance_m", g.swingClearanceM},  {"swings", double(g.swings)},
          {"step_length_m", g.stepLengthM},          {"steps", double(g.steps)},
          {"cadence_spm", g.cadenceSpm},             {"speed_mps", g.speedMps},
          {"knee_flexion_range_deg", g.kneeFlexionRangeDeg}, {"pelvis_height_range_m", g.pelvisHeightRangeM},
          {"jerk_mps3", g.jerkMps3}};
}

std::string gaitMetricsJson(const GaitMetrics& g) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : gaitMetricFields(g)) {
    if (!std::isfinite(v)) j[k] = nullptr;
    else if (k == "swings" || k == "steps") j[k] = int(v);
    else j[k] = std::round(v * 1e4) / 1e4;
  }
  return j.dump();
}

void GaitAverage::add(const GaitMetrics& g) {
  const auto fields = gaitMetricFields(g);
  if (keys.empty()) {
    for (const auto& kv : fields) keys.push_back(kv.first);
    sum.assign(keys.size(), 0.0);
    count.assign(keys.size(), 0);
  }
  for (size_t i = 0; i < fields.size(); ++i)
    if (std::isfinite(fields[i].second)) sum[i] += fields[i].second, ++count[i];
  ++motions;
  seconds += g.seconds;
}

namespace {
size_t keyIndex(const std::string& key) {
  const auto fields = gaitMetricFields(GaitMetrics{});
  for (size_t i = 0; i < fields.size(); ++i)
    if (fields[i].first == key) return i;
  fail("unknown metric '" + key + "'");
}
}  // namespace

double GaitAverage::mean(const std::string& key) const {
  const size_t i = keyIndex(key);
  return i < count.size() && count[i] > 0 ? sum[i] / count[i] : nan();
}

int GaitAverage::defined(const std::string& key) const {
  const size_t i = keyIndex(key);
  return i < count.size() ? count[i] : 0;
}

}  // namespace lm
