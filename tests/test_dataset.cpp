// Datasets: canonicalization, body states and segment windows on a sit and a
// walk clip, scene pairing fit, build determinism, bad input.
#define BOOST_TEST_MODULE dataset
#include <boost/test/unit_test.hpp>
#include <cstdlib>

#include "cli_run.h"
#include "longmotion/bvh.h"
#include "longmotion/dataset.h"
#include "longmotion/mannequin.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/rotations.h"

using namespace lm;

namespace {
std::string dataDir() {
  const char* e = std::getenv("LONGMOTION_DATA");
  return e ? e : std::string(LM_SOURCE_DIR) + "/../shared/data";
}
std::string cmu(const std::string& f) { return dataDir() + "/mocap/cmu/" + f; }
const BodyModel& model() {
  static const BodyModel m = buildMannequin();
  return m;
}
Motion load(const std::string& file) {
  return retargetBvh(loadBvh(cmu(file)), model(), RetargetOptions{}, nullptr, file);
}
bool has(const std::vector<SegmentWindow>& w, SegmentClass c) {
  for (auto& x : w)
    if (x.cls == c) return true;
  return false;
}
DatasetOptions small(std::uint64_t seed) {
  DatasetOptions o;
  o.dataDir = dataDir();
  o.posePriorPath = std::string(LM_SOURCE_DIR) + "/models/pose_prior.safetensors";
  o.pairings = 2;
  o.points = 64;
  o.seed = seed;
  o.mirror = false;
  o.onlyFiles = {"mb_friendly/75_18.bvh", "daz_friendly/05_01.bvh"};
  return o;
}
}  // namespace

BOOST_AUTO_TEST_CASE(canonicalization_puts_the_start_body_at_the_origin_facing_z_and_round_trips) {
  BodyParams p;
  p.beta(0) = 0.7f;
  p.t = Vec3(1.3f, 0.05f, -2.1f);
  Mat3 R = rotationY<float>(2.2f) * axisAngleToMatrix<float>(Vec3(0.2f, 0.f, -0.1f));
  matrixToRot6d<float>(R, p.r.data());
  BodyWorkspace ws = makeWorkspace(model());
  shapeBody(model(), p.beta, ws);
  const Vec3 rest = ws.restJoints.row(0).transpose();
  bodyForward(model(), p, ws, ForwardOptions{false});
  const Vec3 pelvisWorld = ws.joints.row(0).transpose();
  const CanonicalFrame f = canonicalFrameOf(p, rest);
  BOOST_TEST(std::abs(f.origin.x() - pelvisWorld.x()) < 1e-5);
  BOOST_TEST(std::abs(f.origin.z() - pelvisWorld.z()) < 1e-5);
  BOOST_TEST(f.origin.y() == 0.f);
  const BodyParams c = toCanonicalParams(p, f, rest);
  bodyForward(model(), c, ws, ForwardOptions{false});
  BOOST_TEST(std::abs(ws.joints(0, 0)) < 1e-5);
  BOOST_TEST(std::abs(ws.joints(0, 2)) < 1e-5);
  BOOST_TEST(std::abs(ws.joints(0, 1) - pelvisWorld.y()) < 1e-5);
  BOOST_TEST(std::abs(headingOf<float>(rot6dToMatrix<float>(c.r.data()))) < 1e-5);
  const BodyParams b = fromCanonicalParams(c, f, rest);
  BOOST_TEST((b.t - p.t).norm() < 1e-5);
  BOOST_TEST((b.r - p.r).norm() < 1e-5);
}

BOOST_AUTO_TEST_CASE(sit_clip_states_windows_and_seat_fit) {
  const Motion m = load("mb_friendly/75_18.bvh");
  const MotionTrack tr = analyzeMotion(model(), m, "75_18");
  int seated = 0;
  for (BodyState s : tr.state) seated += s == BodyState::Seated;
  BOOST_TEST(seated > 30);  // about 2 s seated in a 5 s clip
  BOOST_TEST((tr.state.front() == BodyState::Standing));
  BOOST_TEST((tr.state.back() == BodyState::Standing));
  const auto w = segmentWindows(tr, "sit");
  BOOST_TEST(has(w, SegmentClass::SitDown));
  BOOST_TEST(has(w, SegmentClass::StandUp));
  for (auto& x : w) BOOST_TEST(x.start + kSegmentFrames <= m.numFrames());
  for (const char* type : {"chair", "stool"}) {
    const SceneRecipe r = pairScene(model(), m, tr, type, 11);
    int seats = 0;
    for (auto& o : r.objects) seats += o.type == type;
    BOOST_TEST(seats == 1);
    const Scene s = recipeScene(r, "75_18");
    std::vector<char> walk(m.numFrames(), 0);
    const PairingMetrics pm = measurePairing(model(), m, tr, s, walk, 3);
    BOOST_TEST(pm.seatedFrames > 10);
    BOOST_TEST(pm.seatedFramesInContact == pm.seatedFrames);  // gluteus within 3 cm of the seat
    BOOST_TEST(pm.seatedPenetrationMax <= 0.02);
    // Same seed → same recipe.
    BOOST_TEST(recipeToJson(pairScene(model(), m, tr, type, 11)) == recipeToJson(r));
  }
}

