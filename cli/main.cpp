// longmotion — command-line entry point. Each subcommand is one function in its own cli/cmd_*.cpp;
// this file only dispatches and turns lm::Error into one line and exit code 2.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "cli.h"
#include "longmotion/trace.h"

namespace lm::cli {
// inspect subjects
int inspectBody(const std::vector<std::string>& args);
int inspectBvh(const std::vector<std::string>& args);
int inspectScene(const std::vector<std::string>& args);
// bench subjects
int benchBody(const std::vector<std::string>& args);
int benchScene(const std::vector<std::string>& args);
int benchNn(const std::vector<std::string>& args);
int benchSynth(const std::vector<std::string>& args);
// train subjects
int trainPosePrior(const std::vector<std::string>& args);
int trainNets(const std::string& kind, const std::vector<std::string>& args);
int trainPack(const std::vector<std::string>& args);
int trainRealismEncoder(const std::vector<std::string>& args);
int trainMotionDb(const std::vector<std::string>& args);
// eval subjects
int evalRecon(const std::vector<std::string>& args);
int evalAll(const std::vector<std::string>& args);
int evalFid(const std::vector<std::string>& args);
int evalRealism(const std::vector<std::string>& args);
int evalScripts(const std::vector<std::string>& args);
// dataset subjects
int datasetBuild(const std::vector<std::string>& args);
// top-level commands
int demo(const std::vector<std::string>& args);
int synthesizeCmd(const std::vector<std::string>& args);
int inspectPoses(const std::vector<std::string>& args);
int batchCmd(const std::vector<std::string>& args);
int batchMergeCmd(const std::vector<std::string>& args);
int batchPlanCmd(const std::vector<std::string>& args);
}  // namespace lm::cli

namespace {

struct Entry {
  const char* name;
  lm::cli::Command fn;
  const char* help;
};

// Subjects of `longmotion inspect` and `longmotion bench`; later issues add rows here.
const std::vector<Entry>& inspectTable() {
  static const std::vector<Entry> t = {
      {"body", lm::cli::inspectBody, "the body model: sizes, stature, closedness, contacts; --out GLB"},
      {"bvh", lm::cli::inspectBvh, "a BVH clip retargeted onto the default body: fidelity metrics; --out GLB, --film PNG"},
      {"poses", lm::cli::inspectPoses, "the default body in rest and sample poses + a short animation; --out GLB"},
      {"scene", lm::cli::inspectScene, "a scene file or --room SEED: bounds, SDF, walkable area, seats, beds; --png, --out"},
  };
  return t;
}
const std::vector<Entry>& benchTable() {
  static const std::vector<Entry> t = {
      {"body", lm::cli::benchBody, "skinning forward and forward+backward, sparse vs dense weights"},
      {"scene", lm::cli::benchScene, "SDF + contact KD-tree build for the Drake living room; lookups per second"},
      {"nn", lm::cli::benchNn, "nn runtime: MLP and PointNet forward+backward GFLOP/s vs plain Eigen matmul"},
      {"synth", lm::cli::benchSynth, "the whole synthesis stage by stage, 2-60 s motions, native and wasm (also: bench --json)"},
  };
  return t;
}

int dispatch(const char* group, const std::vector<Entry>& table, const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::printf("usage: longmotion %s SUBJECT [options]   (SUBJECT --help for its options)\n\nsubjects:\n", group);
    for (auto& e : table) std::printf("  %-10s %s\n", e.name, e.help);
    return args.empty() ? 2 : 0;
  }
  for (auto& e : table)
    if (args[0] == e.name) return e.fn(std::vector<std::string>(args.begin() + 1, args.end()));
  throw lm::Error(std::string(group) + ": unknown subject '" + args[0] + "' (see longmotion " + group + " --help)");
}

const std::vector<Entry>& trainTable() {
  static const std::vector<Entry> t = {
      {"pose-prior", lm::cli::trainPosePrior, "the 32-d pose VAE on the retargeted CMU training subjects"},
      {"route", [](const std::vector<std::string>& a) { return lm::cli::trainNets("route", a); }, "RouteNet: root path between two bodies"},
      {"pose", [](const std::vector<std::string>& a) { return lm::cli::trainNets("pose", a); }, "PoseNet: body pose along a frozen RouteNet's path"},
      {"cvae", [](const std::vector<std::string>& a) { return lm::cli::trainNets("cvae", a); }, "SubgoalCVAE: bodies at sub-goals from the scene around them"},
      {"basenet", [](const std::vector<std::string>& a) { return lm::cli::trainNets("base", a); }, "BaseNet: route and pose in one network"},
      {"all", [](const std::vector<std::string>& a) { return lm::cli::trainNets("all", a); }, "every learned stage, both variants, ablations; test evaluation"},
      {"realism-encoder", lm::cli::trainRealismEncoder, "the realism encoder (2-s joint windows -> 64-d feature for eval fid)"},
      {"motion-db", lm::cli::trainMotionDb, "the motion-matching database of captured walking (walks, turns, mirror images)"},
      {"pack", lm::cli::trainPack, "pack network files of one kind and config into one ensemble file (Q8)"},
  };
  return t;
}

