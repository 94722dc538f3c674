// The realism ruler (gait_metrics.h): known answers on constructed motions, a captured walk, and
// the eval realism table (eval_realism.h).
#define BOOST_TEST_MODULE gait_metrics
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <nlohmann/json.hpp>

#include "longmotion/bvh.h"
#include "longmotion/eval_realism.h"
#include "longmotion/gait_metrics.h"
#include "longmotion/mannequin.h"
#include "longmotion/metrics.h"
#include "longmotion/retarget.h"

using namespace lm;

namespace {

std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e && *e ? std::string(e) : std::string(LM_SOURCE_DIR) + "/../shared/data";
}

const FootRest kRest{0.08f, 0.03f};
constexpr float kFps = 30.f;
constexpr float kPi = 3.14159265358979f;

// One frame: pelvis at p, legs straight below the hips, feet (toe z, lift) given; every other
// joint rides rigidly on the pelvis.
Points frameAt(const Vec3& pelvis, const float toeZ[2], const float lift[2], float floorY = 0.f) {
  Points J(55, 3);
  for (int j = 0; j < 55; ++j) J.row(j) = (pelvis + Vec3(0.01f * float(j % 7), 0.02f * float(j % 5), 0.f)).transpose();
  J.row(0) = pelvis.transpose();
  for (int k = 0; k < 2; ++k) {
    const float x = k == 0 ? 0.1f : -0.1f;
    const Vec3 toe(x, floorY + kRest.toe + lift[k], toeZ[k]);
    const Vec3 ankle(x, floorY + kRest.heel + lift[k], toeZ[k] - 0.15f);
    const Vec3 hip(x, pelvis.y() - 0.05f, pelvis.z());
    J.row(1 + k) = hip.transpose();
    J.row(4 + k) = (0.5f * (hip + ankle)).transpose();
    J.row(7 + k) = ankle.transpose();
    J.row(10 + k) = toe.transpose();
  }
  return J;
}

// Two-foot stepping at 100 steps/min: every 18 frames one foot swings 1.2 m forward in 12 frames
// (linear in z, lifted 0.1 m · sin(π s)), the right foot first at frame 0, the left at 18; the feet
// stand 0.2 m apart in x, so consecutive touchdowns are hypot(0.6, 0.2) m apart. The pelvis moves
// at 1 m/s and bobs ±2 cm. `slide`: the feet also drift forward at that speed (m/s) all the time.
std::vector<Points> stepping(int frames, float slide = 0.f, float floorY = 0.f) {
  std::vector<Points> out;
  for (int f = 0; f < frames; ++f) {
    float z[2], lift[2];
    for (int k = 0; k < 2; ++k) {
      const int offset = k == 1 ? 0 : 18;  // right swings at 0, 36, 72, ...; left at 18, 54, ...
      float base = k == 1 ? 0.f : 0.6f;
      float h = 0.f;
      for (int s = offset; s <= f; s += 36) {
        const int i = f - s;
        if (i >= 12) base += 1.2f;
        else h = 0.1f * std::sin(kPi * float(i) / 12.f), base += 1.2f * float(i) / 12.f;
      }
      z[k] = base + slide * float(f) / kFps;
      lift[k] = h;
    }
    const Vec3 pelvis(0.f, floorY + 0.9f + 0.02f * std::sin(2 * kPi * float(f) / 18.f), 0.3f + float(f) / kFps);
    out.push_back(frameAt(pelvis, z, lift, floorY));
  }
  return out;
}

std::vector<Points> standing(int frames) {
  const float z[2] = {0.f, 0.f}, lift[2] = {0.f, 0.f};
  return std::vector<Points>(size_t(frames), frameAt(Vec3(0, 0.9f, 0), z, lift));
}

}  // namespace

BOOST_AUTO_TEST_CASE(stepping_pattern_known_answers) {
  // 109 frames: touchdowns R13, L31, R49, L67, R85, L103 (a swing labels 13 frames: its first
  // and last frames move at 1.5 m/s by central difference)
  const GaitMetrics g = gaitMetrics(stepping(109), kFps, 0.f, kRest);
  BOOST_TEST(g.frames == 109);
  BOOST_TEST(g.steps == 6);
  BOOST_TEST(g.cadenceSpm == 100.0, boost::test_tools::tolerance(1e-6));
  BOOST_TEST(g.stepLengthM == std::hypot(0.6, 0.2), boost::test_tools::tolerance(1e-4));
  BOOST_TEST(g.swings == 5);  // right 36-48, 72-84; left 18-30, 54-66, 90-102 (right 0-12 has no run before it)
  BOOST_TEST(g.swingClearanceM == 0.1, boost::test_tools::tolerance(1e-4));
  BOOST_TEST(g.contactFraction == (218.0 - 6 * 13) / 218.0, boost::test_tools::tolerance(1e-9));
  BOOST_TEST(g.speedMps == 1.0, boost::test_tools::tolerance(1e-4));
  BOOST_TEST(g.pelvisHeightRangeM > 0.035);
  BOOST_TEST(g.pelvisHeightRangeM < 0.040);
  BOOST_TEST(std::isfinite(g.jerkMps3));
  // the same on a floor at y = 0.5
  const GaitMetrics h = gaitMetrics(stepping(109, 0.f, 0.5f), kFps, 0.5f, kRest);
  BOOST_TEST(h.steps == 6);
  BOOST_TEST(h.swingClearanceM == 0.1, boost::test_tools::tolerance(1e-3));
  BOOST_TEST(h.contactFraction == g.contactFraction);
}

