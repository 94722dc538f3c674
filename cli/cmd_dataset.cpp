// `longmotion dataset build`: training datasets (segments, sub-goal samples, scene pairings, point
// crops) from the motion capture folder; writes FILE (safetensors) and FILE.stats.json.
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli.h"
#include "longmotion/dataset.h"

namespace lm::cli {

namespace {
void printProgress(int done, int total, const std::string& clip) {
  std::fprintf(stderr, "\rdataset: %d/%d clips (%s)          ", done, total, clip.c_str());
  if (done == total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}
}  // namespace

int datasetBuild(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion dataset build --out FILE [--data DIR] [--pairings N] [--seed S] [--points N]\n"
        "                                [--only FILE,FILE,...] [--no-mirror] [--threads N] [--json]\n"
        "  Retargets every clip of DIR/mocap/cmu (default: $LONGMOTION_DATA or ../shared/data) onto the\n"
        "  default body, adds mirror images, and writes FILE (safetensors):\n"
        "    segments: 62-frame windows (start, 60 in-between, end) with start-end pelvis distance >= 0.5 m,\n"
        "      plus sit_down / stand_up / lie_down / get_up windows of any distance; per frame the 65-d body\n"
        "      vector (t, 6D r, 32-d pose-prior mean p, 24 hand PCA) canonicalized to the start body;\n"
        "    subgoals: static bodies every 10 frames with their state (standing, seated, floor, lying);\n"
        "    scene pairings: N seeded recipes per clip (floor, walls, a seat under every seated run,\n"
        "      platforms under raised feet, distractors outside the swept volume; stored in the metadata)\n"
        "      and per sample and pairing a crop of --points scene points (default 1024) in its frame.\n"
        "  Split by subject (train / validation / test, see mocap_corpus.h). Also writes FILE.stats.json:\n"
        "  counts and hours per split and class, and the pairing fit (gluteus-seat distance, penetration).\n"
        "  --pairings N  scene pairings per clip and mirror (1..16, default 2)   --seed S  (default 1)\n"
        "  --only F,...  only these manifest files (e.g. mb_friendly/75_18.bvh)  --json  print the stats\n"
        "  --no-mirror   skip the mirror images   --threads N  worker threads (default 2; same bytes)\n"
        "  --pose-prior FILE  pose prior weights (default models/pose_prior.safetensors)\n"
        "  --segment-stride N  frames between segment starts (default 10; the committed weights use 5)\n"
        "  --subgoal-stride N  frames between sub-goal samples (default 10)\n");
    return 0;
  }
  Args a(argv, {"json", "no-mirror"}, {"data", "out", "pairings", "seed", "points", "only", "threads", "pose-prior", "segment-stride", "subgoal-stride"},
         "dataset build");
  if (!a.positional().empty()) throw Error("dataset build: unexpected argument '" + a.positional()[0] + "'");
  if (!a.has("out")) throw Error("dataset build: --out FILE is required");
  DatasetOptions o;
  o.dataDir = a.get("data", defaultDataPath());
  o.posePriorPath = a.get("pose-prior", "models/pose_prior.safetensors");
  o.pairings = a.integer("pairings", 2, 1, 16);
  o.seed = std::uint64_t(a.integer("seed", 1, 0, 2147483647));
  o.points = a.integer("points", 1024, 16, 16384);
  o.threads = a.integer("threads", 2, 1, 64);
  o.mirror = !a.has("no-mirror");
  o.segmentStride = a.integer("segment-stride", 10, 1, 61);
  o.subgoalStride = a.integer("subgoal-stride", 10, 1, 300);
  if (a.has("only")) {
    std::stringstream ss(a.get("only"));
    std::string f;
    while (std::getline(ss, f, ','))
      if (!f.empty()) o.onlyFiles.push_back(f);
  }
  const auto t0 = std::chrono::steady_clock::now();
  DatasetResult r = buildDataset(o, a.has("json") ? nullptr : printProgress);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string out = a.get("out");
  writeFileAtomic(out, r.bytes);
  nlohmann::json st = nlohmann::json::parse(r.statsJson);
  st["out"] = out;
  st["bytes"] = r.bytes.size();
  st["build_seconds"] = secs;
  writeFileAtomic(out + ".stats.json", st.dump(2) + "\n");
  if (a.has("json")) {
    std::printf("%s\n", st.dump().c_str());
  } else {
    std::printf("%s: %d clips, %d segments, %d sub-goal samples, %d scene recipes, %.1f MB in %.1f s\n", out.c_str(),
                r.clips, r.segments, r.subgoals, r.recipes, r.bytes.size() / 1e6, secs);
    const auto& p = st["pairing"];
    std::printf("  pairing: seated frames %d, gluteus within 3 cm %.1f %%, seated penetration (<-2 cm) mean %.2f %% max %.2f %%,\n"
                "           walk penetration mean %.3f %% max %.3f %%\n",
                p["seated_frames_measured"].get<int>(), 100 * p["seated_frames_gluteus_within_3cm"].get<double>(),
                100 * p["seated_penetration_2cm_mean"].get<double>(), 100 * p["seated_penetration_2cm_max"].get<double>(),
                100 * p["walk_penetration_mean"].get<double>(), 100 * p["walk_penetration_max"].get<double>());
    std::printf("  stats: %s.stats.json\n", out.c_str());
  }
  return 0;
}

}  // namespace lm::cli
