// `longmotion eval scripts`: the seeded script cases of eval_scripts.h (sit, stand up, walk, sit
// again) in the evaluation's scenes, with per-step success, non-collision, the fastest pelvis
// speed against captured motion's and the walking steps' toe skating; writes OUT/scripts.md,
// .json and .html (filmstrips of the first two scripts).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "cli.h"
#include "longmotion/eval_scripts.h"
#include "longmotion/filmstrip.h"
#include "longmotion/mannequin.h"
#include "longmotion/metrics.h"
#include "longmotion/mocap_corpus.h"
#include "longmotion/realism_encoder.h"

namespace lm::cli {

int evalScripts(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion eval scripts [--scenes DIR|none] [--rooms N] [--room-seed S] [--per-scene K] [--seed S]\n"
        "                               [--models DIR] [--mocap DIR] [--no-film] [--out DIR] [--json]\n"
        "  Scripts (synthesize --steps) in every .glb room of DIR (default none) and N generated rooms\n"
        "  (default 4 from seed 1001): per scene with two seats, K scripts (default 3) \"sit on seat A for\n"
        "  2 s; walk to a point; sit on seat B for 1 s\", seeded. Reports each step's success, non-collision,\n"
        "  the fastest pelvis speed (against the fastest of the captured test walks and sits of\n"
        "  DIR/mocap/cmu, default $LONGMOTION_DATA or ../shared/data: no teleport) and the walking\n"
        "  steps' toe skating. Writes OUT/scripts.md, OUT/scripts.json and OUT/scripts.html (filmstrips\n"
        "  of the first two scripts; --no-film: none); default OUT out/eval_scripts.\n");
    return 0;
  }
  Args a(argv, {"no-film", "json"}, {"scenes", "rooms", "room-seed", "per-scene", "seed", "models", "mocap", "out"}, "eval scripts");
  const std::string scenesDir = a.get("scenes", "none"), outDir = a.get("out", "out/eval_scripts");
  const int rooms = a.integer("rooms", 4, 0, 1000), roomSeed = a.integer("room-seed", 1001, 0, 1 << 30);
  const int perScene = a.integer("per-scene", 3, 1, 100);
  const std::uint64_t seed = std::uint64_t(a.integer("seed", 1, 0, 1 << 30));
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  const SynthesisModels models = SynthesisModels::load(modelsDir(a));
  const BodyModel body = buildMannequin();
  const std::vector<EvalScene> scenes = loadEvalScenes(scenesDir, rooms, roomSeed, [&](const std::string& n, double s) {
    std::fprintf(stderr, "eval scripts [%6.1f s] scene %s prepared (%.1f s)\n", elapsed(), n.c_str(), s);
  });
  const std::vector<ScriptCase> cases = makeScriptCases(scenes, perScene, seed);
  if (cases.empty()) throw Error("eval scripts: no scene has two seats with a walkable standing point");

  // the fastest pelvis of captured walks and sits (test split): what "no teleport" is read against
  const std::string mocap = a.get("mocap", defaultDataPath());
  std::set<std::string> walksAndSits;
  for (const MocapClipInfo& c : listMocap(mocap))
    if (c.split == Split::Test && (c.category == "walk" || c.category == "sit")) walksAndSits.insert(c.file);
  double capturedMax = 0;
  for (const CapturedJoints& c : capturedJoints(mocap, Split::Test, body, false, 0)) {
    if (!walksAndSits.count(c.file)) continue;
    for (size_t f = 1; f < c.joints.size(); ++f)
      capturedMax = std::max(capturedMax, double((c.joints[f].row(0) - c.joints[f - 1].row(0)).norm()) * 30.0);
  }

  std::vector<ScriptRun> runs;
  for (size_t i = 0; i < cases.size(); ++i) {
    runs.push_back(runScriptCase(models, scenes[size_t(cases[i].scene)], body, cases[i]));
    const ScriptRun& r = runs.back();
    std::fprintf(stderr, "eval scripts [%6.1f s] [%zu/%zu] %s: %s\n", elapsed(), i + 1, cases.size(), cases[i].label.c_str(),
                 r.ok ? ("steps " + std::to_string(std::count(r.stepSuccess.begin(), r.stepSuccess.end(), true)) + "/" +
                         std::to_string(r.stepSuccess.size()) + " ok, non-collision " + formatFixed(r.nonCollision, 4) +
                         ", fastest pelvis " + formatFixed(r.maxPelvisSpeedMps, 2) + " m/s")
                            .c_str()
                      : r.error.c_str());
  }

  // per step position (sit, walk, sit): success over the scripts
  int kinds[3] = {0, 0, 0}, okSteps[3] = {0, 0, 0}, okRuns = 0;
  double nc = 0, fastest = 0, skate = 0;
  for (const ScriptRun& r : runs) {
    for (size_t k = 0; k < 3; ++k) {
      ++kinds[k];
      if (r.ok && k < r.stepSuccess.size() && r.stepSuccess[k]) ++okSteps[k];
    }
    if (!r.ok) continue;
    ++okRuns;
    nc += r.nonCollision, skate += r.walkToeSkateMps, fastest = std::max(fastest, r.maxPelvisSpeedMps);
  }
  const double n = std::max(1, okRuns);
  std::string md = "# longmotion scripts\n\n" + std::to_string(cases.size()) + " scripts in " + std::to_string(scenes.size()) +
                   " scenes; elapsed " + formatFixed(elapsed(), 1) + " s. Each: sit on seat A 2 s → stand up → walk → sit on seat B 1 s.\n\n";
  md += "| step | success |\n|---|---:|\n";
  const char* names[3] = {"1 sit (then stand up)", "2 walk", "3 sit"};
  for (int k = 0; k < 3; ++k) md += "| " + std::string(names[k]) + " | " + formatFixed(100.0 * okSteps[k] / std::max(1, kinds[k]), 1) + " % |\n";
  md += "\n| measure | value |\n|---|---:|\n";
  md += "| scripts that ran | " + std::to_string(okRuns) + " / " + std::to_string(runs.size()) + " |\n";
  md += "| mean non-collision | " + formatFixed(nc / n, 4) + " |\n";
  md += "| fastest pelvis speed (m/s) | " + formatFixed(fastest, 2) + " |\n";
  md += "| fastest pelvis speed of captured test clips (m/s) | " + formatFixed(capturedMax, 2) + " |\n";
  md += "| walking steps' toe skating (m/s, mean) | " + formatFixed(skate / n, 3) + " |\n\n";
  md += "| script | steps | ok | non-collision | fastest pelvis m/s | walk toe skate m/s | s |\n|---|---|---|---:|---:|---:|---:|\n";
  nlohmann::ordered_json j;
  j["scripts"] = nlohmann::ordered_json::array();
  for (size_t i = 0; i < runs.size(); ++i) {
    const ScriptRun& r = runs[i];
    std::string ok;
    for (bool b : r.stepSuccess) ok += b ? "✓" : "×";
    md += "| " + cases[i].label + " | `" + cases[i].text + "` | " + (r.ok ? ok : "failed: " + r.error) + " | " +
          (r.ok ? formatFixed(r.nonCollision, 4) + " | " + formatFixed(r.maxPelvisSpeedMps, 2) + " | " + formatFixed(r.walkToeSkateMps, 3) +
                      " | " + formatFixed(r.seconds, 1)
                : "– | – | – | –") +
          " |\n";
    j["scripts"].push_back({{"label", cases[i].label}, {"steps", cases[i].text}, {"start", {cases[i].start.x(), cases[i].start.y()}},
                            {"ok", r.ok}, {"error", r.error}, {"step_success", r.stepSuccess}, {"non_collision", r.nonCollision},
                            {"max_pelvis_speed_mps", r.maxPelvisSpeedMps}, {"walk_toe_skate_mps", r.walkToeSkateMps},
                            {"seconds", r.seconds}, {"elapsed_s", r.elapsedS}});
  }
  j["step_success"] = {100.0 * okSteps[0] / std::max(1, kinds[0]), 100.0 * okSteps[1] / std::max(1, kinds[1]),
                       100.0 * okSteps[2] / std::max(1, kinds[2])};
  j["mean_non_collision"] = nc / n;
  j["max_pelvis_speed_mps"] = fastest;
  j["captured_max_pelvis_speed_mps"] = capturedMax;
  j["walk_toe_skate_mps"] = skate / n;
  j["elapsed_s"] = elapsed();

  std::string html = "<!doctype html><meta charset='utf-8'><title>longmotion scripts</title><h1>Scripts</h1>\n";
  if (!a.has("no-film"))
    for (size_t i = 0, shown = 0; i < runs.size() && shown < 2; ++i) {
      if (!runs[i].ok) continue;
      FilmstripOptions fo;
      fo.panels = 12, fo.panelWidth = 200, fo.panelHeight = 250, fo.floorY = scenes[size_t(cases[i].scene)].ps.sdf.floorY();
      html += figureHtml(cases[i].label + ": " + cases[i].text,
                         renderFilmstrip(body, runs[i].motion, &scenes[size_t(cases[i].scene)].ps.scene, fo));
      ++shown;
    }
  std::filesystem::create_directories(outDir);
  writeFileAtomic(outDir + "/scripts.md", md);
  writeFileAtomic(outDir + "/scripts.json", j.dump(2) + "\n");
  writeFileAtomic(outDir + "/scripts.html", html);
  if (a.has("json")) std::printf("%s\n", j.dump(2).c_str());
  else std::printf("%s", md.c_str());
  return okRuns == int(runs.size()) ? 0 : 1;
}

}  // namespace lm::cli
