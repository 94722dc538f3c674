// Scores of a synthesized motion in its scene. Contract in synthesizer.h.
#include "longmotion/metrics.h"
#include "longmotion/synthesizer.h"

namespace lm {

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
  const Eigen::Vector2f goal = res.sit ? res.sit->seated : rq.end;
  s.goalErrM = goalErrorM(pm.joints.back().row(0).transpose(), goal);
  if (res.sit) {
    const SitCheck c = sitCheck(ps.sdf, pm.vertices.back(), body.contactParts.at("gluteus"), floorY);
    s.sitSuccess = c.success;
    s.sitGluteusSdf = c.minSdf;
  }
  return s;
}

}  // namespace lm
