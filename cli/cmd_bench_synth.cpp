// longmotion bench (synth) — the whole synthesis, stage by stage, native and WebAssembly in one run.
// Everything is measured in this process except the WebAssembly rows, which come from
// `node wasm/bench.mjs --requests FILE` run right after on the same machine with the same requests.
//
// Requests (generated room 7, the default room): 6 s = the default request (door → across the room,
// 3 segments; wasm/tests/common.mjs); 2, 20 and 60 s = routes that start at the door and go back and
// forth between the room's targets, cut so the planner places L/2 two-second segments.
// FLOP estimates (documented next to each figure, rounded model, not a counter):
//   decoder   2·F·(32·512 + 512·512 + 512·126) per forward, ×2 with the backward (input gradient only)
//   body      per frame 55 joints × 150 (FK + its backward ×2) + P points × 4 influences × 24 (skinning),
//             ×3 with the backward
//   networks  2 × parameters × rows (each weight used once per row: the MLP layers of RouteNet, PoseNet,
//             the CVAE decoder), from the models' parameter counts
// GFLOP/s are set next to a plain Eigen GEMM of the decoder's middle layer (F×512 · 512×512) timed in
// the same run.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <unistd.h>

#include "cli.h"
#include "longmotion/gltf_export.h"
#include "longmotion/mannequin.h"
#include "longmotion/motion_export.h"
#include "longmotion/room_generator.h"
#include "longmotion/synthesizer.h"

namespace lm::cli {

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
double r4(double v) { return std::round(v * 1e4) / 1e4; }

struct BenchRequest {
  std::string name;
  float seconds = 0;
  SynthesisRequest rq;
};

// Point at arc length s along a polyline.
FloorXZ alongPath(const std::vector<FloorXZ>& p, float s) {
  for (size_t i = 1; i < p.size(); ++i) {
    const float l = (p[i] - p[i - 1]).norm();
    if (s <= l) return p[i - 1] + (p[i] - p[i - 1]) * (l > 0 ? s / l : 0.f);
    s -= l;
  }
  return p.back();
}

// A request of `segments` two-second segments: from the door, back and forth between the room's
// targets (each time to the one farthest from where the route is), the last leg cut so that the
// planner's per-leg split (smallest N with pieces ≤ 1.6 m, planner.h) gives exactly that many.
BenchRequest requestOfLength(const GeneratedRoom& room, const PreparedScene& ps, int segments) {
  std::vector<FloorXZ> targets;
  for (const Vec3& t : room.targets) targets.push_back(FloorXZ(t.x(), t.z()));
  if (targets.size() < 2) throw Error("bench: room has fewer than two targets");
  const float maxSpacing = SubgoalOptions().maxSpacing;
  std::vector<FloorXZ> legEnds;
  int have = 0;
  FloorXZ at = targets[0];
  for (int guard = 0; guard < 1000; ++guard) {
    size_t far = 0;
    float farD = -1;
    for (size_t k = 0; k < targets.size(); ++k)
      if ((targets[k] - at).norm() > farD) farD = (targets[k] - at).norm(), far = k;
    const PlannedPath leg = planPath(ps.walk, at, targets[far]);
    if (leg.length < 0.5f) throw Error("bench: no long enough leg in the room");
    const int n = int(std::ceil(leg.length / maxSpacing)), left = segments - have;
    if (n >= left) {
      BenchRequest b;
      b.rq.start = targets[0];
      b.rq.via = legEnds;
      b.rq.end = alongPath(leg.points, std::min(leg.length, maxSpacing * float(left) - 0.3f));
      b.seconds = 2.f * segments;
      return b;
    }
    have += n;
    at = targets[far];
    legEnds.push_back(at);
  }
  throw Error("bench: could not build a route");
}

template <class F> double best(int repeat, F&& f) {
  double b = 1e30;
  for (int r = 0; r < repeat; ++r) {
    auto t = Clock::now();
    f();
    b = std::min(b, since(t));
  }
  return b;
}

std::int64_t paramCount(const nn::ParamStore& ps) {
  std::int64_t n = 0;
  for (const nn::Parameter* p : const_cast<nn::ParamStore&>(ps).all()) n += p->value.numel();
  return n;
}

}  // namespace

