// LongTermSynthesizer end to end with the committed weights (models/): a sit request in a
// generated room (frame count, anchored sub-goals, goal reached, sitting at the end, the
// optimizer lowering collision and foot energies), determinism per seed, clear errors for
// unreachable goals, lying, a missing seat and bad requests; and the CLI's synthesize command.
#define BOOST_TEST_MODULE synthesizer
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <filesystem>

#include "cli_run.h"
#include "longmotion/mannequin.h"
#include "longmotion/room_generator.h"
#include "longmotion/synthesizer.h"

using namespace lm;

namespace {
const BodyModel& body() {
  static const BodyModel m = buildMannequin();
  return m;
}
const SynthesisModels& models() {
  static const SynthesisModels m = SynthesisModels::load(std::string(LM_SOURCE_DIR) + "/models");
  return m;
}
struct Room {
  GeneratedRoom room;
  PreparedScene ps;
};
const Room& room7() {
  static const Room r = [] {
    RoomOptions o;
    o.seed = 7;
    Room x;
    x.room = generateRoom(o);
    x.ps = prepareScene(x.room.scene);
    return x;
  }();
  return r;
}
const Affordance* anySeat(const Scene& s) {
  for (const auto& o : s.objects)
    for (const auto& a : o.affordances)
      if (a.kind == Affordance::Kind::Seat) return &a;
  return nullptr;
}
}  // namespace

BOOST_AUTO_TEST_CASE(sit_request_end_to_end) {
  const Room& r = room7();
  const Affordance* seat = anySeat(r.room.scene);
  BOOST_REQUIRE(seat);
  SynthesisRequest rq;
  rq.start = Eigen::Vector2f(r.room.targets[0].x(), r.room.targets[0].z());
  rq.end = Eigen::Vector2f(seat->center.x(), seat->center.z());
  rq.action = EndAction::Sit;
  rq.seed = 3;
  rq.locomotion = Locomotion::Networks;  // the paper's stages: 2-s segments between sub-goal bodies
  std::vector<std::string> stages;
  const SynthesisResult res = synthesize(models(), r.ps, body(), rq, [&](const std::string& s, double f) {
    BOOST_TEST(f >= 0.0);
    BOOST_TEST(f <= 1.0);
    if (stages.empty() || stages.back() != s) stages.push_back(s);
  });
  const int S = int(res.subgoalFrames.size()) - 1;
  BOOST_TEST(S >= 2);
  BOOST_TEST(res.motion.numFrames() == 61 * S + 1);
  BOOST_TEST(stages.back() == "done");
  // sub-goal bodies are anchored: the motion passes exactly through them
  for (size_t i = 0; i < res.subgoalFrames.size(); ++i)
    BOOST_TEST((res.motion.frames[size_t(res.subgoalFrames[i])].t - res.subgoalBodies[i].t).norm() < 1e-6f);
  const SynthesisScores sc = scoreSynthesis(body(), r.ps, rq, res);
  BOOST_TEST_MESSAGE("sit: non-collision " << sc.nonCollision << " goal " << sc.goalErrM << " sit " << sc.sitSuccess
                                           << " skate " << sc.footSkateMps << " col " << res.before.collision << " -> "
                                           << res.after.collision << " foot " << res.before.foot << " -> " << res.after.foot);
  BOOST_TEST(sc.goalErrM < 0.10);
  BOOST_TEST(sc.nonCollision > 0.97);
  BOOST_TEST(res.after.collision <= res.before.collision);
  BOOST_TEST(res.after.foot <= res.before.foot);
  BOOST_REQUIRE(res.sit.has_value());
  BOOST_TEST(sc.sitSuccess);
}

BOOST_AUTO_TEST_CASE(deterministic_per_seed) {
  const Room& r = room7();
  SynthesisRequest rq;
  rq.start = Eigen::Vector2f(r.room.targets[0].x(), r.room.targets[0].z());
  rq.end = Eigen::Vector2f(r.room.targets.back().x(), r.room.targets.back().z());
  rq.optimizer.stages = {{5, 0.02f, 2.f, 2.f, 0.5f, 0.f}};  // short: determinism, not quality
  rq.seed = 11;
  const SynthesisResult a = synthesize(models(), r.ps, body(), rq), b = synthesize(models(), r.ps, body(), rq);
  BOOST_REQUIRE(a.motion.numFrames() == b.motion.numFrames());
  for (int f = 0; f < a.motion.numFrames(); ++f) {
    BOOST_TEST((a.motion.frames[size_t(f)].t - b.motion.frames[size_t(f)].t).cwiseAbs().maxCoeff() == 0.f);
    BOOST_TEST((a.motion.frames[size_t(f)].pose - b.motion.frames[size_t(f)].pose).cwiseAbs().maxCoeff() == 0.f);
  }
  rq.seed = 12;
  const SynthesisResult c = synthesize(models(), r.ps, body(), rq);
  double diff = 0;
  for (int f = 0; f < std::min(a.motion.numFrames(), c.motion.numFrames()); ++f)
    diff += (a.motion.frames[size_t(f)].pose - c.motion.frames[size_t(f)].pose).norm();
  BOOST_TEST(diff > 0.0);
}

