// longmotion — `longmotion eval scripts`: a fixed, seeded set of scripts (SynthesisRequest::steps)
// over the evaluation's scenes — sit on one seat, stand up, walk, sit on another — and the scores
// of each: every step's success, non-collision, the fastest pelvis speed (a teleport would show
// there) and the toe skating of the walking steps.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "longmotion/eval_cases.h"

namespace lm {

struct ScriptCase {
  int scene = 0;
  std::uint64_t seed = 1;
  Eigen::Vector2f start = Eigen::Vector2f::Zero();
  std::vector<SynthesisStep> steps;
  std::string text;   ///< the steps in the --steps grammar
  std::string label;  ///< "<scene> script #k"
};

/// Per scene with at least two seats that have a walkable standing point: `perScene` scripts
/// "sit@seat A:2; walk@P; sit@seat B:1" with A ≠ B, P a walkable point at least 1 m from both
/// seats' standing points and the start a walkable point, drawn from `seed` (the same scenes and
/// seed give the same cases). Scenes without two seats give none.
std::vector<ScriptCase> makeScriptCases(const std::vector<EvalScene>& scenes, int perScene, std::uint64_t seed);

struct ScriptRun {
  bool ok = false;
  std::string error;            ///< when !ok: the synthesizer's message
  std::vector<bool> stepSuccess;
  double nonCollision = 0, maxPelvisSpeedMps = 0, walkToeSkateMps = 0, seconds = 0, elapsedS = 0;
  Motion motion;                ///< kept for filmstrips
};

/// Runs one case with the default request settings and scores it (scoreSynthesis per step; pelvis
/// speed from frame to frame; toe skating over the frames of walking steps).
ScriptRun runScriptCase(const SynthesisModels& models, const EvalScene& scene, const BodyModel& body, const ScriptCase& c);

}  // namespace lm
