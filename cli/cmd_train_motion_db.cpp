// `longmotion train motion-db`: builds the MotionMatcher's database (motion_database_build.h) from
// the training subjects' walks and turns, with a progress line and a JSON summary.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/atomic_write.h"
#include "longmotion/mannequin.h"
#include "longmotion/motion_database_build.h"
#include "longmotion/pose_prior.h"

namespace lm::cli {

int trainMotionDb(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion train motion-db [--data DIR] [--models DIR] [--out FILE] [--limit N] [--no-mirror]\n"
        "  Builds the motion-matching database (motion_matching.h): the training subjects' walk and\n"
        "  turn clips of DIR/mocap/cmu (default $LONGMOTION_DATA or ../shared/data), the sit-downs and\n"
        "  stand-ups of their sit clips, and the mirror images of all, retargeted onto the default\n"
        "  body, poses encoded with the pose prior of\n"
        "  --models. Writes FILE (default <models>/motion_db.safetensors) and prints a JSON summary.\n"
        "  --limit N: only the first N clips (tests).\n");
    return 0;
  }
  Args a(argv, {"no-mirror"}, {"data", "models", "out", "limit"}, "train motion-db");
  const std::string data = a.get("data", defaultDataPath());
  const std::string models = modelsDir(a);
  const std::string out = a.get("out", models + "/motion_db.safetensors");
  MotionDatabaseBuildOptions o;
  o.dataDir = data;
  o.mirror = !a.has("no-mirror");
  o.limit = a.integer("limit", 0, 0, 100000);
  const auto t0 = std::chrono::steady_clock::now();
  PosePrior prior;
  prior.load(models + "/pose_prior.safetensors");
  const BodyModel body = buildMannequin();
  const MotionDatabase db = buildMotionDatabase(body, prior, o, [&](int done, int total) {
    std::fprintf(stderr, "\rtrain motion-db: %d / %d clips retargeted", done, total);
    if (done == total) std::fprintf(stderr, "\n");
  });
  const std::string bytes = db.toBytes();
  writeFileAtomic(out, bytes);
  int searchable = 0;
  for (auto s : db.searchable) searchable += s;
  nlohmann::ordered_json j;
  j["out"] = out;
  j["clips"] = db.clips();
  j["frames"] = db.frames;
  j["seconds_of_motion"] = db.frames / 30.0;
  j["searchable_frames"] = searchable;
  j["transitions"] = nlohmann::ordered_json::array();
  for (const TransitionClip& t : db.transitions)
    j["transitions"].push_back({{"name", t.name}, {"kind", transitionKindName(t.kind)}, {"frames", t.frames},
                                {"seated_pelvis_height", std::round(t.seatedHeight * 1000) / 1000}});
  j["bytes"] = bytes.size();
  j["elapsed_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}

}  // namespace lm::cli