BOOST_AUTO_TEST_CASE(standing_still) {
  const GaitMetrics g = gaitMetrics(standing(40), kFps, 0.f, kRest);
  BOOST_TEST(g.contactFraction == 1.0);
  BOOST_TEST(g.footSkateToeMps == 0.0);
  BOOST_TEST(g.swings == 0);
  BOOST_TEST(std::isnan(g.swingClearanceM));
  BOOST_TEST(g.steps == 0);
  BOOST_TEST(std::isnan(g.stepLengthM));
  BOOST_TEST(std::isnan(g.cadenceSpm));
  BOOST_TEST(g.speedMps == 0.0);
  BOOST_TEST(std::isnan(g.kneeFlexionRangeDeg));  // no walking frames
  BOOST_TEST(g.pelvisHeightRangeM == 0.0);
  BOOST_TEST(g.jerkMps3 == 0.0, boost::test_tools::tolerance(1e-9));
  // undefined metrics are JSON null; the counts are integers
  const auto j = nlohmann::json::parse(gaitMetricsJson(g));
  for (const char* k : {"foot_skate_toe_mps", "contact_fraction", "swing_clearance_m", "swings", "step_length_m", "steps",
                        "cadence_spm", "speed_mps", "knee_flexion_range_deg", "pelvis_height_range_m", "jerk_mps3"})
    BOOST_TEST(j.contains(k), k);
  BOOST_TEST(j["swing_clearance_m"].is_null());
  BOOST_TEST(j["cadence_spm"].is_null());
  BOOST_TEST(j["contact_fraction"].get<double>() == 1.0);
  BOOST_TEST(j["steps"].is_number_integer());
  // three frames: no jerk
  BOOST_TEST(std::isnan(gaitMetrics(standing(3), kFps, 0.f, kRest).jerkMps3));
}

BOOST_AUTO_TEST_CASE(sliding_feet_score_worse_skating) {
  const GaitMetrics g = gaitMetrics(stepping(109), kFps, 0.f, kRest);
  const GaitMetrics s = gaitMetrics(stepping(109, 0.2f), kFps, 0.f, kRest);  // planted feet slide at 0.2 m/s
  BOOST_TEST_MESSAGE("toe skating: stepping " << g.footSkateToeMps << " m/s, sliding copy " << s.footSkateToeMps << " m/s");
  BOOST_TEST(s.contactFraction == g.contactFraction);  // 0.2 m/s is below the contact speed threshold
  BOOST_TEST(s.footSkateToeMps > g.footSkateToeMps + 0.1);
}

BOOST_AUTO_TEST_CASE(two_foot_landings_are_one_step) {
  // both feet leave the floor together and land one frame apart, twice (jumps in place)
  std::vector<Points> m;
  for (int f = 0; f < 60; ++f) {
    const float z[2] = {0.f, 0.f};
    auto up = [&](int delay) {
      const int i = f - 10 - delay, j = f - 35 - delay;
      return (i >= 0 && i < 10) || (j >= 0 && j < 10) ? 0.2f : 0.f;
    };
    const float lift[2] = {up(0), up(1)};
    m.push_back(frameAt(Vec3(0, 0.9f, 0), z, lift));
  }
  const GaitMetrics g = gaitMetrics(m, kFps, 0.f, kRest);
  BOOST_TEST(g.steps == 2);  // touchdowns at 20 / 21 and 45 / 46
  BOOST_TEST(g.cadenceSpm == 60.0 * 30 / 25, boost::test_tools::tolerance(1e-6));
  BOOST_TEST(g.swings == 4);
}