BOOST_AUTO_TEST_CASE(floor_cleanup_bends_rigid_toes_and_lifts_what_stays_under_the_floor) {
  const Motion before = load("daz_friendly/07_05.bvh");  // Daz skeleton: no toe joint
  BodyWorkspace ws = makeWorkspace(model());
  auto lowest = [&](const BodyParams& p) {
    bodyForward(model(), p, ws);
    return ws.vertices.col(1).minCoeff();
  };
  float worst = 0;
  for (const BodyParams& p : before.frames) worst = std::min(worst, lowest(p));
  BOOST_TEST(worst < -0.03f);  // rigid toes pitch into the floor at toe-off
  Motion m = before;
  const FloorCleanup fc = cleanFloorContact(model(), m);
  BOOST_TEST(fc.toeFrames > 10);
  BOOST_TEST(fc.maxLiftM < 0.05);
  int untouched = 0;
  for (int f = 0; f < m.numFrames(); ++f) {
    BOOST_TEST(lowest(m.frames[f]) >= -0.0051f);
    const BodyParams &a = before.frames[f], &b = m.frames[f];
    // Only the two toe joints (body joints 10, 11 = pose slots 9, 10) and the height change.
    for (int j = 0; j < kBodyJoints; ++j)
      if (j != 9 && j != 10) BOOST_TEST((a.pose.segment<6>(6 * j) == b.pose.segment<6>(6 * j)));
    BOOST_TEST((a.r == b.r));
    BOOST_TEST(a.t.x() == b.t.x());
    BOOST_TEST(b.t.y() >= a.t.y());
    untouched += a.pose == b.pose && a.t == b.t;
  }
  BOOST_TEST(untouched > m.numFrames() / 3);  // frames with the feet above the floor stay bit-identical
  Motion again = before;
  cleanFloorContact(model(), again);
  for (int f = 0; f < m.numFrames(); ++f) BOOST_TEST((again.frames[f].pose == m.frames[f].pose && again.frames[f].t == m.frames[f].t));
}

BOOST_AUTO_TEST_CASE(settling_frames_are_not_seated_and_every_seated_frame_touches_the_seat) {
  // 75_17 dips 5 cm below its resting gluteus height while landing on the seat and before
  // rising; those frames move faster than 0.2 m/s and are not Seated, so one seat top fits.
  const Motion m = load("mb_friendly/75_17.bvh");
  const MotionTrack tr = analyzeMotion(model(), m, "75_17");
  std::vector<char> walk(m.numFrames(), 0);
  for (const char* type : {"bench", "stool"}) {
    const SceneRecipe r = pairScene(model(), m, tr, type, 4);
    const PairingMetrics pm = measurePairing(model(), m, tr, recipeScene(r, "75_17"), walk, 1);
    BOOST_TEST(pm.seatedFrames > 40);
    BOOST_TEST(pm.seatedFramesInContact == pm.seatedFrames, type);
    BOOST_TEST(pm.gluteusDistMaxM <= 0.03, type);
    BOOST_TEST(pm.seatedPenetrationMax <= 0.02, type);
  }
}

