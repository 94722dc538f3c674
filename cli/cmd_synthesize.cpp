// `longmotion synthesize` and `longmotion demo`: the whole method on a scene file or a generated
// room; GLB (scene + animated body + gray sub-goal bodies), motion JSON, AMASS npz, BVH, top-view
// PNG; a summary (or --json) with the in-scene scores and per-stage timings.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/filmstrip.h"
#include "longmotion/mannequin.h"
#include "longmotion/motion_export.h"
#include "longmotion/request_json.h"
#include "longmotion/room_generator.h"
#include "longmotion/synthesizer.h"

namespace lm::cli {

namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

double r4(double x) { return std::round(x * 1e4) / 1e4; }

// "x,z[,heading]" → position (+ heading)
void parsePoint(const Args& a, const std::string& key, Eigen::Vector2f& p, std::optional<float>* heading) {
  const std::vector<float> v = a.floats(key, heading ? 3 : 2);
  if (v.size() < 2) throw Error("--" + key + ": expected x,z" + std::string(heading ? "[,heading_deg]" : ""));
  for (float x : v)  // finite doubles beyond the float range
    if (!std::isfinite(x)) throw Error("--" + key + ": a value is out of the float range");
  p = Eigen::Vector2f(v[0], v[1]);
  if (heading) {
    heading->reset();
    if (v.size() == 3) *heading = v[2];
  }
}

std::vector<Eigen::Vector2f> parseVia(const std::string& s) {
  std::vector<Eigen::Vector2f> out;
  size_t pos = 0;
  while (pos < s.size()) {
    size_t e = s.find(';', pos);
    if (e == std::string::npos) e = s.size();
    const std::string item = s.substr(pos, e - pos);
    float x = 0, z = 0;
    char extra = 0;
    if (std::sscanf(item.c_str(), " %f , %f %c", &x, &z, &extra) != 2 || !std::isfinite(x) || !std::isfinite(z))
      throw Error("--via: '" + item + "' is not x,z (points are separated by ';')");
    out.emplace_back(x, z);
    pos = e + 1;
  }
  return out;
}

struct Outputs {
  std::string glb, motionJson, npz, bvh, png, film;
  int filmFrames = 8;
  bool subgoals = true;
};

json runAndWrite(const Scene& sceneIn, const std::string& sceneName, SynthesisRequest rq, const std::string& models,
                 NetVariant variant, const Outputs& out, bool quiet) {
  const auto t0 = std::chrono::steady_clock::now();
  const BodyModel body = buildMannequin();
  const double bodySeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const SynthesisModels m = SynthesisModels::load(models, variant);
  const auto t1 = std::chrono::steady_clock::now();
  const PreparedScene ps = prepareScene(sceneIn);
  const double prepSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  std::string lastStage;
  bool drawn = false;
  SynthesisResult res;
  try {
  res = synthesize(m, ps, body, rq, [&](const std::string& stage, double f) {
    if (quiet || f <= 0) return;  // nothing before planning succeeded: its errors stay one line
    drawn = true;
    const int w = 30, n = int(std::lround(f * w));
    std::fprintf(stderr, "\rsynthesize [%s%s] %3d%%  %-16s", std::string(size_t(n), '#').c_str(), std::string(size_t(w - n), '.').c_str(),
                 int(std::lround(100 * f)), stage.c_str());
    lastStage = stage;
  });
  } catch (...) {
    if (drawn) std::fprintf(stderr, "\n");  // the error line goes below the progress bar
    throw;
  }
  if (!quiet) std::fprintf(stderr, "\n");
  const SynthesisScores sc = scoreSynthesis(body, ps, rq, res);
  if (!out.glb.empty()) {
    MotionGlbOptions go;
    go.scene = &ps.scene;
    if (out.subgoals) go.subgoalFrames = res.subgoalFrames;
    writeMotionGlb(out.glb, body, res.motion, go);
  }
  json j = json::parse(synthesisSummaryJson(sceneName, rq, res, sc));
  for (auto [k, v] : {std::pair<const char*, double>{"body", bodySeconds}, {"scene_prep", prepSeconds}, {"sdf", ps.sdfSeconds},
                      {"contact_index", ps.contactSeconds}, {"walkable", ps.walkSeconds}})
    j["timings_s"][k] = r4(v);
  j["model"] = netVariantName(variant);
  if (!out.motionJson.empty()) {
    MotionDocument doc;
    doc.motion = res.motion;
    doc.body = "longmotion mannequin";
    doc.subgoalFrames = res.subgoalFrames;
    doc.metrics = j;
    writeMotionJson(out.motionJson, doc);
  }
  if (!out.npz.empty()) writeAmassNpz(out.npz, body, res.motion);
  if (!out.bvh.empty()) writeMotionBvh(out.bvh, body, res.motion);
  if (!out.png.empty()) writePng(out.png, renderSynthesisTopView(ps, res));
  if (!out.film.empty()) {
    FilmstripOptions fo;
    fo.panels = out.filmFrames;
    writePng(out.film, renderFilmstrip(body, res.motion, &ps.scene, fo));
  }
  json files = json::object();
  for (auto [k, v] : {std::pair<const char*, std::string>{"glb", out.glb}, {"json", out.motionJson}, {"npz", out.npz}, {"bvh", out.bvh},
                      {"png", out.png}, {"film", out.film}})
    if (!v.empty()) files[k] = v;
  j["files"] = files;
  return j;
}

void printSummary(const json& j) {
  const bool matching = j.value("locomotion", std::string("networks")) == "matching";
  const std::string what = j.contains("steps") ? "a script of " + std::to_string(j["steps"].size()) + " steps"
                                               : "action " + j["action"].get<std::string>();
  if (matching)
    std::printf("%s: %d frames (%.1f s, route %.2f m, walking by motion matching) in %s, %s\n", "synthesize", j["frames"].get<int>(),
                j["seconds"].get<double>(), j["route_length_m"].get<double>(), j["scene"].get<std::string>().c_str(), what.c_str());
  else
    std::printf("%s: %d frames (%.1f s, %d segments, route %.2f m) in %s, %s\n", "synthesize", j["frames"].get<int>(),
                j["seconds"].get<double>(), j["segments"].get<int>(), j["route_length_m"].get<double>(), j["scene"].get<std::string>().c_str(),
                what.c_str());
  std::printf("  non-collision %.4f  contact %.3f  penetration mean %.4f max %.4f  foot skate %.3f m/s  goal error %.3f m",
              j["non_collision"].get<double>(), j["contact"].get<double>(), j["penetration_mean"].get<double>(),
              j["penetration_max"].get<double>(), j["foot_skate_mps"].get<double>(), j["goal_err_m"].get<double>());
  if (j.contains("sit_success")) std::printf("  sit %s", j["sit_success"].get<bool>() ? "yes" : "no");
  std::printf("\n  time: scene %.2f s, synthesis %.2f s (sub-goals %.2f, walking %.2f, segments %.2f, optimize %.2f, foot lock %.2f)\n",
              j["timings_s"]["scene_prep"].get<double>(), j["timings_s"]["synthesize"].get<double>(), j["timings_s"]["subgoals"].get<double>(),
              j["timings_s"]["walking"].get<double>(), j["timings_s"]["segments"].get<double>(), j["timings_s"]["optimize"].get<double>(),
              j["timings_s"]["foot_lock"].get<double>());
  if (j.contains("steps"))
    for (size_t i = 0; i < j["steps"].size(); ++i) {
      const auto& st = j["steps"][i];
      std::printf("  step %zu %s: frames %d-%d, %s\n", i + 1, st["kind"].get<std::string>().c_str(), st["frames"][0].get<int>(),
                  st["frames"][1].get<int>(), st.value("success", false) ? "ok" : "failed");
    }
  if (j.contains("snapped"))
    for (const auto& q : j["snapped"])
      std::printf("  %s moved %.2f m onto the walkable area, to (%.3f, %.3f)\n", q["point"].get<std::string>().c_str(),
                  q["moved_m"].get<double>(), q["to"][0].get<double>(), q["to"][1].get<double>());
  for (auto& [k, v] : j["files"].items()) std::printf("  wrote %s\n", v.get<std::string>().c_str());
}

}  // namespace