const std::vector<Entry>& datasetTable() {
  static const std::vector<Entry> t = {
      {"build", lm::cli::datasetBuild, "segments, sub-goal samples and fitted scene pairings from the mocap folder"},
  };
  return t;
}

const std::vector<Entry>& evalTable() {
  static const std::vector<Entry> t = {
      {"recon", lm::cli::evalRecon, "reconstruction of held-out segments and sub-goal samples for every trained network"},
      {"fid", lm::cli::evalFid, "realism FID reference numbers on captured motion: train vs test floor, halves, corrupted copies"},
      {"all", lm::cli::evalAll, "the paper's tables: every baseline, long-term runs in held-out rooms, report (also: eval --options)"},
      {"realism", lm::cli::evalRealism, "the realism ruler (gait metrics) on motion capture and on every method's long-term runs"},
      {"scripts", lm::cli::evalScripts, "scripts (sit, stand up, walk, sit) in the evaluation's scenes: per-step success, no teleport"},
  };
  return t;
}

int inspect(const std::vector<std::string>& a) { return dispatch("inspect", inspectTable(), a); }
int train(const std::vector<std::string>& a) { return dispatch("train", trainTable(), a); }
int bench(const std::vector<std::string>& a) {
  if (a.empty() || (a[0].rfind("--", 0) == 0 && a[0] != "--help" && a[0] != "-h")) return lm::cli::benchSynth(a);  // no subject: the synthesis bench
  return dispatch("bench", benchTable(), a);
}
int dataset(const std::vector<std::string>& a) { return dispatch("dataset", datasetTable(), a); }
int eval(const std::vector<std::string>& a) {
  if (a.empty() || (a[0].rfind("--", 0) == 0 && a[0] != "--help")) return lm::cli::evalAll(a);  // no subject: everything
  return dispatch("eval", evalTable(), a);
}

const std::vector<Entry>& commands() {
  static const std::vector<Entry> t = {
      {"demo", lm::cli::demo, "the main job: a person walks across a generated room and sits on the sofa -> out/demo.glb"},
      {"synthesize", lm::cli::synthesizeCmd, "long-term motion in a scene: start, end, via points, walk or sit -> GLB, JSON, npz, BVH, filmstrip PNG"},
      {"batch", lm::cli::batchCmd, "many requests from a JSONL job list, one shard of an array job -> DIR/<id>.*, DIR/index/"},
      {"batch-merge", lm::cli::batchMergeCmd, "merge the shard indexes of a batch -> DIR/index.jsonl, DIR/summary.json, summary.md"},
      {"batch-plan", lm::cli::batchPlanCmd, "a reproducible job list: seeded walks and sits in scene files and generated rooms"},
      {"inspect", inspect, "inspect an input (body, ...) and print a summary or --json"},
      {"train", train, "train a learned stage (pose-prior, ...): progress, CSV log, SVG curves, checkpoints"},
      {"bench", bench, "measure a stage (body, ...) and print --json timings"},
      {"dataset", dataset, "build training datasets (segments, sub-goals, fitted scenes) from motion capture"},
      {"eval", eval, "evaluate trained stages on held-out subjects (recon) and print tables"},
  };
  return t;
}

void usage() {
  std::printf(
      "longmotion %s — long-term 3D human motion in 3D scenes (Wang et al., CVPR 2021)\n\n"
      "usage: longmotion COMMAND [options]   (COMMAND --help for its options)\n\ncommands:\n",
      LONGMOTION_VERSION);
  for (auto& e : commands()) std::printf("  %-12s %s\n", e.name, e.help);
}

}  // namespace

int main(int argc, char** argv) {
#if defined(__x86_64__) && defined(__AVX2__)
  // built with LONGMOTION_X86_64_V3 (CMakeLists.txt): say so instead of dying of SIGILL later
  if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) {
    std::fprintf(stderr, "longmotion: error: this build needs AVX2 and FMA (x86-64-v3); rebuild with -DLONGMOTION_X86_64_V3=OFF\n");
    return 2;
  }
#endif
  std::vector<std::string> args(argv + 1, argv + argc);
  if (const char* tr = std::getenv("LONGMOTION_TRACE"); tr && *tr && std::string(tr) != "0") lm::setTraceEnabled(true);
  if (args.empty()) { usage(); return 2; }
  if (args[0] == "--help" || args[0] == "-h" || args[0] == "help") { usage(); return 0; }
  if (args[0] == "--version") { std::printf("%s\n", LONGMOTION_VERSION); return 0; }
  try {
    for (auto& e : commands())
      if (args[0] == e.name) return e.fn(std::vector<std::string>(args.begin() + 1, args.end()));
    throw lm::Error("unknown command '" + args[0] + "' (see longmotion --help)");
  } catch (const lm::Error& e) {
    std::fprintf(stderr, "longmotion: error: %s\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "longmotion: error: out of memory\n");
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "longmotion: error: internal: %s\n", e.what());
    return 3;
  }
}