BOOST_AUTO_TEST_CASE(walk_clip_windows_and_clear_pairing) {
  const Motion m = load("daz_friendly/05_01.bvh");
  const MotionTrack tr = analyzeMotion(model(), m, "05_01");
  for (BodyState s : tr.state) BOOST_TEST((s == BodyState::Standing));
  const auto w = segmentWindows(tr, "walk");
  BOOST_TEST(!w.empty());
  std::vector<char> walk(m.numFrames(), 0);
  for (auto& x : w) {
    BOOST_TEST((x.cls == SegmentClass::Walk || x.cls == SegmentClass::Turn));
    BOOST_TEST(x.distance >= 0.5f);
    for (int f = x.start; f < x.start + kSegmentFrames; ++f) walk[f] = 1;
  }
  const SceneRecipe r = pairScene(model(), m, tr, "", 3);
  for (auto& o : r.objects) BOOST_TEST((o.type == "floor" || o.type == "wall" || o.type.rfind("distractor_", 0) == 0));
  const PairingMetrics pm = measurePairing(model(), m, tr, recipeScene(r, "05_01"), walk, 3);
  BOOST_TEST(pm.walkFrames > 20);
  BOOST_TEST(pm.walkPenetrationMean <= 0.005);
  BOOST_TEST(pm.walkFurniturePenetrationMax == 0.0);  // furniture and walls stay clear of the body
}

BOOST_AUTO_TEST_CASE(build_is_deterministic_and_canonical) {
  const DatasetResult a = buildDataset(small(5)), b = buildDataset(small(5));
  BOOST_TEST(a.bytes == b.bytes);
  BOOST_TEST(a.segments > 10);
  BOOST_TEST(a.recipes == 2 * 2);  // clips × pairings (no mirror here)
  DatasetOptions single = small(5);
  single.threads = 1;
  BOOST_TEST(buildDataset(single).bytes == a.bytes);  // thread count does not change the bytes
  BOOST_TEST(buildDataset(small(6)).bytes != a.bytes);
  std::map<std::string, std::string> meta;
  auto t = nn::decodeSafetensors(a.bytes, "dataset", &meta);
  BOOST_TEST(meta["format"] == "longmotion-dataset-1");
  const nn::Tensor& body = t.at("segments.body");
  BOOST_TEST(body.shape.rank == 3);
  BOOST_TEST(body.shape[1] == kSegmentFrames);
  BOOST_TEST(body.shape[2] == kBodyVec);
  BOOST_TEST(t.at("segments.points").shape[2] == 64);
  // Frame 0 of every segment: pelvis over the origin, facing +Z.
  BodyWorkspace ws = makeWorkspace(model());
  const nn::Tensor& beta = t.at("segments.beta");
  for (int s = 0; s < body.shape[0]; ++s) {
    const float* v = body.ptr() + std::size_t(s) * kSegmentFrames * kBodyVec;
    Eigen::Matrix<float, kBetas, 1> bt = Eigen::Map<const Eigen::Matrix<float, kBetas, 1>>(beta.ptr() + s * kBetas);
    shapeBody(model(), bt, ws);
    Vec3 pelvis = ws.restJoints.row(0).transpose() + Vec3(v[0], v[1], v[2]);
    BOOST_TEST(std::abs(pelvis.x()) < 1e-4);
    BOOST_TEST(std::abs(pelvis.z()) < 1e-4);
    BOOST_TEST(std::abs(headingOf<float>(rot6dToMatrix<float>(v + 3))) < 1e-4);
  }
}

BOOST_AUTO_TEST_CASE(bad_input_gives_one_clear_error) {
  DatasetOptions o = small(1);
  o.dataDir = "/nonexistent/data";
  BOOST_CHECK_EXCEPTION(buildDataset(o), Error, [](const Error& e) {
    return std::string(e.what()).find("/nonexistent/data") != std::string::npos;
  });
  o = small(1);
  o.pairings = 0;
  BOOST_CHECK_THROW(buildDataset(o), Error);
  o = small(1);
  o.onlyFiles = {"mb_friendly/nope.bvh"};
  BOOST_CHECK_EXCEPTION(buildDataset(o), Error, [](const Error& e) {
    return std::string(e.what()).find("nope.bvh") != std::string::npos;
  });
  auto r = clirun::run("dataset build --data /nonexistent/data --out x.safetensors", "dataset_bad");
  BOOST_TEST(r.code == 2);
  BOOST_TEST(r.err.find("longmotion: error:") == 0);
  BOOST_TEST(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  r = clirun::run("dataset build --out x.safetensors --pairings 0", "dataset_bad2");
  BOOST_TEST(r.code == 2);
  BOOST_TEST(r.err.find("--pairings") != std::string::npos);
  r = clirun::run("dataset build --help", "dataset_help");
  BOOST_TEST(r.code == 0);
  BOOST_TEST(r.out.find("--pairings") != std::string::npos);
}