int synthesizeCmd(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion synthesize [--request FILE.json] (--scene FILE [--up y|z] [--scale S] | --room SEED)\n"
        "         --start x,z[,heading_deg] --end x,z[,heading_deg] [--via \"x,z;x,z\"] [--action walk|sit|lie]\n"
        "         [--beta b0,...] [--seed N]\n"
        "         [--out motion.glb] [--motion-json FILE] [--npz FILE] [--bvh FILE] [--png FILE] [--no-subgoals]\n"
        "         [--film FILE.png [--film-frames N]]\n"
        "         [--models DIR] [--model ours|paper] [--candidates K] [--no-optimize] [--no-foot-lock] [--locomotion L] [--snap M]\n"
        "         [--steps \"sit@x,z[:s]; walk@x,z; ...\"] [--interp] [--json]\n"
        "         [--stages \"it,lr,contact,collision,smooth,foot;...\"]   (default \"20,0.01,1,2,5,0;50,0.01,0.5,1,5,3\";\n"
        "         the reference's: \"20,0.02,2,2,0.5,0;50,0.02,1,1,0.5,1\")\n"
        "  A person walks from start to end around the furniture (route planned on the walkable floor;\n"
        "  sub-goal bodies from the CVAE; 2-second segments from RouteNet + PoseNet; optimized against\n"
        "  the scene) and, with --action sit, sits on the seat nearest to end. Headings in degrees about\n"
        "  +Y, 0 = facing +Z, 90 = facing +X. Generated rooms use parametric furniture (reproducible\n"
        "  on a fresh clone). --interp replaces the networks by linear interpolation (baseline).\n"
        "  --no-foot-lock skips the last stage (planted feet held, swing feet lifted, leg IK).\n"
        "  --steps runs a script instead of --end / --action: each step starts where the previous one ended;\n"
        "  walk@x,z walks there, sit@x,z:S sits on the seat nearest (x, z) for S seconds (default 3) and\n"
        "  stands up when a step follows (lie is refused: no lying data). --json adds \"steps\".\n"
        "  --locomotion matching (default: the route walked with captured walking, motion matching) or\n"
        "  networks (the paper: sub-goal bodies every 2 s, RouteNet + PoseNet between them).\n"
        "  --snap M: start, via and end points up to M m (default 0.3, 0 = strict) off the walkable area\n"
        "  move to the nearest walkable point (reported as \"snapped\").\n"
        "  Prints a summary, or with --json: frames, seconds, non_collision, contact, penetration_mean,\n"
        "  penetration_max, foot_skate_mps, goal_err_m, sit_success, per-stage timings.\n"
        "  --request FILE.json fills the request from a file ({\"scene\"|\"room\", \"up\", \"scale\", \"start\":[x,z,h?],\n"
        "  \"end\", \"via\":[[x,z],...], \"action\", \"beta\":[..10], \"seed\", \"candidates\", \"optimize\", \"foot_lock\", \"locomotion\", \"snap\", \"interp\"});\n"
        "  flags given as well override the file's values.\n"
        "  --film FILE.png renders a filmstrip: N (default 8, --film-frames) evenly spaced frames of the\n"
        "  body in the scene, each panel labelled with its time.\n");
    return 0;
  }
  Args a(argv, {"json", "no-optimize", "no-foot-lock", "interp", "no-subgoals"},
         {"scene", "up", "scale", "room", "start", "end", "via", "action", "beta", "seed", "out", "motion-json", "npz", "bvh", "png",
          "models", "model", "candidates", "stages", "request", "film", "film-frames", "snap", "locomotion", "steps"},
         "synthesize");
  // --request FILE.json first; every flag given overrides the file.
  RequestFile rf;
  if (a.has("request")) rf = loadRequestJson(a.get("request"));
  const bool flagScene = a.has("scene") || a.has("room");
  if (flagScene ? a.has("scene") == a.has("room") : bool(rf.scene) == bool(rf.room))
    throw Error("synthesize: give exactly one of --scene FILE or --room SEED");
  if ((!a.has("start") && !rf.hasStart) || (!a.has("end") && !a.has("steps") && !rf.hasEnd))
    throw Error("synthesize: --start x,z and --end x,z (or --steps) are required");
  SynthesisRequest rq = rf.request;
  if (a.has("start")) parsePoint(a, "start", rq.start, &rq.startHeadingDeg);
  if (a.has("end")) parsePoint(a, "end", rq.end, &rq.endHeadingDeg);
  if (a.has("via")) rq.via = parseVia(a.get("via"));
  if (a.has("action")) rq.action = parseEndAction(a.get("action"), "--action");
  if (a.has("beta")) {
    const auto b = a.floats("beta", kBetas);
    rq.beta.setZero();
    for (size_t i = 0; i < b.size(); ++i) rq.beta[int(i)] = b[i];
  }
  if (a.has("seed")) rq.seed = std::uint64_t(a.number("seed", 1, 0, 9.007e15));
  if (a.has("candidates")) rq.candidates = a.integer("candidates", 6, 1, 64);
  if (a.has("no-optimize")) rq.optimize = false;
  if (a.has("no-foot-lock")) rq.footLock = false;
  if (a.has("locomotion")) rq.locomotion = parseLocomotion(a.get("locomotion"), "--locomotion");
  if (a.has("steps")) rq.steps = parseSteps(a.get("steps"), "--steps");
  if (a.has("snap")) rq.snap = float(a.number("snap", 0.3, 0, 2));
  if (a.has("interp")) rq.useNetworks = false;
  if (a.has("stages")) {
    // "iterations,lr,contact,collision,smooth,foot;..." (weights per stage)
    rq.optimizer.stages.clear();
    std::stringstream ss(a.get("stages"));
    std::string item;
    while (std::getline(ss, item, ';')) {
      MotionStage st;
      if (std::sscanf(item.c_str(), " %d , %f , %f , %f , %f , %f", &st.iterations, &st.lr, &st.contact, &st.collision, &st.smooth, &st.foot) != 6 ||
          st.iterations < 0 || st.iterations > 10000 || !(st.lr > 0 && st.lr < 10) || !(st.contact >= 0 && st.contact <= 1e6) ||
          !(st.collision >= 0 && st.collision <= 1e6) || !(st.smooth >= 0 && st.smooth <= 1e6) || !(st.foot >= 0 && st.foot <= 1e6))
        throw Error("--stages: '" + item + "' is not iterations,lr,contact,collision,smooth,foot with sane values");
      rq.optimizer.stages.push_back(st);
    }
    if (rq.optimizer.stages.empty()) throw Error("--stages: no stage given");
  }
  Scene scene;
  std::string name;
  if (flagScene ? a.has("scene") : bool(rf.scene)) {
    ImportOptions io;
    const std::string up = a.get("up", std::string(1, rf.up));
    if (up != "y" && up != "z") throw Error("--up: '" + up + "' must be y or z");
    io.up = up[0];
    io.scale = float(a.number("scale", rf.scale, 1e-4, 1e4));
    name = flagScene ? a.get("scene") : *rf.scene;
    scene = loadScene(name, io);
  } else {
    RoomOptions ro;
    ro.seed = flagScene ? std::uint64_t(a.number("room", 1, 0, 9.007e15)) : *rf.room;
    scene = generateRoom(ro).scene;
    name = "room " + std::to_string(ro.seed);
  }
  Outputs out;
  out.glb = a.get("out", "out/motion.glb");
  out.motionJson = a.get("motion-json", "");
  out.npz = a.get("npz", "");
  out.bvh = a.get("bvh", "");
  out.png = a.get("png", "");
  out.film = a.get("film", "");
  out.filmFrames = a.integer("film-frames", 8, 1, 256);
  out.subgoals = !a.has("no-subgoals");
  const json j = runAndWrite(scene, name, rq, modelsDir(a), parseNetVariant(a.get("model", "ours"), "--model"), out, a.has("json"));
  if (a.has("json")) std::printf("%s\n", j.dump().c_str());
  else printSummary(j);
  return 0;
}