BOOST_AUTO_TEST_CASE(clear_errors) {
  const Room& r = room7();
  auto expectError = [&](SynthesisRequest rq, const std::string& needle) {
    try {
      synthesize(models(), r.ps, body(), rq);
      BOOST_ERROR("no error for " << needle);
    } catch (const Error& e) {
      BOOST_TEST_MESSAGE(e.what());
      BOOST_TEST(std::string(e.what()).find(needle) != std::string::npos, e.what());
    }
  };
  SynthesisRequest base;
  base.start = Eigen::Vector2f(r.room.targets[0].x(), r.room.targets[0].z());
  base.end = base.start;
  SynthesisRequest q = base;
  q.end = Eigen::Vector2f(-5.f, -5.f);  // outside the room
  expectError(q, "walkable");
  q = base;
  q.action = EndAction::Lie;
  expectError(q, "lying");
  q = base;
  q.end = Eigen::Vector2f(r.room.width / 2, -0.05f);
  q.action = EndAction::Sit;
  q.end = Eigen::Vector2f(1e3f, 1e3f);
  expectError(q, "no seat");
  q = base;
  q.start.x() = std::nanf("");
  expectError(q, "request: start");
  q = base;
  q.beta[0] = 9;
  expectError(q, "beta");
}

BOOST_AUTO_TEST_CASE(cli_synthesize_json_and_errors) {
  namespace fs = std::filesystem;
  const std::string dir = std::string(LM_BINARY_DIR) + "/synth_cli";
  fs::create_directories(dir);
  const Room& r = room7();
  char args[4096];
  std::snprintf(args, sizeof args, "synthesize --models '" LM_SOURCE_DIR "/models' --room 7 --start %.3f,%.3f --end %.3f,%.3f --json --out '%s/m.glb' --motion-json '%s/m.json' --npz '%s/m.npz' --bvh '%s/m.bvh' --png '%s/m.png'",
                r.room.targets[0].x(), r.room.targets[0].z(), r.room.targets.back().x(), r.room.targets.back().z(), dir.c_str(), dir.c_str(),
                dir.c_str(), dir.c_str(), dir.c_str());
  clirun::Result res = clirun::run(args, "synth_cli");
  BOOST_TEST_REQUIRE(res.code == 0, res.err);
  for (const char* k : {"\"frames\"", "\"non_collision\"", "\"foot_skate_mps\"", "\"goal_err_m\"", "\"timings_s\""})
    BOOST_TEST(res.out.find(k) != std::string::npos, k);
  for (const char* f : {"m.glb", "m.json", "m.npz", "m.bvh", "m.png"}) BOOST_TEST(fs::file_size(dir + "/" + f) > 100u, f);
  // bad inputs: one line, exit 2, nothing written
  for (const char* bad : {"synthesize --room 7 --start 1,1", "synthesize --room 7 --start nan,1 --end 1,1",
                          "synthesize --room 7 --start 1,1 --end 1,1 --action fly", "synthesize --scene /nonexistent.glb --start 1,1 --end 2,2",
                          "synthesize --room 7 --start -9,-9 --end 1,1"}) {
    clirun::Result b = clirun::run(std::string(bad) + " --models '" LM_SOURCE_DIR "/models' --out '" + dir + "/bad.glb'", "synth_cli_bad");
    BOOST_TEST(b.code == 2, bad);
    BOOST_TEST(b.err.find("longmotion: error:") == 0, b.err);
    BOOST_TEST(std::count(b.err.begin(), b.err.end(), '\n') == 1, b.err);
    BOOST_TEST(!fs::exists(dir + "/bad.glb"));
  }
}

