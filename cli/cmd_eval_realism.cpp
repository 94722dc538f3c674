// `longmotion eval realism`: the realism ruler (gait_metrics.h) on captured walks, jumps, sits …
// and on every method's long-term runs, in one table (docs/eval.md, "Realism"). The work is in
// core (eval_realism.h); this file parses options, prints and writes the outputs.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/eval_realism.h"
#include "longmotion/bvh.h"
#include "longmotion/filmstrip.h"
#include "longmotion/mannequin.h"
#include "longmotion/png_write.h"
#include "longmotion/mocap_corpus.h"
#include "longmotion/realism_encoder.h"
#include "longmotion/training_data.h"

namespace lm::cli {

namespace {

FilmstripOptions stripOptions(float floorY) {
  FilmstripOptions fo;
  fo.panels = 8, fo.panelWidth = 200, fo.panelHeight = 250, fo.floorY = floorY;
  return fo;
}

// Filmstrips of a captured test walk and a captured test sit (on the floor only).
std::string capturedFilmstrips(const std::string& mocap, const BodyModel& body) {
  std::string html;
  for (const MocapClipInfo& c : listMocap(mocap)) {
    if (c.file != "daz_friendly/07_01.bvh" && c.file != "mb_friendly/14_31.bvh") continue;
    const Motion m = retargetBvh(loadBvh(c.path), body, RetargetOptions{}, nullptr, c.file);
    html += figureHtml("motion capture, " + c.category + " (test): " + c.file + ", " + std::to_string(m.numFrames()) + " frames",
                       renderFilmstrip(body, m, nullptr, stripOptions(0.f)));
  }
  return html;
}

// Filmstrips of the first 4-s walk case and the first sit case: ours w/ opt (and w/o opt and
// without the foot lock) and the HSNMS-like retrieval w/ opt, in their scene.
std::string exampleFilmstrips(const SynthesisModels& sm, const std::vector<EvalMethod>& methods, const std::vector<EvalScene>& scenes,
                              const std::vector<EvalCase>& cases, const BodyModel& body, bool withOpt) {
  std::string html;
  for (const char* kind : {"walk", "sit"}) {
    const EvalCase* c = nullptr;
    for (const EvalCase& e : cases)
      if (std::string(evalCaseKind(e)) == kind && (!c || (e.segments == 2 && c->segments != 2))) c = &e;
    if (!c) continue;
    const EvalScene& sc = scenes[size_t(c->scene)];
    for (const EvalMethod& m : methods) {
      if (m.key != "ours" && m.key != "ours_mm" && m.key != "hsnms") continue;
      for (const RealismSetting& st : realismSettings(withOpt)) {
        if (m.key == "hsnms" && st.key != "opt") continue;
        SynthesisRequest rq;
        rq.start = c->start, rq.end = c->end, rq.action = c->action, rq.seed = c->seed;
        rq.optimize = st.optimize, rq.footLock = st.footLock;
        rq.locomotion = m.locomotion;
        try {
          const SynthesisResult res = synthesizeWith(sm, sc.ps, body, rq, m.seg);
          html += figureHtml(c->label + " — " + m.name + " " + st.label,
                             renderFilmstrip(body, res.motion, &sc.ps.scene, stripOptions(sc.ps.sdf.floorY())));
        } catch (const Error& e) {
          html += "<p>" + htmlEscape(c->label + " — " + m.name + " " + st.label + ": " + e.what()) + "</p>\n";
        }
      }
    }
  }
  return html;
}

}  // namespace

int evalRealism(const std::vector<std::string>& argv) {
  namespace fs = std::filesystem;
  using Clock = std::chrono::steady_clock;
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion eval realism [--limit N] [--methods K,..] [--lengths 2,4,6] [--threads T] [--models DIR]\n"
        "                               [--data FILE] [--mocap DIR] [--scenes DIR] [--rooms N] [--room-seed S]\n"
        "                               [--walk-cases N] [--no-opt] [--no-synthesis] [--no-film] [--fid-stride S] [--fid-clips N]\n"
        "                               [--out DIR] [--json]\n"
        "  The realism ruler (docs/metrics.md: toe skating, contact fraction, swing clearance, step length,\n"
        "  cadence, speed, knee flexion range, pelvis height range, jerk) on the motion capture of DIR/mocap/cmu\n"
        "  (default $LONGMOTION_DATA or ../shared/data): the test split per category and the train split's\n"
        "  walks, cut into pieces of the --lengths; and on the long-term runs of `longmotion eval` (same cases,\n"
        "  scenes and methods; w/o the optimizer, with it but no foot lock, with both as synthesize does).\n"
        "  Each row's skating and swing clearance as a ratio to the test walks and its contact fraction as\n"
        "  a difference in points. Writes OUT/realism.md,\n"
        "  OUT/realism.csv, OUT/realism.json (default OUT out/eval_realism). --data: the dataset whose\n"
        "  training segments are the HSNMS-like memory bank (default out/dataset.safetensors; only read when\n"
        "  hsnms runs). --limit N: the first N cases of each kind and length (the captured rows always use\n"
        "  every clip). --no-synthesis: the captured rows only. Also writes OUT/realism.html with filmstrips of\n"
        "  captured and synthesized examples (--no-film: without them). The learned realism distance uses 2-s\n"
        "  windows every S frames (--fid-stride, default 5) and, with --fid-clips N, only the first N clips of\n"
        "  each split for its references (quick checks).\n");
    return 0;
  }
  const auto T0 = Clock::now();
  auto since = [&] { return std::chrono::duration<double>(Clock::now() - T0).count(); };
  Args a(argv, {"json", "no-opt", "no-synthesis", "no-film"},
         {"limit", "methods", "lengths", "threads", "models", "data", "mocap", "scenes", "rooms", "room-seed", "walk-cases", "out",
          "fid-stride", "fid-clips"},
         "eval realism");
  if (!a.positional().empty()) throw Error("eval realism: unexpected argument '" + a.positional()[0] + "'");
  const std::string data = a.get("data", "out/dataset.safetensors");
  const std::string mocap = a.get("mocap", defaultDataPath());
  const std::string models = modelsDir(a);
  const std::string scenesDir = a.get("scenes", "none");
  const std::string out = a.get("out", "out/eval_realism");
  const int limit = a.integer("limit", 0, 0, 1 << 30);
  const int rooms = a.integer("rooms", 2, 0, 100);
  const int roomSeed = a.integer("room-seed", 1001, 0, 1 << 30);
  int walkCases = a.integer("walk-cases", 3, 1, 1000);
  const int threads = a.integer("threads", 2, 1, 64);
  const bool withOpt = !a.has("no-opt"), withSynthesis = !a.has("no-synthesis");
  std::vector<int> segments;
  std::vector<double> lengthsSec;
  for (float v : a.has("lengths") ? a.floats("lengths", 3) : std::vector<float>{2, 4, 6}) {
    if (v != 2 && v != 4 && v != 6) throw Error("--lengths: expected seconds among 2, 4, 6, got " + std::to_string(v));
    segments.push_back(int(v) / 2);
    lengthsSec.push_back(v);
  }
  const std::vector<std::string> methodKeys = a.has("methods") ? parseEvalMethodKeys(a.get("methods")) : std::vector<std::string>{};
  if (limit > 0) walkCases = std::min(walkCases, limit);
  const bool needBank = withSynthesis && (methodKeys.empty() || std::find(methodKeys.begin(), methodKeys.end(), "hsnms") != methodKeys.end());
  if (needBank && !fs::exists(data))
    throw Error("eval realism: --data " + data + ": no such file (the hsnms memory bank; build it with `longmotion dataset build`)");
  if (withSynthesis && scenesDir == "none" && rooms == 0) throw Error("eval realism: no scenes (give --scenes DIR or --rooms N > 0)");
  auto log = [&](const std::string& line) { std::fprintf(stderr, "eval realism [%6.1f s] %s\n", since(), line.c_str()); };

  const BodyModel body = buildMannequin();
  std::vector<RealismRow> rows = capturedRealismRows(mocap, body, lengthsSec, 0, log);  // every clip: a few seconds
  const bool films = !a.has("no-film");
  std::string figures = films ? capturedFilmstrips(mocap, body) : "";
  nlohmann::json info = {{"mocap", mocap}, {"lengths_s", lengthsSec}, {"limit", limit}};
  if (withSynthesis) {
    const EvalModels em = EvalModels::load(models);
    for (auto& m : em.missing) log("weights " + m + " not in " + models + ": its rows are left out");
    MotionBank bank;
    if (needBank) {
      bank = MotionBank::fromTrainingData(loadTrainingData(data), Split::Train);
      log("memory bank of " + std::to_string(bank.size()) + " training segments from " + data);
    }
    const std::vector<EvalMethod> methods = evalMethods(em, bank, methodKeys);
    const std::vector<EvalScene> scenes = loadEvalScenes(scenesDir, rooms, roomSeed, [&](const std::string& name, double sec) {
      log("scene " + name + " prepared (" + std::to_string(sec).substr(0, 4) + " s)");
    });
    const std::vector<EvalCase> cases = selectEvalCases(makeEvalCases(scenes, walkCases, 1), segments, limit);
    if (cases.empty()) throw Error("eval realism: no start/end pairs could be planned in the scenes");
    log(std::to_string(cases.size()) + " long-term cases, " + std::to_string(methods.size()) + " methods, " +
        (withOpt ? "w/o opt, w/ opt without and with the foot lock" : "w/o opt") + ", " + std::to_string(threads) + " threads");
    std::vector<RealismRow> syn = synthesizedRealismRows(em.sm, methods, scenes, cases, body, realismSettings(withOpt), threads, log);
    if (films) figures += exampleFilmstrips(em.sm, methods, scenes, cases, body, withOpt);
    rows.insert(rows.end(), std::make_move_iterator(syn.begin()), std::make_move_iterator(syn.end()));
    info["models"] = models;
    info["dataset"] = needBank ? data : "";
    info["missing_weights"] = em.missing;
    info["cases"] = nlohmann::json::array();
    for (const EvalCase& c : cases)
      info["cases"].push_back({{"label", c.label}, {"scene", scenes[size_t(c.scene)].name}, {"action", evalCaseKind(c)},
                               {"seconds", 2 * c.segments}, {"seed", c.seed}});
  }
  RealismTable t = makeRealismTable(std::move(rows));
  // The learned realism distance: every row's windows against the captured test clips' windows,
  // read against the captured train-vs-test distance (the floor).
  const std::string encoderFile = models + "/realism_encoder.safetensors";
  if (fs::exists(encoderFile)) {
    RealismEncoder enc;
    enc.load(encoderFile);
    std::map<std::string, std::string> category;
    for (const MocapClipInfo& c : listMocap(mocap)) category[c.file] = c.category;
    std::map<std::string, std::vector<std::vector<Points>>> train, test;
    const int fidStride = a.integer("fid-stride", kRealismDefaultStride, 1, 600), fidClips = a.integer("fid-clips", 0, 0, 100000);
    for (auto& c : capturedJoints(mocap, Split::Train, body, false, fidClips)) train[category[c.file]].push_back(std::move(c.joints));
    for (auto& c : capturedJoints(mocap, Split::Test, body, false, fidClips)) test[category[c.file]].push_back(std::move(c.joints));
    std::map<std::string, RealismFidReference> refs;
    for (const auto& [cat, clips] : test) {
      RealismFidReference r;
      r.test = realismFeatures(enc, clips, 30.f, 0.f, fidStride);
      const auto tr = train.find(cat);
      if (tr != train.end() && r.test.rows() >= 2) {
        const Eigen::MatrixXd f = realismFeatures(enc, tr->second, 30.f, 0.f, fidStride);
        r.trainWindows = int(f.rows());
        if (f.rows() >= 2) r.floor = frechetDistance(f, r.test);
      }
      info["realism_fid_floor"][cat] = r.floor;
      log("realism FID reference " + cat + ": " + std::to_string(r.test.rows()) + " test windows, floor (train vs test, " +
          std::to_string(r.trainWindows) + " train windows) " + std::to_string(r.floor));
      refs[cat] = std::move(r);
    }
    addRealismFid(t, enc, refs, fidStride);
  } else {
    log("no " + encoderFile + ": the realism FID column is left out");
  }
  const double elapsed = since();
  char head[256];
  std::snprintf(head, sizeof head, "%zu rows; elapsed %.1f s. Definitions: docs/metrics.md (\"Realism ruler\"), docs/eval.md (\"Realism\").",
                t.rows.size(), elapsed);
  const std::string md = "# longmotion realism ruler\n\n" + std::string(head) +
                         "\n\nCaptured rows: pieces of " + [&] {
                           std::string s;
                           for (double L : lengthsSec) s += (s.empty() ? "" : ", ") + std::to_string(int(L));
                           return s;
                         }() + " s of the retargeted clips; synthesized rows: whole long-term runs. Ratios against "
                         "\"motion capture, walks (test)\"; – = undefined (no swing, < 2 steps, …).\n\n" + t.markdown();
  fs::create_directories(out);
  writeFileAtomic(out + "/realism.md", md);
  writeFileAtomic(out + "/realism.csv", t.csv());
  writeFileAtomic(out + "/realism.html", "<!doctype html><meta charset='utf-8'><title>longmotion realism ruler</title>\n"
                                         "<style>body{font-family:sans-serif;margin:1em}img{max-width:100%}pre{font-size:11px}</style>\n"
                                         "<h1>longmotion realism ruler</h1>\n<p>" + htmlEscape(head) + "</p>\n<h2>Filmstrips</h2>\n" +
                                         figures + "<h2>Table</h2>\n<pre>" + htmlEscape(t.markdown()) + "</pre>\n");
  nlohmann::json J = nlohmann::json::parse(t.json());
  J["info"] = info;
  J["elapsed_s"] = elapsed;
  writeFileAtomic(out + "/realism.json", J.dump(1));
  log("wrote " + out + "/realism.md, realism.csv, realism.json, realism.html");
  if (a.has("json")) std::printf("%s\n", J.dump().c_str());
  else std::printf("%s", md.c_str());
  return 0;
}

}  // namespace lm::cli
