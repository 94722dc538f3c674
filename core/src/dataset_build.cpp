// The dataset build: clips → retargeted (and mirrored) motions → segments and sub-goal samples →
// scene pairings → point crops → one safetensors file + stats JSON. Contract in dataset.h.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "longmotion/bvh.h"
#include "longmotion/contact_index.h"
#include "longmotion/dataset.h"
#include "longmotion/mannequin.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/scene_crops.h"

namespace lm {

namespace {
constexpr int kStates = 4;

std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
  std::uint64_t z = a ^ (b + 0x9E3779B97F4A7C15ull + (a << 6) + (a >> 2));
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
std::uint64_t seedOf(std::uint64_t s, int clip, int mirrored, int k, int what) {
  return mix(mix(mix(mix(s, std::uint64_t(clip)), std::uint64_t(mirrored)), std::uint64_t(k)), std::uint64_t(what));
}

struct SegmentOut {
  std::vector<float> body, beta, frame, info, recipe, points;
  SegmentClass cls;
  int start;
};
struct VariantOut {
  int clip = 0, mirrored = 0;
  int frames = 0;
  std::vector<float> segBody, segBeta, segFrame, segInfo, segRecipeLocal, segPoints;
  std::vector<float> sgBody, sgBeta, sgFrame, sgInfo, sgRecipeLocal, sgPoints;
  std::vector<SegmentWindow> windows;
  std::vector<int> subgoalState;
  std::vector<std::string> recipes;
  std::vector<PairingMetrics> metrics;
  std::vector<SceneRecipe> recipeObjs;
  int seatedFrames = 0;  // in the motion
  FloorCleanup floor;    // of the source clip (set on the unmirrored variant)
  std::vector<char> classFrames[kSegmentClasses];
};

void appendVec(std::vector<float>& out, const float* p, int n) { out.insert(out.end(), p, p + n); }

/// Drops leading / trailing frames whose lowest joint is more than 0.15 m below the floor
/// (retargeting glitches at a clip's ends, e.g. a first frame far under the floor).
void trimBelowFloor(const BodyModel& model, Motion& m) {
  BodyWorkspace ws = makeWorkspace(model);
  auto bad = [&](int f) {
    bodyForward(model, m.frames[f], ws, ForwardOptions{false});
    return ws.joints.col(1).minCoeff() < -0.15f;
  };
  int a = 0, b = m.numFrames();
  while (a < b && bad(a)) ++a;
  while (b > a && bad(b - 1)) --b;
  m.frames = std::vector<BodyParams>(m.frames.begin() + a, m.frames.begin() + b);
}

VariantOut buildVariant(const BodyModel& model, const PosePrior& prior, const MocapClipInfo& info, const Motion& motion,
                        int clipIndex, int mirrored, const DatasetOptions& o) {
  VariantOut v;
  v.clip = clipIndex;
  v.mirrored = mirrored;
  const int n = motion.numFrames();
  v.frames = n;
  const std::string what = info.file + (mirrored ? " (mirrored)" : "");
  MotionTrack track = analyzeMotion(model, motion, what);
  // Walk, turn and jump clips do not sit: a held crouch there is not a seated body.
  if (info.category == "walk" || info.category == "turn" || info.category == "jump")
    for (BodyState& s : track.state)
      if (s == BodyState::Seated) s = BodyState::Standing;
  v.windows = segmentWindows(track, info.category, o.segmentStride);
  for (int c = 0; c < kSegmentClasses; ++c) v.classFrames[c].assign(n, 0);
  std::vector<char> walk(n, 0);
  for (const SegmentWindow& w : v.windows) {
    for (int f = w.start; f < w.start + kSegmentFrames; ++f) {
      v.classFrames[int(w.cls)][f] = 1;
      if (w.cls == SegmentClass::Walk || w.cls == SegmentClass::Turn) walk[f] = 1;
    }
  }
  for (int f = 0; f < n; ++f) v.seatedFrames += track.state[f] == BodyState::Seated;
  BodyWorkspace ws = makeWorkspace(model);
  shapeBody(model, motion.beta, ws);
  const Vec3 rest = ws.restJoints.row(0).transpose();
  // Latents once per frame (rotation-invariant: local joint rotations only).
  std::vector<Eigen::Matrix<float, kPoseLatent, 1>> latent(n);
  for (int f = 0; f < n; ++f) latent[f] = prior.encodeMean(motion.frames[f].pose);
  auto vec = [&](const BodyParams& p, int f) {
    BodyVec b;
    b.segment<3>(0) = p.t;
    b.segment<6>(3) = p.r;
    b.segment<kPoseLatent>(9) = latent[f];
    b.segment<2 * kHandPca>(9 + kPoseLatent) = p.hands;
    return b;
  };
  // Seat types for this clip: a seeded order of the four, one per pairing.
  std::vector<std::string> seats = {"chair", "sofa", "bench", "stool"};
  {
    std::uint64_t s = seedOf(o.seed, clipIndex, mirrored, 0, 7);
    for (int i = 3; i > 0; --i) {
      s = mix(s, std::uint64_t(i));
      std::swap(seats[i], seats[int(s % std::uint64_t(i + 1))]);
    }
  }
  const bool sits = v.seatedFrames > 0;
  std::vector<ContactIndex> indices;
  for (int k = 0; k < o.pairings; ++k) {
    SceneRecipe r = pairScene(model, motion, track, sits ? seats[k % 4] : "", seedOf(o.seed, clipIndex, mirrored, k, 1));
    Scene scene = recipeScene(r, what + " pairing " + std::to_string(k));
    ContactOptions co;
    co.spacing = 0.02f;
    co.seed = seedOf(o.seed, clipIndex, mirrored, k, 2);
    indices.push_back(ContactIndex::build(scene, co));
    v.metrics.push_back(measurePairing(model, motion, track, scene, walk, 3));
    v.recipes.push_back(recipeToJson(r));
    v.recipeObjs.push_back(std::move(r));
  }
  CropWorkspace cw;
  Points pts;
  const int K = o.pairings;
  // Segments.
  for (const SegmentWindow& w : v.windows) {
    const CanonicalFrame cf = canonicalFrameOf(motion.frames[w.start], rest);
    for (int f = w.start; f < w.start + kSegmentFrames; ++f) {
      BodyVec b = vec(toCanonicalParams(motion.frames[f], cf, rest), f);
      appendVec(v.segBody, b.data(), kBodyVec);
    }
    appendVec(v.segBeta, motion.beta.data(), kBetas);
    v.segFrame.insert(v.segFrame.end(), {cf.origin.x(), cf.origin.y(), cf.origin.z(), cf.headingDeg});
    v.segInfo.insert(v.segInfo.end(), {float(clipIndex), float(mirrored), float(w.start), float(int(w.cls)), float(int(info.split))});
    const Vec3 endP = rest + motion.frames[w.start + kSegmentFrames - 1].t;
    for (int k = 0; k < K; ++k) {
      CropSpec spec = cropForSegment(cf.origin, cf.headingDeg, Vec3(endP.x(), 0.f, endP.z()), 1.0f, o.points);
      cropPoints(indices[k], spec, seedOf(o.seed, clipIndex, mirrored, k, 1000003 + w.start), cw, pts);
      appendVec(v.segPoints, pts.data(), int(pts.size()));
      v.segRecipeLocal.push_back(float(k));
    }
  }
  // Sub-goal samples: every subgoalStride frames, in a crop frame near the body (seeded offset
  // ≤ 0.5 m and heading), so the body is not always at the crop origin facing +Z.
  for (int f = 0; f < n; f += o.subgoalStride) {
    const CanonicalFrame bf = canonicalFrameOf(motion.frames[f], rest);
    std::uint64_t s = seedOf(o.seed, clipIndex, mirrored, f, 3);
    auto u = [&]() { s = mix(s, 1); return float(double(s >> 11) * (1.0 / 9007199254740992.0)); };
    const float ang = u() * 6.2831853f, rad = 0.5f * std::sqrt(u());
    CanonicalFrame cf;
    cf.origin = bf.origin + Vec3(rad * std::cos(ang), 0.f, rad * std::sin(ang));
    cf.headingDeg = bf.headingDeg + (u() * 2.f - 1.f) * 180.f;
    BodyVec b = vec(toCanonicalParams(motion.frames[f], cf, rest), f);
    appendVec(v.sgBody, b.data(), kBodyVec);
    appendVec(v.sgBeta, motion.beta.data(), kBetas);
    v.sgFrame.insert(v.sgFrame.end(), {cf.origin.x(), cf.origin.y(), cf.origin.z(), cf.headingDeg});
    v.sgInfo.insert(v.sgInfo.end(), {float(clipIndex), float(mirrored), float(f), float(int(track.state[f])), float(int(info.split))});
    v.subgoalState.push_back(int(track.state[f]));
    for (int k = 0; k < K; ++k) {
      CropSpec spec;
      spec.origin = cf.origin;
      spec.headingDeg = cf.headingDeg;
      spec.count = o.points;
      cropPoints(indices[k], spec, seedOf(o.seed, clipIndex, mirrored, k, 2000003 + f), cw, pts);
      appendVec(v.sgPoints, pts.data(), int(pts.size()));
      v.sgRecipeLocal.push_back(float(k));
    }
  }
  return v;
}
}  // namespace

DatasetResult buildDataset(const DatasetOptions& o, void (*progress)(int, int, const std::string&)) {
  if (o.pairings < 1 || o.pairings > 16) throw Error("dataset: --pairings must be in 1..16 (got " + std::to_string(o.pairings) + ")");
  if (o.points < 16 || o.points > 16384) throw Error("dataset: --points must be in 16..16384 (got " + std::to_string(o.points) + ")");
  if (o.subgoalStride < 1 || o.segmentStride < 1) throw Error("dataset: strides must be positive");
  if (o.dataDir.empty() || !std::filesystem::is_directory(o.dataDir))
    throw Error(o.dataDir + ": data folder not found (set --data or LONGMOTION_DATA)");
  std::vector<MocapClipInfo> all = listMocap(o.dataDir);
  std::vector<MocapClipInfo> clips;
  if (o.onlyFiles.empty()) clips = all;
  for (const std::string& f : o.onlyFiles) {
    auto it = std::find_if(all.begin(), all.end(), [&](const MocapClipInfo& c) { return c.file == f; });
    if (it == all.end()) throw Error(f + ": not a clip of " + o.dataDir + "/mocap/cmu (see its manifest.tsv files)");
    clips.push_back(*it);
  }
  const BodyModel model = buildMannequin();
  PosePrior prior;
  prior.load(o.posePriorPath);

  const int nv = o.mirror ? 2 : 1;
  const int total = int(clips.size());
  std::vector<std::vector<VariantOut>> out(clips.size());
  std::atomic<int> next{0}, done{0};
  std::mutex mu;
  std::string firstError;
  auto worker = [&]() {
    for (;;) {
      int c = next.fetch_add(1);
      if (c >= total) return;
      try {
        const BvhClip clip = loadBvh(clips[c].path);
        RetargetOptions ro;
        Motion m = retargetBvh(clip, model, ro, nullptr, clips[c].file);
        trimBelowFloor(model, m);
        const FloorCleanup fc = cleanFloorContact(model, m);
        for (int mi = 0; mi < nv; ++mi) {
          Motion mm = mi ? mirrorMotion(m) : m;
          out[c].push_back(buildVariant(model, prior, clips[c], mm, c, mi, o));
        }
        out[c].front().floor = fc;
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> l(mu);
        if (firstError.empty()) firstError = e.what();
        next = total;
      }
      int d = ++done;
      if (progress) {
        std::lock_guard<std::mutex> l(mu);
        progress(d, total, clips[c].file);
      }
    }
  };
  {
    const int th = std::max(1, std::min(o.threads, total));
    std::vector<std::thread> pool;
    for (int t = 1; t < th; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
  }
  if (!firstError.empty()) throw Error(firstError);

  // Assemble in clip order (deterministic whatever the thread timing).
  std::vector<float> segBody, segBeta, segFrame, segInfo, segRecipe, segPoints, sgBody, sgBeta, sgFrame, sgInfo, sgRecipe, sgPoints;
  nlohmann::json recipes = nlohmann::json::array(), clipsJ = nlohmann::json::array();
  int recipeBase = 0;
  // stats accumulators
  struct Acc { long count = 0; double sourceFrames = 0; };
  std::map<std::string, std::map<std::string, Acc>> segStats, sgStats;
  std::map<std::string, double> splitSourceSeconds;
  PairingMetrics tot;
  double gSum = 0, spSum = 0, wpSum = 0, wfSum = 0;
  std::map<std::string, int> seatTypes;
  int platforms = 0, distractors = 0, seatsPlaced = 0;
  double seatedSourceSeconds = 0;
  FloorCleanup floorTot;
  long sourceFrames = 0;
  for (size_t c = 0; c < clips.size(); ++c) {
    const std::string sp = splitName(clips[c].split);
    nlohmann::json cj;
    cj["file"] = clips[c].file;
    cj["subject"] = clips[c].subject;
    cj["category"] = clips[c].category;
    cj["split"] = sp;
    for (VariantOut& v : out[c]) {
      const int K = o.pairings;
      auto shift = [&](std::vector<float>& local, std::vector<float>& dst) {
        for (float x : local) dst.push_back(float(recipeBase) + x);
      };
      appendVec(segBody, v.segBody.data(), int(v.segBody.size()));
      appendVec(segBeta, v.segBeta.data(), int(v.segBeta.size()));
      appendVec(segFrame, v.segFrame.data(), int(v.segFrame.size()));
      appendVec(segInfo, v.segInfo.data(), int(v.segInfo.size()));
      shift(v.segRecipeLocal, segRecipe);
      appendVec(segPoints, v.segPoints.data(), int(v.segPoints.size()));
      appendVec(sgBody, v.sgBody.data(), int(v.sgBody.size()));
      appendVec(sgBeta, v.sgBeta.data(), int(v.sgBeta.size()));
      appendVec(sgFrame, v.sgFrame.data(), int(v.sgFrame.size()));
      appendVec(sgInfo, v.sgInfo.data(), int(v.sgInfo.size()));
      shift(v.sgRecipeLocal, sgRecipe);
      appendVec(sgPoints, v.sgPoints.data(), int(v.sgPoints.size()));
      for (int k = 0; k < K; ++k) {
        nlohmann::json r = nlohmann::json::parse(v.recipes[k]);
        r["id"] = recipeBase + k;
        r["clip"] = int(c);
        r["mirrored"] = v.mirrored;
        r["pairing"] = k;
        const PairingMetrics& m = v.metrics[k];
        r["fit"] = {{"seated_frames", m.seatedFrames},
                    {"seated_frames_in_contact", m.seatedFramesInContact},
                    {"gluteus_dist_mean_m", m.gluteusDistMeanM},
                    {"seated_penetration_2cm_max", m.seatedPenetrationMax},
                    {"walk_frames", m.walkFrames},
                    {"walk_penetration_max", m.walkPenetrationMax},
                    {"walk_penetration_above_floor_max", m.walkFurniturePenetrationMax}};
        recipes.push_back(r);
        tot.seatedFrames += m.seatedFrames;
        tot.seatedFramesInContact += m.seatedFramesInContact;
        gSum += m.gluteusDistMeanM * m.seatedFrames;
        spSum += m.seatedPenetrationMean * m.seatedFrames;
        tot.gluteusDistMaxM = std::max(tot.gluteusDistMaxM, m.gluteusDistMaxM);
        tot.seatedPenetrationMax = std::max(tot.seatedPenetrationMax, m.seatedPenetrationMax);
        tot.walkFrames += m.walkFrames;
        wpSum += m.walkPenetrationMean * m.walkFrames;
        tot.walkPenetrationMax = std::max(tot.walkPenetrationMax, m.walkPenetrationMax);
        wfSum += m.walkFurniturePenetrationMean * m.walkFrames;
        tot.walkFurniturePenetrationMax = std::max(tot.walkFurniturePenetrationMax, m.walkFurniturePenetrationMax);
        for (const RecipeObject& ob : v.recipeObjs[k].objects) {
          if (ob.type == "platform") ++platforms;
          else if (ob.type.rfind("distractor_", 0) == 0) ++distractors;
          else if (ob.type != "floor" && ob.type != "wall") { ++seatTypes[ob.type]; ++seatsPlaced; }
        }
      }
      recipeBase += K;
      for (const SegmentWindow& w : v.windows) segStats[sp][segmentClassName(w.cls)].count++;
      for (int s : v.subgoalState) sgStats[sp][bodyStateName(BodyState(s))].count++;
      if (!v.mirrored) {
        cj["frames"] = v.frames;
        cj["toe_bent_frames"] = v.floor.toeFrames;
        cj["lifted_frames"] = v.floor.liftedFrames;
        cj["max_lift_m"] = v.floor.maxLiftM;
        floorTot.toeFrames += v.floor.toeFrames;
        floorTot.liftedFrames += v.floor.liftedFrames;
        floorTot.maxLiftM = std::max(floorTot.maxLiftM, v.floor.maxLiftM);
        sourceFrames += v.frames;
        splitSourceSeconds[sp] += (v.frames - 1) / 30.0;
        seatedSourceSeconds += v.seatedFrames / 30.0;
        for (int cl = 0; cl < kSegmentClasses; ++cl) {
          long cov = std::count(v.classFrames[cl].begin(), v.classFrames[cl].end(), 1);
          if (cov) segStats[sp][segmentClassName(SegmentClass(cl))].sourceFrames += cov;
        }
      }
    }
    clipsJ.push_back(cj);
  }
  const int S = int(segInfo.size() / 5), G = int(sgInfo.size() / 5), K = o.pairings, P = o.points;

  nlohmann::json st;
  st["clips"] = int(clips.size());
  st["mirrored"] = o.mirror;
  st["pairings_per_clip"] = K;
  st["recipes"] = recipeBase;
  st["points"] = P;
  st["segments"] = S;
  st["subgoals"] = G;
  nlohmann::json spl;
  for (auto& [sp, secs] : splitSourceSeconds) {
    nlohmann::json j;
    j["source_hours"] = secs / 3600.0;
    long segN = 0, sgN = 0;
    for (auto& [cls, a] : segStats[sp]) {
      j["segments"][cls]["count"] = a.count;
      j["segments"][cls]["hours"] = a.count * (kSegmentFrames - 1) / 30.0 / 3600.0;
      j["segments"][cls]["source_hours"] = a.sourceFrames / 30.0 / 3600.0;
      segN += a.count;
    }
    for (auto& [state, a] : sgStats[sp]) {
      j["subgoals"][state]["count"] = a.count;
      sgN += a.count;
    }
    j["segments_total"] = segN;
    j["subgoals_total"] = sgN;
    spl[sp] = j;
  }
  st["splits"] = spl;
  st["seated_source_seconds"] = seatedSourceSeconds;
  nlohmann::json pj;
  pj["seats_placed"] = seatsPlaced;
  pj["seat_types"] = seatTypes;
  pj["platforms"] = platforms;
  pj["distractors"] = distractors;
  pj["seated_frames_measured"] = tot.seatedFrames;
  pj["seated_frames_gluteus_within_3cm"] =
      tot.seatedFrames ? double(tot.seatedFramesInContact) / tot.seatedFrames : 0.0;
  pj["gluteus_seat_distance_mean_m"] = tot.seatedFrames ? gSum / tot.seatedFrames : 0.0;
  pj["gluteus_seat_distance_max_m"] = tot.gluteusDistMaxM;
  pj["seated_penetration_2cm_mean"] = tot.seatedFrames ? spSum / tot.seatedFrames : 0.0;
  pj["seated_penetration_2cm_max"] = tot.seatedPenetrationMax;
  pj["walk_frames_measured"] = tot.walkFrames;
  pj["walk_penetration_mean"] = tot.walkFrames ? wpSum / tot.walkFrames : 0.0;
  pj["walk_penetration_max"] = tot.walkPenetrationMax;
  pj["walk_penetration_above_floor_mean"] = tot.walkFrames ? wfSum / tot.walkFrames : 0.0;
  pj["walk_penetration_above_floor_max"] = tot.walkFurniturePenetrationMax;
  st["pairing"] = pj;
  // cleanFloorContact over the source clips (before mirroring)
  st["floor_cleanup"] = {{"source_frames", sourceFrames},
                         {"toe_bent_frames", floorTot.toeFrames},
                         {"lifted_frames", floorTot.liftedFrames},
                         {"max_lift_m", floorTot.maxLiftM}};
  nlohmann::json acc;
  acc["gluteus_within_3cm_all_seated_frames"] = tot.seatedFrames == tot.seatedFramesInContact;
  acc["seated_penetration_2cm_max_le_0.02"] = tot.seatedPenetrationMax <= 0.02;
  acc["walk_penetration_mean_le_0.005"] = (tot.walkFrames ? wpSum / tot.walkFrames : 0.0) <= 0.005;
  acc["walk_penetration_max_le_0.005"] = tot.walkPenetrationMax <= 0.005;
  acc["walk_penetration_above_floor_max_le_0.005"] = tot.walkFurniturePenetrationMax <= 0.005;
  st["acceptance"] = acc;
  st["notes"] = "lie_down: no lying clip in the data, so no lie_down windows and no beds (see the mocap README)";

  nlohmann::json opt;
  opt["pairings"] = K;
  opt["seed"] = o.seed;
  opt["points"] = P;
  opt["subgoal_stride"] = o.subgoalStride;
  opt["segment_stride"] = o.segmentStride;
  opt["mirror"] = o.mirror;
  opt["only"] = o.onlyFiles;
  nlohmann::json classes = nlohmann::json::array(), states = nlohmann::json::array();
  for (int c = 0; c < kSegmentClasses; ++c) classes.push_back(segmentClassName(SegmentClass(c)));
  for (int s = 0; s < kStates; ++s) states.push_back(bodyStateName(BodyState(s)));

  using nn::Tensor;
  auto T = [](std::initializer_list<int> shape, std::vector<float>& v) { return Tensor::from(nn::Shape(shape), v); };
  std::vector<Tensor> ts;
  ts.reserve(12);
  ts.push_back(T({S, kSegmentFrames, kBodyVec}, segBody));
  ts.push_back(T({S, kBetas}, segBeta));
  ts.push_back(T({S, 4}, segFrame));
  ts.push_back(T({S, 5}, segInfo));
  ts.push_back(T({S, K}, segRecipe));
  ts.push_back(T({S, K, P, 3}, segPoints));
  ts.push_back(T({G, kBodyVec}, sgBody));
  ts.push_back(T({G, kBetas}, sgBeta));
  ts.push_back(T({G, 4}, sgFrame));
  ts.push_back(T({G, 5}, sgInfo));
  ts.push_back(T({G, K}, sgRecipe));
  ts.push_back(T({G, K, P, 3}, sgPoints));
  const char* names[] = {"segments.body", "segments.beta", "segments.frame", "segments.info", "segments.recipe", "segments.points",
                         "subgoals.body", "subgoals.beta", "subgoals.frame", "subgoals.info", "subgoals.recipe", "subgoals.points"};
  std::vector<nn::NamedTensor> named;
  for (size_t i = 0; i < ts.size(); ++i) named.push_back({names[i], &ts[i]});
  std::map<std::string, std::string> meta;
  meta["format"] = "longmotion-dataset-1";
  meta["options"] = opt.dump();
  meta["clips"] = clipsJ.dump();
  meta["recipes"] = recipes.dump();
  meta["classes"] = classes.dump();
  meta["states"] = states.dump();
  meta["stats"] = st.dump();
  DatasetResult r;
  r.bytes = nn::encodeSafetensors(named, nn::Dtype::F32, meta);
  r.statsJson = st.dump(2);
  r.segments = S;
  r.subgoals = G;
  r.recipes = recipeBase;
  r.clips = int(clips.size());
  return r;
}

}  // namespace lm