BOOST_AUTO_TEST_CASE(knee_flexion) {
  BOOST_TEST(kneeFlexionDeg(Vec3(0, 1, 0), Vec3(0, 0.5f, 0), Vec3(0, 0, 0)) == 0.0, boost::test_tools::tolerance(1e-9));
  BOOST_TEST(kneeFlexionDeg(Vec3(0, 1, 0), Vec3(0, 0.5f, 0), Vec3(0, 0.5f, 0.4f)) == 90.0, boost::test_tools::tolerance(1e-4));
  BOOST_TEST(kneeFlexionDeg(Vec3(0, 1, 0), Vec3(0, 1, 0), Vec3(0, 0, 0)) == 0.0);  // degenerate bone
  // the knee bends from 0 to 60 degrees over 61 frames while the pelvis moves at 1 m/s:
  // p95 − p5 of uniform samples = 0.9 · 60
  std::vector<Points> m;
  for (int f = 0; f <= 60; ++f) {
    const float z[2] = {float(f) / kFps, float(f) / kFps}, lift[2] = {0.f, 0.f};
    Points J = frameAt(Vec3(0, 0.9f, float(f) / kFps), z, lift);
    const float a = float(f) * kPi / 180.f;  // f degrees
    for (int k = 0; k < 2; ++k) {
      const Vec3 knee = J.row(1 + k).transpose() - Vec3(0, 0.4f, 0);
      J.row(4 + k) = knee.transpose();
      J.row(7 + k) = (knee + 0.4f * Vec3(0, -std::cos(a), -std::sin(a))).transpose();
    }
    m.push_back(J);
  }
  BOOST_TEST(gaitMetrics(m, kFps, 0.f, kRest).kneeFlexionRangeDeg == 54.0, boost::test_tools::tolerance(1e-3));
}

BOOST_AUTO_TEST_CASE(average_leaves_undefined_out) {
  GaitAverage a;
  a.add(gaitMetrics(stepping(109), kFps, 0.f, kRest));
  a.add(gaitMetrics(standing(40), kFps, 0.f, kRest));
  BOOST_TEST(a.motions == 2);
  BOOST_TEST(a.defined("cadence_spm") == 1);
  BOOST_TEST(a.mean("cadence_spm") == 100.0, boost::test_tools::tolerance(1e-6));
  BOOST_TEST(a.defined("contact_fraction") == 2);
  BOOST_TEST(a.mean("steps") == 3.0);
  BOOST_CHECK_THROW(a.mean("nope"), Error);
  BOOST_TEST(std::isnan(GaitAverage{}.mean("jerk_mps3")));
}

BOOST_AUTO_TEST_CASE(bad_input) {
  BOOST_CHECK_THROW(gaitMetrics({}, kFps, 0.f, kRest), Error);
  BOOST_CHECK_THROW(gaitMetrics(standing(5), 0.f, 0.f, kRest), Error);
  BOOST_CHECK_THROW(gaitMetrics(standing(5), kFps, std::nanf(""), kRest), Error);
  BOOST_CHECK_THROW(gaitMetrics(std::vector<Points>(3, Points::Zero(12, 3)), kFps, 0.f, kRest), Error);
  std::vector<Points> m = standing(5);
  m[2](3, 1) = std::nanf("");
  BOOST_CHECK_THROW(gaitMetrics(m, kFps, 0.f, kRest), Error);
  try {
    gaitMetrics({}, kFps, 0.f, kRest);
  } catch (const Error& e) {
    BOOST_TEST(std::string(e.what()).rfind("gait metrics: ", 0) == 0);
  }
}