BOOST_AUTO_TEST_CASE(cli_finds_its_weights_from_any_directory) {
  namespace fs = std::filesystem;
  const std::string dir = std::string(LM_BINARY_DIR) + "/synth_cwd";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const Room& r = room7();
  char args[1024];
  std::snprintf(args, sizeof args, "synthesize --room 7 --start %.3f,%.3f --end %.3f,%.3f --no-optimize --candidates 1 --json --out m.glb",
                r.room.targets[0].x(), r.room.targets[0].z(), r.room.targets[1].x(), r.room.targets[1].z());
  // no --models, no $LONGMOTION_MODELS, a working directory without models/: the build tree's
  // CLI falls back to the source tree's committed weights
  const int rc = std::system(("cd '" + dir + "' && env -u LONGMOTION_MODELS '" + clirun::cli() + "' " + args +
                              " > out.txt 2> err.txt < /dev/null").c_str());
  BOOST_TEST(WIFEXITED(rc));
  BOOST_TEST(WEXITSTATUS(rc) == 0, clirun::slurp(dir + "/err.txt"));
  BOOST_TEST(clirun::slurp(dir + "/out.txt").find("\"frames\"") != std::string::npos);
  BOOST_TEST(fs::file_size(dir + "/m.glb") > 100u);
  // an explicit $LONGMOTION_MODELS is used as given: its missing file is named
  const int rc2 = std::system(("cd '" + dir + "' && LONGMOTION_MODELS=/nonexistent/w '" + clirun::cli() + "' " + args +
                               " > out2.txt 2> err2.txt < /dev/null").c_str());
  BOOST_TEST(WEXITSTATUS(rc2) == 2);
  BOOST_TEST(clirun::slurp(dir + "/err2.txt").find("/nonexistent/w/") != std::string::npos, clirun::slurp(dir + "/err2.txt"));
}

BOOST_AUTO_TEST_CASE(points_just_off_the_walkable_area_snap_onto_it) {
  const Room& r = room7();
  const WalkableMap& w = r.ps.walk;
  const Eigen::Vector2f a(r.room.targets[0].x(), r.room.targets[0].z());
  BOOST_REQUIRE(w.walkableAt(a.x(), a.y()));
  // off-area points at a given distance: from the walkable start, step toward −x (the wall near
  // the door) until the map ends, then on beyond the boundary
  Eigen::Vector2f edge = a;
  while (w.walkableAt(edge.x() - 0.01f, edge.y())) edge.x() -= 0.01f;
  auto offBy = [&](float d) {
    // the point whose nearest walkable cell centre is about d away
    Eigen::Vector2f p = edge;
    float qx = 0, qz = 0;
    for (int i = 0; i < 400; ++i) {
      p.x() -= 0.005f;
      w.nearestWalkable(p.x(), p.y(), qx, qz);
      if ((Eigen::Vector2f(qx, qz) - p).norm() >= d) break;
    }
    return p;
  };
  const Eigen::Vector2f end(r.room.targets[1].x(), r.room.targets[1].z());
  for (float d : {0.1f, 0.25f}) {
    SynthesisRequest rq;
    rq.start = offBy(d);
    rq.end = end;
    rq.optimize = false;
    rq.candidates = 1;
    BOOST_REQUIRE(!w.walkableAt(rq.start.x(), rq.start.y()));
    const SynthesisResult res = synthesize(models(), r.ps, body(), rq);
    BOOST_REQUIRE_EQUAL(res.snapped.size(), 1u);
    BOOST_TEST(res.snapped[0].point == "start");
    BOOST_TEST(res.snapped[0].movedM >= d - 0.01f);
    BOOST_TEST(res.snapped[0].movedM <= d + 0.01f);
    BOOST_TEST(w.walkableAt(res.snapped[0].to.x(), res.snapped[0].to.y()));
    const std::string j = synthesisSummaryJson("room 7", rq, res, scoreSynthesis(body(), r.ps, rq, res));
    BOOST_TEST(j.find("\"snapped\":[{\"from\"") != std::string::npos, j);
    // strict: today's refusal, naming the nearest walkable point
    rq.snap = 0.f;
    try {
      synthesize(models(), r.ps, body(), rq);
      BOOST_ERROR("snap 0 accepted a point " << d << " m off the walkable area");
    } catch (const Error& e) {
      BOOST_TEST(std::string(e.what()).find("is not walkable") != std::string::npos, e.what());
    }
  }
  // 0.5 m off: beyond the default tolerance, refused with the planner's message
  SynthesisRequest far;
  far.start = offBy(0.5f);
  far.end = end;
  far.optimize = false;
  try {
    synthesize(models(), r.ps, body(), far);
    BOOST_ERROR("a start 0.5 m off the walkable area was accepted");
  } catch (const Error& e) {
    BOOST_TEST(std::string(e.what()).find("request: start") == 0, e.what());
    BOOST_TEST(std::string(e.what()).find("nearest walkable point") != std::string::npos, e.what());
  }
  SynthesisRequest bad;
  bad.snap = 3.f;
  BOOST_CHECK_THROW(validateRequest(bad), Error);
}
