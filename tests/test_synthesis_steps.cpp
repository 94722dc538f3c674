// Scripts (SynthesisRequest::steps): the step grammar of the CLI and page, the request JSON form,
// and a sit → walk → sit script in a generated room as one continuous motion.
#define BOOST_TEST_MODULE synthesis_steps
#include <boost/test/unit_test.hpp>
#include <cmath>

#include "committed_models.h"
#include "longmotion/eval_scripts.h"
#include "longmotion/metrics.h"
#include "longmotion/request_json.h"
#include "longmotion/room_generator.h"
#include "longmotion/synthesizer.h"

using namespace lm;
using testing_models::mannequin;

namespace {

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

const SynthesisModels& models() {
  static const SynthesisModels m = SynthesisModels::load(std::string(LM_SOURCE_DIR) + "/models");
  return m;
}

const PreparedScene& room7() {
  static const PreparedScene ps = [] {
    RoomOptions ro;
    ro.seed = 7;
    return prepareScene(generateRoom(ro).scene);
  }();
  return ps;
}

}  // namespace

BOOST_AUTO_TEST_CASE(step_grammar) {
  const std::vector<SynthesisStep> s = parseSteps(" sit@3.5,4.2:3; walk@2.8,1.2 ;lie@1.1,1.2:4;", "--steps");
  BOOST_REQUIRE(s.size() == 3u);
  BOOST_TEST((s[0].kind == EndAction::Sit && s[1].kind == EndAction::Walk && s[2].kind == EndAction::Lie));
  BOOST_TEST(s[0].at.x() == 3.5f);
  BOOST_TEST(s[0].at.y() == 4.2f);
  BOOST_TEST(s[0].seconds == 3.f);
  BOOST_TEST(s[2].seconds == 4.f);
  BOOST_TEST(parseSteps("sit@1,2", "x")[0].seconds == 3.f);  // the default hold

  auto err = [](const std::string& t) { return errorOf([&] { parseSteps(t, "--steps"); }); };
  BOOST_TEST(err("jump@1,2").find("--steps: step 1 'jump@1,2': unknown kind 'jump'") == 0u);
  BOOST_TEST(err("walk@1,2; sit@1").find("step 2") != std::string::npos);
  BOOST_TEST(err("sit@1,2:99").find("seconds must be a number within [0, 60]") != std::string::npos);
  BOOST_TEST(err("sit@1,2:-1").find("seconds") != std::string::npos);
  BOOST_TEST(err("walk@1,2:3").find("a walk takes no seconds") != std::string::npos);
  BOOST_TEST(err("sit@nan,1").find("finite") != std::string::npos);
  BOOST_TEST(err("sit 1,2").find("expected kind@x,z") != std::string::npos);
  BOOST_TEST(err(" ; ").find("no steps given") != std::string::npos);
  std::string many;
  for (int i = 0; i < 33; ++i) many += "walk@1,1;";
  BOOST_TEST(err(many).find("33 steps, at most 32") != std::string::npos);
}

BOOST_AUTO_TEST_CASE(steps_in_a_request_file) {
  const RequestFile rf = parseRequestJson(
      R"({"room": 7, "start": [3, 3.5], "steps": [{"action": "sit", "at": [1.35, 5.75], "seconds": 2}, {"action": "walk", "to": [2.8, 3]}]})",
      "req.json");
  BOOST_REQUIRE(rf.request.steps.size() == 2u);
  BOOST_TEST((rf.request.steps[0].kind == EndAction::Sit));
  BOOST_TEST(rf.request.steps[0].seconds == 2.f);
  BOOST_TEST(rf.request.steps[1].at.x() == 2.8f);
  BOOST_TEST(rf.hasEnd);  // a script needs no end
  auto err = [](const std::string& t) { return errorOf([&] { parseRequestJson(t, "req.json"); }); };
  BOOST_TEST(err(R"({"steps": []})").find("req.json: steps") == 0u);
  BOOST_TEST(err(R"({"steps": [{"action": "sit"}]})").find("needs \"at\"") != std::string::npos);
  BOOST_TEST(err(R"({"steps": [{"action": "fly", "at": [1, 2]}]})").find("fly") != std::string::npos);
  BOOST_TEST(err(R"({"steps": [{"action": "sit", "at": [1, 2], "seconds": 61}]})").find("steps[0].seconds") != std::string::npos);
  BOOST_TEST(err(R"({"steps": [{"action": "sit", "at": [1, 2], "speed": 1}]})").find("unknown key 'speed'") != std::string::npos);
}

