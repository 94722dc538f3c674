// longmotion — the realism ruler: gait metrics of one motion from its joint positions, computed
// the same way for captured and synthesized motion (definitions in docs/metrics.md, "Realism
// ruler").
//
// Input: joints[f] is the 55×3 (≥ 22 rows) SMPL-X joint array of frame f, world frame, metres,
// +Y up, the floor at y = floorY; rest = the body's FootRest (foot_contact.h) so heights are
// measured against the foot standing on the floor. Contacts come from footContactLabels.
// A metric that a motion does not define (no swing, fewer than two steps, no walking frames, fewer
// than 4 frames for jerk) is NaN; gaitMetricsJson writes NaN as null, and averages over motions
// (GaitAverage) leave NaN out and count the motions that define each metric.
// Free functions, no state. Bad input throws lm::Error("gait metrics: ...").
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "longmotion/common.h"
#include "longmotion/foot_contact.h"

namespace lm {

constexpr float kGaitWalkingSpeedMps = 0.3f;  ///< knee flexion range: frames whose pelvis moves faster

struct GaitMetrics {
  int frames = 0;
  double seconds = 0;
  double footSkateToeMps = 0;     ///< footSkatingMps on the toe-base joints (10, 11), floor at floorY + rest.toe
  double contactFraction = 0;     ///< mean over frames and both feet of "foot in contact" (heel or toe labelled)
  double swingClearanceM = 0;     ///< median over swings of the peak toe height above floorY + rest.toe (NaN: no swing)
  int swings = 0;                 ///< swings: gaps between two contact runs of the same foot
  double stepLengthM = 0;         ///< median floor distance between the toe positions of consecutive touchdowns of alternating feet (NaN: none)
  int steps = 0;                  ///< touchdowns: first frames of contact runs after ≥ 3 frames of that foot off the floor,
                                  ///< one per landing (a touchdown < 0.2 s after the previous one is not counted)
  double cadenceSpm = 0;          ///< 60 · (steps − 1) / time from the first to the last touchdown (NaN: < 2 steps)
  double speedMps = 0;            ///< mean pelvis floor-plane speed (path length / duration; 0 for one frame)
  double kneeFlexionRangeDeg = 0; ///< p95 − p5 of the knee flexion angle over walking frames, mean of both knees (NaN: < 2 walking frames)
  double pelvisHeightRangeM = 0;  ///< p95 − p5 over frames of pelvis y − floorY
  double jerkMps3 = 0;            ///< meanJerk on the 22 body joints (NaN: < 4 frames)
};

/// The ruler on one motion. fps > 0, floorY and rest finite; contact options as in
/// footContactLabels. Throws lm::Error("gait metrics: ...") on empty input, frames with fewer
/// than 22 joints or different row counts, non-finite values or a bad fps.
GaitMetrics gaitMetrics(const std::vector<Points>& joints, float fps, float floorY, const FootRest& rest,
                        const FootContactOptions& contact = {});

/// Knee flexion angle in degrees: 180° − the interior angle at the knee between knee→hip and
/// knee→ankle (0 = straight leg). A zero-length bone gives 0.
double kneeFlexionDeg(const Vec3& hip, const Vec3& knee, const Vec3& ankle);

/// The metrics as (snake_case key, value) pairs in report order: foot_skate_toe_mps,
/// contact_fraction, swing_clearance_m, swings, step_length_m, steps, cadence_spm, speed_mps,
/// knee_flexion_range_deg, pelvis_height_range_m, jerk_mps3 (frames and seconds are not listed).
std::vector<std::pair<std::string, double>> gaitMetricFields(const GaitMetrics& g);

/// A JSON object of gaitMetricFields (values rounded to 4 decimals, NaN → null).
std::string gaitMetricsJson(const GaitMetrics& g);

/// Mean of each gaitMetricFields value over many motions, leaving NaN out.
struct GaitAverage {
  std::vector<std::string> keys;  ///< gaitMetricFields order
  std::vector<double> sum;
  std::vector<int> count;         ///< motions defining each metric
  int motions = 0;
  double seconds = 0;             ///< total duration of the motions
  void add(const GaitMetrics& g);
  /// Mean of metric `key` (NaN when no motion defines it); throws lm::Error for an unknown key.
  double mean(const std::string& key) const;
  int defined(const std::string& key) const;
};

}  // namespace lm