int benchSynth(const std::vector<std::string>& argv) {
  Args a(argv, {"json", "help", "no-wasm"}, {"models", "data", "lengths", "repeat", "node", "out"}, "bench");
  if (a.has("help")) {
    std::printf(
        "usage: longmotion bench [--json] [--out FILE.json] [--repeat N] [--lengths 2,6,20,60] [--no-wasm]\n"
        "                        [--models DIR] [--data DIR] [--node NODE]\n"
        "  Times every synthesis stage (scene preparation, CVAE sub-goal bodies, RouteNet+PoseNet\n"
        "  segments, each optimization stage, export) for motions of the given lengths in generated\n"
        "  room 7, natively on 1 and 2 threads, and the same requests in WebAssembly (node wasm/bench.mjs;\n"
        "  skipped with --no-wasm or when the wasm build is missing); scene preparation of the Drake\n"
        "  living room (DIR/scenes/rooms/drake_furnished_living_room.glb) when present. Best of --repeat\n"
        "  (default 3) runs. The requests use --locomotion networks (the paper's stages, which the\n"
        "  per-stage figures describe); synth_6s_matching_native_s is the 6-s request as synthesize runs\n"
        "  it by default. Headline keys: synth_6s_native_s, synth_6s_wasm_s, synth_6s_matching_native_s,\n"
        "  scene_prep_drake_s, scaling_60s_over_6s. Other subjects: longmotion bench body|scene|nn.\n");
    return 0;
  }
  const int repeat = a.integer("repeat", 3, 1, 50);
  std::vector<float> lengths = a.has("lengths") ? a.floats("lengths", 8) : std::vector<float>{2, 6, 20, 60};
  for (float l : lengths)
    if (!(l >= 2 && l <= 120) || std::fmod(l, 2.f) != 0)
      throw Error("--lengths: each length must be an even number of seconds in 2..120");
  const std::string modelsDir = lm::cli::modelsDir(a);
  const bool quiet = a.has("json");
  auto note = [&](const char* fmt, auto... v) {
    if (!quiet) std::fprintf(stderr, fmt, v...);
  };

  json out;
  out["machine"] = {{"hardware_threads", std::thread::hardware_concurrency()}};
  const BodyModel body = buildMannequin();
  const SynthesisModels models = SynthesisModels::load(modelsDir);

  // ---- plain Eigen GEMM of the decoder's middle layer, the yardstick for GFLOP/s
  {
    const int M = 184, K = 512, N = 512;
    Eigen::MatrixXf A = Eigen::MatrixXf::Random(M, K), B = Eigen::MatrixXf::Random(K, N), C(M, N);
    C.noalias() = A * B;
    const double s = best(5 * repeat, [&] { C.noalias() = A * B; });
    out["eigen_matmul_gflops"] = r4(2.0 * M * K * N / s * 1e-9);
    out["eigen_matmul_shape"] = "184x512 * 512x512 float";
  }

  // ---- scene preparation
  RoomOptions ro;
  ro.seed = 7;
  const GeneratedRoom room = generateRoom(ro);
  json prep = json::object();
  PreparedScene ps;
  // best of `repeat` prepareScene runs on 1 and 2 threads, per part; keeps the last prepared scene
  auto prepRows = [&](const Scene& scene, const std::string& name) {
    for (int threads : {1, 2}) {
      PrepareOptions po;
      po.threads = threads;
      double sdf = 1e30, kd = 1e30, walk = 1e30, total = 1e30;
      for (int r = 0; r < repeat; ++r) {
        auto t = Clock::now();
        ps = prepareScene(scene, po);
        total = std::min(total, since(t));
        sdf = std::min(sdf, ps.sdfSeconds), kd = std::min(kd, ps.contactSeconds), walk = std::min(walk, ps.walkSeconds);
      }
      prep[name + "_" + std::to_string(threads) + "t"] = {{"total_s", r4(total)}, {"sdf_s", r4(sdf)},
                                                          {"contact_index_s", r4(kd)}, {"walkable_s", r4(walk)},
                                                          {"triangles", scene.triangles()}};
    }
  };
  const std::string drake = a.get("data", defaultDataPath()) + "/scenes/rooms/drake_furnished_living_room.glb";
  if (std::ifstream(drake).good()) {
    prepRows(loadScene(drake), "drake");
    out["scene_prep_drake_s"] = prep["drake_1t"]["total_s"];
    note("scene prep: Drake %.3f s (1 thread), %.3f s (2 threads)\n", double(prep["drake_1t"]["total_s"]),
         double(prep["drake_2t"]["total_s"]));
  } else {
    out["scene_prep_drake_s"] = nullptr;
    note("scene prep: %s not found (--data), Drake row skipped\n", drake.c_str());
  }
  prepRows(room.scene, "room7");  // last: ps is room 7, the requests' scene
  out["scene_prep"] = prep;

  // ---- requests
  std::vector<BenchRequest> reqs;
  for (float l : lengths) {
    BenchRequest b;
    if (l == 6) {
      b.rq.start = {0.5f, 4.63f};
      b.rq.end = {2.9f, 1.0f};
      b.seconds = 6;
    } else {
      b = requestOfLength(room, ps, int(l / 2));
    }
    b.rq.seed = 1;
    // the paper's stages (sub-goal bodies, RouteNet + PoseNet, the optimizer over every frame):
    // what the per-stage figures below describe and the series the recorded timings continue
    b.rq.locomotion = Locomotion::Networks;
    b.name = std::to_string(int(l)) + "s";
    reqs.push_back(b);
  }

  // FLOP counts per member pair × the number of ensemble members (every pair runs)
  std::int64_t routeP = 0, poseP = 0;
  for (const auto& r : models.routes) routeP += paramCount(r->params());
  for (const auto& p : models.poses) poseP += paramCount(p->params());
  const std::int64_t cvaeP = paramCount(models.cvae->params());
  json runs = json::array();
  std::map<std::string, double> native1;
  for (const BenchRequest& b : reqs) {
    {  // synthesis runs on the calling thread (synthesizer.h); threads only speed up scene preparation
      const int threads = 1;
      SynthesisRequest rq = b.rq;
      SynthesisResult best1;
      double bestT = 1e30;
      for (int r = 0; r < repeat; ++r) {
        SynthesisResult res = synthesize(models, ps, body, rq);
        if (res.seconds.total < bestT) bestT = res.seconds.total, best1 = std::move(res);
      }
      const SynthesisResult& res = best1;
      const int F = int(res.motion.frames.size()), S = int(res.subgoalFrames.size()) - 1;
      // export: GLB (body + scene + sub-goal bodies) and motion JSON, as `synthesize --out --motion-json`
      MotionGlbOptions go;
      go.scene = &ps.scene;
      go.subgoalFrames = res.subgoalFrames;
      std::size_t glbBytes = 0, jsonBytes = 0;
      const double glbS = best(repeat, [&] { glbBytes = encodeGlb(makeMotionGlb(body, res.motion, go)).size(); });
      MotionDocument doc;
      doc.motion = res.motion;
      doc.subgoalFrames = res.subgoalFrames;
      const double jsonS = best(repeat, [&] { jsonBytes = encodeMotionJson(doc).size(); });
      const MotionOptimizerProfile& pr = res.optimizerProfile;
      const int iters = pr.evaluations;
      const double decF = 2.0 * F * (32.0 * 512 + 512.0 * 512 + 512.0 * 126) * 2 * iters;
      const double bodyF = double(F) * (55.0 * 150 + double(pr.bodyPoints) * 4 * 24) * 3 * iters;
      const double segF = 2.0 * double(routeP + poseP) * 60.0 * S, cvaeF = 2.0 * double(cvaeP) * S * rq.candidates;
      json stages = json::array();
      const auto& st = rq.optimizer.stages;
      for (size_t k = 0; k < pr.stageSeconds.size() && k < st.size(); ++k)
        stages.push_back({{"iterations", st[k].iterations},
                          {"total_s", r4(pr.stageSeconds[k])},
                          {"per_iteration_ms", r4(st[k].iterations ? 1e3 * pr.stageSeconds[k] / st[k].iterations : 0)}});
      auto gf = [](double flops, double s) { return s > 0 ? r4(flops / s * 1e-9) : 0.0; };
      json j = {{"request", b.name},
                {"threads", threads},
                {"frames", F},
                {"segments", S},
                {"synthesize_s", r4(res.seconds.total)},
                {"plan_s", r4(res.seconds.plan)},
                {"cvae_s", r4(res.seconds.subgoals)},
                {"cvae_gflop", r4(cvaeF * 1e-9)},
                {"cvae_gflops", gf(cvaeF, res.seconds.subgoals)},
                {"route_pose_s", r4(res.seconds.segments)},
                {"route_pose_gflop", r4(segF * 1e-9)},
                {"route_pose_gflops", gf(segF, res.seconds.segments)},
                {"optimize_s", r4(res.seconds.optimize)},
                {"optimize_stages", stages},
                {"optimize_decoder_s", r4(pr.decoder)},
                {"optimize_decoder_gflop", r4(decF * 1e-9)},
                {"optimize_decoder_gflops", gf(decF / 2, pr.decoder)},  // forward half in `decoder`
                {"optimize_body_s", r4(pr.body)},
                {"optimize_body_gflops", gf(bodyF / 3, pr.body)},
                {"optimize_energies_s", r4(pr.energies)},
                {"optimize_backward_s", r4(pr.backward)},
                {"optimize_adam_s", r4(pr.adam)},
                {"export_glb_s", r4(glbS)},
                {"export_glb_bytes", glbBytes},
                {"export_json_s", r4(jsonS)},
                {"export_json_bytes", jsonBytes},
                {"total_with_export_s", r4(res.seconds.total + glbS)}};
      runs.push_back(j);
      if (threads == 1) native1[b.name] = res.seconds.total;
      note("native %-4s %d thread%s: %4d frames  synthesize %.3f s (cvae %.3f, route+pose %.3f, optimize %.3f)  glb %.3f s\n",
           b.name.c_str(), threads, threads > 1 ? "s" : " ", F, res.seconds.total, res.seconds.subgoals, res.seconds.segments,
           res.seconds.optimize, glbS);
    }
  }
  out["native"] = runs;
  out["native_threads_note"] = "synthesis is single-threaded by design; the 2-thread figures are scene preparation (scene_prep.*_2t)";
  // headline keys are always there: null when their lengths were not benchmarked
  out["synth_6s_native_s"] = native1.count("6s") ? json(r4(native1["6s"])) : json();
  // the same 6-s request as synthesize runs it by default (motion-matched walking, no optimizer
  // on it): best of --repeat
  out["synth_6s_matching_native_s"] = json();
  for (const BenchRequest& b : reqs)
    if (b.name == "6s") {
      SynthesisRequest rq = b.rq;
      rq.locomotion = Locomotion::Matching;
      double bestT = 1e30;
      for (int r = 0; r < repeat; ++r) bestT = std::min(bestT, synthesize(models, ps, body, rq).seconds.total);
      out["synth_6s_matching_native_s"] = r4(bestT);
    }
  out["scaling_60s_over_6s"] = native1.count("6s") && native1.count("60s") ? json(r4(native1["60s"] / native1["6s"])) : json();

  // ---- WebAssembly: the same requests through the npm package in Node
  out["synth_6s_wasm_s"] = nullptr;
  const std::string benchJs = "wasm/bench.mjs";
  if (!a.has("no-wasm") && std::ifstream(benchJs).good() && std::ifstream("wasm/dist/longmotion.wasm").good()) {
    json rj = json::array();
    for (const BenchRequest& b : reqs) {
      json v = json::array();
      for (const auto& p : b.rq.via) v.push_back({p.x(), p.y()});
      rj.push_back({{"name", b.name}, {"start", {b.rq.start.x(), b.rq.start.y()}}, {"end", {b.rq.end.x(), b.rq.end.y()}},
                    {"via", v}, {"seed", 1}, {"locomotion", "networks"}});
    }
    char tmpl[] = "/tmp/lm-bench-XXXXXX";
    const int fd = mkstemp(tmpl);
    if (fd < 0) throw Error("bench: cannot create a temporary file");
    close(fd);
    const std::string reqFile = tmpl, outFile = reqFile + ".out.json";
    std::ofstream(reqFile) << rj.dump();
    const std::string cmd = a.get("node", "node") + " " + benchJs + " --room 7 --requests " + reqFile + " --repeat " +
                            std::to_string(repeat) + " > " + outFile;
    note("wasm: %s\n", cmd.c_str());
    const int rc = std::system(cmd.c_str());
    std::ifstream in(outFile);
    std::stringstream ss;
    ss << in.rdbuf();
    std::remove(reqFile.c_str());
    std::remove(outFile.c_str());
    if (rc != 0) throw Error("bench: the WebAssembly run failed (" + cmd + ")");
    json w = json::parse(ss.str(), nullptr, false);
    if (w.is_discarded()) throw Error("bench: wasm/bench.mjs printed no JSON");
    out["wasm"] = w;
    for (const auto& r : w["runs"]) {
      note("wasm   %-4s          %4d frames  synthesize %.3f s (cvae %.3f, route+pose %.3f, optimize %.3f)\n",
           std::string(r["request"]).c_str(), int(r["frames"]), double(r["synthesize_s"]), double(r["cvae_s"]),
           double(r["route_pose_s"]), double(r["optimize_s"]));
      if (r["request"] == "6s") out["synth_6s_wasm_s"] = r["synthesize_s"];
    }
    if (!out["synth_6s_wasm_s"].is_null() && native1.count("6s"))
      out["wasm_over_native_6s"] = r4(double(out["synth_6s_wasm_s"]) / native1["6s"]);
  } else {
    note("wasm: skipped (%s)\n", a.has("no-wasm") ? "--no-wasm" : "wasm/dist/longmotion.wasm or wasm/bench.mjs missing");
  }

  const std::string text = out.dump(2) + "\n";
  if (a.has("out")) writeFileAtomic(a.get("out"), text);
  if (quiet) {
    std::fputs(text.c_str(), stdout);
  } else {
    std::printf("synth_6s_native_s   %s\nsynth_6s_wasm_s     %s\nscene_prep_drake_s  %s\nscaling_60s_over_6s %s\n",
                out["synth_6s_native_s"].dump().c_str(), out["synth_6s_wasm_s"].dump().c_str(),
                out["scene_prep_drake_s"].dump().c_str(), out["scaling_60s_over_6s"].dump().c_str());
  }
  return 0;
}

}  // namespace lm::cli