BOOST_AUTO_TEST_CASE(sit_walk_sit_script_is_one_continuous_motion) {
  SynthesisRequest rq;
  rq.start = FloorXZ(3.0f, 3.5f);
  rq.steps = parseSteps("sit@1.35,5.75:2; walk@2.8,3.0; sit@1.46,1.23:1", "steps");
  const SynthesisResult res = synthesize(models(), room7(), mannequin(), rq);
  BOOST_REQUIRE(res.steps.size() == 3u);
  const SynthesisScores sc = scoreSynthesis(mannequin(), room7(), rq, res);
  BOOST_REQUIRE(sc.steps.size() == 3u);
  for (size_t i = 0; i < 3; ++i) {
    BOOST_TEST_MESSAGE("step " << i << ": frames " << res.steps[i].first << ".." << res.steps[i].last << " success "
                               << sc.steps[i].success << " goal " << sc.steps[i].goalErrM);
    BOOST_TEST(sc.steps[i].success);
  }
  // steps follow each other; the first sit stands up again (its seated frame is before its last)
  BOOST_TEST(res.steps[1].first == res.steps[0].last);
  BOOST_TEST(res.steps[2].first == res.steps[1].last);
  BOOST_TEST(res.steps[0].seatedFrame < res.steps[0].last);
  BOOST_TEST(res.steps[2].seatedFrame == res.motion.numFrames() - 1);  // the script ends seated
  BOOST_TEST(sc.sitSuccess);
  // the first seated hold is 2 s
  BOOST_TEST(res.steps[0].seatedFrame - res.steps[0].first > 60);
  BOOST_TEST(sc.nonCollision > 0.99);
  // no teleport: the pelvis never moves faster than captured walking and sitting do (≈ 2 m/s)
  const PosedMotion pm = poseMotion(mannequin(), res.motion, false);
  double fastest = 0;
  for (size_t f = 1; f < pm.joints.size(); ++f)
    fastest = std::max(fastest, double((pm.joints[f].row(0) - pm.joints[f - 1].row(0)).norm()) * 30.0);
  BOOST_TEST_MESSAGE("fastest pelvis speed " << fastest << " m/s");
  BOOST_TEST(fastest < 2.5);
  // deterministic
  const SynthesisResult again = synthesize(models(), room7(), mannequin(), rq);
  BOOST_REQUIRE(again.motion.numFrames() == res.motion.numFrames());
  for (int f = 0; f < res.motion.numFrames(); f += 37)
    BOOST_TEST((again.motion.frames[size_t(f)].pose.array() == res.motion.frames[size_t(f)].pose.array()).all());
}

BOOST_AUTO_TEST_CASE(script_errors) {
  SynthesisRequest rq;
  rq.start = FloorXZ(3.0f, 3.5f);
  rq.steps = parseSteps("walk@2.8,3.0; lie@1.46,1.23:3", "steps");
  BOOST_TEST(errorOf([&] { synthesize(models(), room7(), mannequin(), rq); }).find("request: step 2 (lie): lying is not supported") == 0u);
  rq.steps = parseSteps("sit@30,30", "steps");
  BOOST_TEST(errorOf([&] { synthesize(models(), room7(), mannequin(), rq); }).find("request: step 1 (sit): no seat within 1.5 m") == 0u);
  rq.steps = parseSteps("walk@2.8,3.0", "steps");
  rq.locomotion = Locomotion::Networks;
  BOOST_TEST(errorOf([&] { synthesize(models(), room7(), mannequin(), rq); }).find("steps need locomotion matching") != std::string::npos);
}

BOOST_AUTO_TEST_CASE(eval_script_cases) {
  std::vector<EvalScene> scenes(1);
  scenes[0].name = "room 7";
  RoomOptions ro;
  ro.seed = 7;
  scenes[0].ps = prepareScene(generateRoom(ro).scene);
  const std::vector<ScriptCase> a = makeScriptCases(scenes, 3, 5), b = makeScriptCases(scenes, 3, 5);
  BOOST_REQUIRE(a.size() == 3u);
  for (size_t i = 0; i < a.size(); ++i) {
    BOOST_TEST(a[i].text == b[i].text);  // seeded: the same cases
    BOOST_REQUIRE(a[i].steps.size() == 3u);
    BOOST_TEST((a[i].steps[0].kind == EndAction::Sit && a[i].steps[1].kind == EndAction::Walk && a[i].steps[2].kind == EndAction::Sit));
    BOOST_TEST((a[i].steps[0].at - a[i].steps[2].at).norm() > 0.1f);  // two different seats
    // the text is the same script in the --steps grammar
    const std::vector<SynthesisStep> parsed = parseSteps(a[i].text, "text");
    BOOST_REQUIRE(parsed.size() == 3u);
    BOOST_TEST((parsed[1].at - a[i].steps[1].at).norm() < 0.01f);
  }
  BOOST_TEST(makeScriptCases(scenes, 3, 6)[0].text != a[0].text);
  const ScriptRun r = runScriptCase(models(), scenes[0], mannequin(), a[0]);
  BOOST_REQUIRE_MESSAGE(r.ok, r.error);
  BOOST_TEST(r.stepSuccess == std::vector<bool>({true, true, true}));
  BOOST_TEST(r.nonCollision > 0.99);
  BOOST_TEST(r.maxPelvisSpeedMps < 3.0);
  BOOST_TEST(r.walkToeSkateMps < 0.08);  // captured test walks: 0.066
}