int demo(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion demo [--out FILE.glb] [--png FILE] [--film FILE.png [--film-frames N]] [--models DIR] [--locomotion L]\n"
        "                       [--motion-json FILE] [--json]\n"
        "  The main job: in a fixed generated room (seed 7, parametric furniture) the default body walks\n"
        "  from the door across the room around the furniture and sits on the sofa, with the committed\n"
        "  weights. Writes out/demo.glb (room + animated body + gray sub-goal bodies) and\n"
        "  out/demo_topview.png (route and path), and prints the summary. --film writes a filmstrip PNG;\n"
        "  --locomotion as for synthesize.\n");
    return 0;
  }
  Args a(argv, {"json"}, {"out", "png", "models", "film", "film-frames", "locomotion", "motion-json"}, "demo");
  RoomOptions ro;
  ro.seed = 7;
  const GeneratedRoom room = generateRoom(ro);
  // start just inside the door; the sofa (else any seat) is the goal
  const Affordance* seat = nullptr;
  for (const SceneObject& o : room.scene.objects)
    for (const Affordance& af : o.affordances)
      if (af.kind == Affordance::Kind::Seat && (!seat || o.category == "sofa")) seat = &af;
  if (!seat) throw Error("demo: the demo room has no seat");
  SynthesisRequest rq;
  rq.start = Eigen::Vector2f(room.targets[0].x(), room.targets[0].z());
  rq.end = Eigen::Vector2f(seat->center.x(), seat->center.z());
  rq.action = EndAction::Sit;
  rq.seed = 1;
  if (a.has("locomotion")) rq.locomotion = parseLocomotion(a.get("locomotion"), "--locomotion");
  Outputs out;
  out.glb = a.get("out", "out/demo.glb");
  out.png = a.get("png", "out/demo_topview.png");
  out.motionJson = a.get("motion-json", "");
  out.film = a.get("film", "");
  out.filmFrames = a.integer("film-frames", 8, 1, 256);
  json j = runAndWrite(room.scene, "demo room (seed 7)", rq, modelsDir(a), NetVariant::Ours, out, a.has("json"));
  if (a.has("json")) std::printf("%s\n", j.dump().c_str());
  else {
    std::printf("demo: ");
    printSummary(j);
  }
  return 0;
}

}  // namespace lm::cli