// CMU 07_01 (subject 7, walk) on the default body at 30 fps. Frames checked by hand from the
// printed heel / toe heights above their rest heights and toe speeds: the right foot stands on
// frames 1-15 (heel and toe within 2 cm of rest, toe under 0.4 m/s; heel rising from 13) and
// 33-47, and swings 16-32 (toe up to 12 cm, 1-4 m/s); the left foot swings 0-15 and 33-49 and
// stands 16-32 and 50-64. Touchdowns: left 16, right 33, left 50, right 65
// (the right foot's run from frame 1 follows one frame off the floor: not a touchdown).
BOOST_AUTO_TEST_CASE(captured_walk_07_01) {
  const BodyModel model = buildMannequin();
  const std::string path = dataDir() + "/mocap/cmu/daz_friendly/07_01.bvh";
  const Motion m = retargetBvh(loadBvh(path), model, RetargetOptions{}, nullptr, path);
  BOOST_TEST(m.fps == 30.f);
  BodyWorkspace ws = makeWorkspace(model);
  const FootRest rest = footRest(model, m.beta, ws);
  const PosedMotion pm = poseMotion(model, m, false);
  const FootContacts c = footContactLabels(pm.joints, m.fps, 0.f, rest);
  for (int f = 2; f <= 12; ++f) BOOST_TEST(c.foot(f, 1), "right foot planted at frame " << f);
  for (int f = 34; f <= 44; ++f) BOOST_TEST(c.foot(f, 1), "right foot planted at frame " << f);
  for (int f = 18; f <= 30; ++f) BOOST_TEST(!c.foot(f, 1), "right foot swings at frame " << f);
  for (int f = 1; f <= 12; ++f) BOOST_TEST(!c.foot(f, 0), "left foot swings at frame " << f);
  for (int f = 35; f <= 47; ++f) BOOST_TEST(!c.foot(f, 0), "left foot swings at frame " << f);
  for (int f = 18; f <= 30; ++f) BOOST_TEST(c.foot(f, 0), "left foot planted at frame " << f);
  for (int f = 51; f <= 62; ++f) BOOST_TEST(c.foot(f, 0), "left foot planted at frame " << f);

  const GaitMetrics g = gaitMetrics(pm.joints, m.fps, 0.f, rest);
  BOOST_TEST_MESSAGE("07_01: skate " << g.footSkateToeMps << " m/s, contact " << g.contactFraction << ", clearance "
                                     << g.swingClearanceM << " m (" << g.swings << " swings), step " << g.stepLengthM << " m ("
                                     << g.steps << " steps), cadence " << g.cadenceSpm << " /min, speed " << g.speedMps
                                     << " m/s, knee range " << g.kneeFlexionRangeDeg << " deg, pelvis range "
                                     << g.pelvisHeightRangeM << " m, jerk " << g.jerkMps3);
  BOOST_TEST(g.steps == 4);
  BOOST_TEST(g.cadenceSpm > 90.0);
  BOOST_TEST(g.cadenceSpm < 130.0);
  BOOST_TEST(g.stepLengthM > 0.55);
  BOOST_TEST(g.stepLengthM < 0.9);
  BOOST_TEST(g.speedMps > 1.0);
  BOOST_TEST(g.speedMps < 1.6);
  BOOST_TEST(g.swingClearanceM > 0.08);
  BOOST_TEST(g.swingClearanceM < 0.16);
  BOOST_TEST(g.contactFraction > 0.4);  // 0.48: the labels call heel-off and the settling frames swing
  BOOST_TEST(g.contactFraction < 0.7);
  BOOST_TEST(g.kneeFlexionRangeDeg > 35.0);
  BOOST_TEST(g.kneeFlexionRangeDeg < 75.0);
  BOOST_TEST(g.pelvisHeightRangeM > 0.02);
  BOOST_TEST(g.pelvisHeightRangeM < 0.06);
  BOOST_TEST(g.footSkateToeMps < 0.2);
}

// The eval realism table: ratios against the captured test walks, undefined cells, extra columns.
BOOST_AUTO_TEST_CASE(realism_table_ratios_and_extra_columns) {
  RealismRow ref, other;
  ref.key = "mocap_test_walk", ref.name = "motion capture, walks (test)", ref.source = "mocap";
  ref.gait.add(gaitMetrics(stepping(109), kFps, 0.f, kRest));
  other.key = "ours_opt_walk", other.name = "Ours w/ opt, walk cases", other.source = "synthesis";
  other.gait.add(gaitMetrics(stepping(109, 0.2f), kFps, 0.f, kRest));
  other.gait.add(gaitMetrics(standing(40), kFps, 0.f, kRest));
  other.extra["realism_fid"] = 12.5;
  const RealismTable t = makeRealismTable({ref, other});
  BOOST_TEST(t.reference == 0);
  const RealismRatios q = realismRatios(t, t.rows[1]);
  BOOST_TEST(q.skate == other.gait.mean("foot_skate_toe_mps") / ref.gait.mean("foot_skate_toe_mps"), boost::test_tools::tolerance(1e-9));
  BOOST_TEST(q.contactPts == 100 * (other.gait.mean("contact_fraction") - ref.gait.mean("contact_fraction")), boost::test_tools::tolerance(1e-9));
  BOOST_TEST(q.clearance == 1.0, boost::test_tools::tolerance(1e-3));  // the standing motion has no swing: left out
  BOOST_TEST(realismRatios(t, t.rows[0]).skate == 1.0);
  const std::string md = t.markdown();
  BOOST_TEST(md.find("realism_fid") != std::string::npos);
  BOOST_TEST(md.find("12.500") != std::string::npos);
  BOOST_TEST(md.find("| Ours w/ opt, walk cases | 2 |") != std::string::npos);
  const std::string csv = t.csv();
  BOOST_TEST(csv.substr(0, csv.find('\n')).find(",realism_fid") != std::string::npos);
  const auto j = nlohmann::json::parse(t.json());
  BOOST_TEST(j["reference"].get<std::string>() == "mocap_test_walk");
  BOOST_TEST(j["rows"][1]["defined"]["cadence_spm"].get<int>() == 1);
  BOOST_TEST(j["rows"][0]["extra"].empty());
  BOOST_TEST(j["rows"][1]["extra"]["realism_fid"].get<double>() == 12.5);
  // without a reference row every ratio is undefined
  BOOST_TEST(std::isnan(realismRatios(makeRealismTable({other}), other).skate));
}
