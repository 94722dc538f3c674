// longmotion — the long-term cases and methods of the evaluation (docs/eval.md, "Cases" and
// "Baselines"), shared by `longmotion eval` and `longmotion eval realism`: the scenes (GLB rooms and
// generated rooms), the seeded walk and sit cases of 2, 4 and 6 s in them, the weights every
// method needs and the list of long-term methods (segment stages for synthesizeWith).
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "longmotion/eval_synthesis.h"
#include "longmotion/networks.h"
#include "longmotion/synthesizer.h"

namespace lm {

struct EvalScene {
  std::string name, group;  ///< group: "rooms" (the GLB rooms) or "generated"
  PreparedScene ps;
};

/// Every .glb of scenesDir ("none": no rooms; sorted by name, group "rooms") and `rooms` generated
/// rooms with seeds roomSeed, roomSeed + 1, … (group "generated"), prepared with the synthesizer's
/// defaults. onPrepared(name, seconds) is called after each. Throws lm::Error("eval: ...") when
/// there are no scenes, scenesDir is not a directory or holds no .glb.
std::vector<EvalScene> loadEvalScenes(const std::string& scenesDir, int rooms, int roomSeed,
                                      const std::function<void(const std::string&, double)>& onPrepared = {});

struct EvalCase {
  int scene = 0, segments = 1;  ///< index into the scenes; 1, 2 or 3 segments = 2, 4, 6 s
  EndAction action = EndAction::Walk;
  Eigen::Vector2f start = Eigen::Vector2f::Zero(), end = Eigen::Vector2f::Zero();
  std::uint64_t seed = 1;       ///< synthesis seed
  std::string label;            ///< "<scene> walk 4 s #2", "<scene> sit 6 s"
};
/// "walk" or "sit".
const char* evalCaseKind(const EvalCase& c);

/// A point on the largest walkable component of the map, drawn from rng (up to 2000 tries; false
/// when none was found).
bool randomWalkablePoint(const WalkableMap& m, std::mt19937_64& rng, Eigen::Vector2f& p);

/// The seeded cases of docs/eval.md: per scene and S = 1..3 segments, walkPerLength walks whose
/// planned path gives exactly S sub-goal pieces and lies within [1.1, 1.6], [2.2, 3.2] or
/// [3.3, 4.8] m; then per scene one sit of 4 s and one of 6 s when it has a usable seat. Seed =
/// baseSeed + the case index. Deterministic.
std::vector<EvalCase> makeEvalCases(const std::vector<EvalScene>& scenes, int walkPerLength, std::uint64_t baseSeed);

/// The cases whose segment count is in `segments`, and with limit > 0 only the first `limit` of
/// each kind (walk / sit × length), in order.
std::vector<EvalCase> selectEvalCases(const std::vector<EvalCase>& all, const std::vector<int>& segments, int limit);

/// The long-term method keys, in table order.
const std::vector<std::string>& evalMethodKeys();
/// A comma-separated list of keys ("" → empty: every available method). Throws lm::Error
/// ("--methods: ...") for an unknown key or an empty list.
std::vector<std::string> parseEvalMethodKeys(const std::string& list);

/// The weights of every method, from one directory. sm (ours), the optional files loaded when
/// present; routeNoScene / poseNoScene point at the no-scene files or at the ours ensemble's first
/// member without scene input. Throws lm::Error("eval: ...") when the directory or a required file
/// (pose_prior, route_ours, pose_ours, cvae_ours) is missing.
struct EvalModels {
  std::string dir;
  SynthesisModels sm;
  std::unique_ptr<RouteNet> routePaper, routeNoSceneFile, routeTOnly;
  std::unique_ptr<PoseNet> posePaper, poseNoSceneFile;
  std::unique_ptr<BaseNet> baseOurs, basePaper;
  const RouteNet* routeNoScene = nullptr;
  const PoseNet* poseNoScene = nullptr;
  std::vector<std::string> missing;  ///< optional weights not found ("route_paper/pose_paper", …)
  static EvalModels load(const std::string& dir);
};

struct EvalMethod {
  std::string name, key;  ///< table name, evalMethodKeys() key
  bool scene = true;      ///< the segment stage sees the scene
  SegmentMethod seg;
  /// Networks: every segment from `seg`; Matching: the route walked by the MotionMatcher and
  /// `seg` only for a sit's last segment (what `synthesize` does by default).
  Locomotion locomotion = Locomotion::Networks;
};
/// The long-term methods whose weights are loaded (docs/eval.md, "Baselines"), in table order,
/// restricted to `keys` when it is not empty. The methods refer to `models` and `bank`, which must
/// outlive them. Throws lm::Error("--methods: ...") when none is left.
std::vector<EvalMethod> evalMethods(const EvalModels& models, const MotionBank& bank, const std::vector<std::string>& keys = {});

}  // namespace lm
