// Scores of a synthesized motion in its scene. Contract in synthesizer.h.
#include <cmath>
#include <nlohmann/json.hpp>

#include "longmotion/metrics.h"
#include "longmotion/synthesizer.h"

namespace lm {

std::string synthesisSummaryJson(const std::string& sceneName, const SynthesisRequest& rq, const SynthesisResult& res,
                                 const SynthesisScores& sc) {
  auto r4 = [](double x) { return std::round(x * 1e4) / 1e4; };
  nlohmann::json j;
  j["scene"] = sceneName;
  j["action"] = endActionName(rq.action);
  j["frames"] = res.motion.numFrames();
  j["seconds"] = r4(res.motion.seconds());
  j["segments"] = int(res.subgoalFrames.size()) - 1;
  j["route_length_m"] = r4(res.path.length);
  j["non_collision"] = r4(sc.nonCollision);
  j["contact"] = r4(sc.contact);
  j["penetration_mean"] = r4(sc.penetrationMean);
  j["penetration_max"] = r4(sc.penetrationMax);
  j["foot_skate_mps"] = r4(sc.footSkateMps);
  j["jerk_mps3"] = r4(sc.jerk);
  j["goal_err_m"] = r4(sc.goalErrM);
  if (res.sit) {
    j["sit_success"] = sc.sitSuccess;
    j["sit_gluteus_sdf_m"] = r4(sc.sitGluteusSdf);
  }
  if (rq.optimize) {
    auto e = [](const MotionEnergies& m) {
      return nlohmann::json{{"collision", m.collision}, {"foot", m.foot}, {"contact", m.contact}, {"smooth", m.smooth}};
    };
    j["energy_before"] = e(res.before);
    j["energy_after"] = e(res.after);
  }
  j["realism"] = nlohmann::json::parse(gaitMetricsJson(sc.realism));
  j["timings_s"] = {{"plan", r4(res.seconds.plan)}, {"subgoals", r4(res.seconds.subgoals)},
                    {"walking", r4(res.seconds.walking)}, {"segments", r4(res.seconds.segments)},
                    {"optimize", r4(res.seconds.optimize)}, {"foot_lock", r4(res.seconds.footLock)},
                    {"synthesize", r4(res.seconds.total)}};
  if (!res.snapped.empty()) {
    j["snapped"] = nlohmann::json::array();
    for (const SynthesisResult::Snapped& q : res.snapped)
      j["snapped"].push_back({{"point", q.point}, {"from", {r4(q.from.x()), r4(q.from.y())}}, {"to", {r4(q.to.x()), r4(q.to.y())}},
                              {"moved_m", r4(q.movedM)}});
  }
  j["locomotion"] = locomotionName(rq.locomotion);
  if (!res.steps.empty()) {
    j["steps"] = nlohmann::json::array();
    for (size_t i = 0; i < res.steps.size(); ++i) {
      const SynthesisResult::Step& st = res.steps[i];
      nlohmann::json o = {{"kind", endActionName(st.kind)}, {"frames", {st.first, st.last}}};
      if (i < sc.steps.size()) {
        o["success"] = sc.steps[i].success;
        o["goal_err_m"] = r4(sc.steps[i].goalErrM);
        if (st.seatedFrame >= 0) o["seated_frame"] = st.seatedFrame, o["sit_gluteus_sdf_m"] = r4(sc.steps[i].sitGluteusSdf);
      }
      j["steps"].push_back(o);
    }
  }
  if (res.walking)
    j["walking"] = {{"frames", res.walking->frames}, {"searches", res.walking->searches}, {"switches", res.walking->switches},
                    {"end_correction_m", r4(res.walking->endCorrectionM)}};
  if (res.footLock)
    j["foot_lock"] = {{"contact_runs", res.footLock->runs}, {"swings_lifted", res.footLock->lifted},
                      {"unreached", res.footLock->unreached}, {"max_displacement_m", r4(res.footLock->maxDisplacementM)}};
  if (rq.optimize) {  // where the optimizer's time went (MotionOptimizerProfile)
    const MotionOptimizerProfile& p = res.optimizerProfile;
    j["timings_s"]["optimize_phases"] = {{"decoder", r4(p.decoder)}, {"body", r4(p.body)}, {"energies", r4(p.energies)},
                                         {"backward", r4(p.backward)}, {"adam", r4(p.adam)}};
  }
  return j.dump();
}

SynthesisScores scoreSynthesis(const BodyModel& body, const PreparedScene& ps, const SynthesisRequest& rq,
                               const SynthesisResult& res) {
  SynthesisScores s;
  const PosedMotion pm = poseMotion(body, res.motion, true);
  const SceneScores sc = sceneScores(ps.sdf, pm.vertices);
  s.nonCollision = sc.nonCollision;
  s.contact = sc.contact;
  s.penetrationMean = sc.penetrationMean;
  s.penetrationMax = sc.penetrationMax;
  const float floorY = ps.sdf.floorY();
  s.footSkateMps = footSkatingMps(pm.vertices, {body.contactParts.at("left_foot_sole"), body.contactParts.at("right_foot_sole")},
                                  res.motion.fps, floorY);
  if (pm.joints.size() >= 4) s.jerk = meanJerk(pm.joints, res.motion.fps);
  Eigen::Vector2f goal = res.sit ? res.sit->seated : rq.end;
  for (const SynthesisResult::Snapped& q : res.snapped)
    if (q.point == "end") goal = q.to;  // the end moved onto the walkable area
  s.goalErrM = goalErrorM(pm.joints.back().row(0).transpose(), goal);
  BodyWorkspace ws = makeWorkspace(body);
  s.realism = gaitMetrics(pm.joints, res.motion.fps, floorY, footRest(body, res.motion.beta, ws));
  if (res.sit) {
    const SitCheck c = sitCheck(ps.sdf, pm.vertices.back(), body.contactParts.at("gluteus"), floorY);
    s.sitSuccess = c.success;
    s.sitGluteusSdf = c.minSdf;
  }
  for (const SynthesisResult::Step& st : res.steps) {
    SynthesisScores::Step q;
    if (st.seatedFrame >= 0) {
      const SitCheck c = sitCheck(ps.sdf, pm.vertices[size_t(st.seatedFrame)], body.contactParts.at("gluteus"), floorY);
      q.success = c.success;
      q.sitGluteusSdf = c.minSdf;
      q.goalErrM = goalErrorM(pm.joints[size_t(st.seatedFrame)].row(0).transpose(), st.target);
    } else {
      q.goalErrM = goalErrorM(pm.joints[size_t(st.last)].row(0).transpose(), st.target);
      q.success = q.goalErrM < 0.1;
    }
    s.steps.push_back(q);
  }
  if (!res.steps.empty() && !res.sit) s.goalErrM = s.steps.back().goalErrM;
  return s;
}

}  // namespace lm
