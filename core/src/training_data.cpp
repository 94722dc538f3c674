// Training sets of the learned stages from a dataset file; batching. Contract in training_data.h.
#include "longmotion/training_data.h"
#include "longmotion/portable_math.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "longmotion/nn/safetensors.h"
#include "longmotion/rotations.h"

namespace lm {

namespace {
constexpr float kRadPerDeg = 3.14159265358979f / 180.0f;

const nn::Tensor& need(const std::map<std::string, nn::Tensor>& m, const std::string& name, int rank,
                       const std::string& path) {
  auto it = m.find(name);
  if (it == m.end()) throw Error(path + ": not a longmotion dataset (missing tensor '" + name + "')");
  if (it->second.shape.rank != rank)
    throw Error(path + ": tensor '" + name + "' has shape " + it->second.shape.str() + ", expected rank " + std::to_string(rank));
  for (int64_t i = 0; i < it->second.numel(); ++i)
    if (!std::isfinite(it->second.ptr()[i])) throw Error(path + ": tensor '" + name + "' holds a non-finite value");
  return it->second;
}

void checkRows(const nn::Tensor& t, int rows, const std::string& name, const std::string& path) {
  if (t.shape[0] != rows)
    throw Error(path + ": tensor '" + name + "' has " + std::to_string(t.shape[0]) + " rows, expected " + std::to_string(rows));
}
}  // namespace

std::vector<int> TrainingData::segmentIndices(Split s) const {
  std::vector<int> r;
  for (size_t i = 0; i < segments.size(); ++i)
    if (segments[i].split == s) r.push_back(int(i));
  return r;
}
std::vector<int> TrainingData::subgoalIndices(Split s) const {
  std::vector<int> r;
  for (size_t i = 0; i < subgoals.size(); ++i)
    if (subgoals[i].split == s) r.push_back(int(i));
  return r;
}

TrainingData loadTrainingData(const std::string& path) {
  TrainingData d;
  d.source = path;
  const auto m = nn::loadSafetensors(path, &d.metadata);
  if (d.metadata["format"] != "longmotion-dataset-1")
    throw Error(path + ": not a longmotion dataset (metadata format is '" + d.metadata["format"] + "')");
  const nn::Tensor& sb = need(m, "segments.body", 3, path);
  const nn::Tensor& sbeta = need(m, "segments.beta", 2, path);
  const nn::Tensor& sframe = need(m, "segments.frame", 2, path);
  const nn::Tensor& sinfo = need(m, "segments.info", 2, path);
  const nn::Tensor& srec = need(m, "segments.recipe", 2, path);
  const nn::Tensor& spts = need(m, "segments.points", 4, path);
  const nn::Tensor& gb = need(m, "subgoals.body", 2, path);
  const nn::Tensor& gbeta = need(m, "subgoals.beta", 2, path);
  const nn::Tensor& gframe = need(m, "subgoals.frame", 2, path);
  const nn::Tensor& ginfo = need(m, "subgoals.info", 2, path);
  const nn::Tensor& grec = need(m, "subgoals.recipe", 2, path);
  const nn::Tensor& gpts = need(m, "subgoals.points", 4, path);
  const int S = sb.shape[0], G = gb.shape[0];
  if (sb.shape[1] != kSegmentFrames || sb.shape[2] != kBodyVec)
    throw Error(path + ": segments.body has shape " + sb.shape.str() + ", expected [S, 62, 65]");
  if (gb.shape[1] != kBodyVec) throw Error(path + ": subgoals.body has shape " + gb.shape.str() + ", expected [G, 65]");
  for (auto* t : {&sbeta, &sframe, &sinfo, &srec, &spts}) checkRows(*t, S, "segments.*", path);
  for (auto* t : {&gbeta, &gframe, &ginfo, &grec, &gpts}) checkRows(*t, G, "subgoals.*", path);
  d.pairings = srec.shape[1];
  d.points = spts.shape[2];
  if (spts.shape[1] != d.pairings || gpts.shape[1] != d.pairings || gpts.shape[2] != d.points || spts.shape[3] != 3)
    throw Error(path + ": point crops have shapes " + spts.shape.str() + " / " + gpts.shape.str());

  try {
    const auto recipes = nlohmann::json::parse(d.metadata["recipes"]);
    for (const auto& r : recipes) d.recipeBoxes.push_back(recipeBoxesFromJson(r.dump()));
    const auto clips = nlohmann::json::parse(d.metadata["clips"]);
    for (const auto& c : clips) d.clipNames.push_back(c.at("file").get<std::string>());
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": bad dataset metadata: " + e.what());
  }
  const int R = int(d.recipeBoxes.size());
  const int K = d.pairings, P = d.points;
  auto readInfo = [&](const float* info, int& clip, int& mirrored, int& frame, int& cls, Split& split) {
    clip = int(info[0]), mirrored = int(info[1]), frame = int(info[2]), cls = int(info[3]);
    const int s = int(info[4]);
    if (s < 0 || s > 2) throw Error(path + ": bad split value " + std::to_string(s));
    split = Split(s);
  };
  d.segments.resize(size_t(S));
  for (int i = 0; i < S; ++i) {
    SegmentSample& s = d.segments[size_t(i)];
    s.frames.resize(kSegmentFrames);
    for (int f = 0; f < kSegmentFrames; ++f)
      s.frames[size_t(f)] = Eigen::Map<const BodyVec>(sb.ptr() + (size_t(i) * kSegmentFrames + f) * kBodyVec);
    s.beta = Eigen::Map<const Eigen::Matrix<float, kBetas, 1>>(sbeta.ptr() + size_t(i) * kBetas);
    const float* fr = sframe.ptr() + size_t(i) * 4;
    s.frame.origin = Vec3(fr[0], fr[1], fr[2]);
    s.frame.headingDeg = fr[3];
    int cls = 0;
    readInfo(sinfo.ptr() + size_t(i) * 5, s.clip, s.mirrored, s.startFrame, cls, s.split);
    if (cls < 0 || cls >= kSegmentClasses) throw Error(path + ": bad segment class " + std::to_string(cls));
    s.cls = SegmentClass(cls);
    for (int k = 0; k < K; ++k) {
      const int r = int(srec.ptr()[size_t(i) * K + k]);
      if (r < 0 || r >= R) throw Error(path + ": segment " + std::to_string(i) + " names recipe " + std::to_string(r) + " of " + std::to_string(R));
      s.recipes.push_back(r);
      s.pointOffset.push_back(int((size_t(i) * K + k) * P * 3));
    }
  }
  d.segmentPoints.assign(spts.ptr(), spts.ptr() + spts.numel());
  d.subgoals.resize(size_t(G));
  for (int i = 0; i < G; ++i) {
    SubgoalSample& s = d.subgoals[size_t(i)];
    s.body = Eigen::Map<const BodyVec>(gb.ptr() + size_t(i) * kBodyVec);
    s.beta = Eigen::Map<const Eigen::Matrix<float, kBetas, 1>>(gbeta.ptr() + size_t(i) * kBetas);
    const float* fr = gframe.ptr() + size_t(i) * 4;
    s.frame.origin = Vec3(fr[0], fr[1], fr[2]);
    s.frame.headingDeg = fr[3];
    int st = 0;
    readInfo(ginfo.ptr() + size_t(i) * 5, s.clip, s.mirrored, s.frameIndex, st, s.split);
    if (st < 0 || st > 3) throw Error(path + ": bad sub-goal state " + std::to_string(st));
    s.state = BodyState(st);
    for (int k = 0; k < K; ++k) {
      const int r = int(grec.ptr()[size_t(i) * K + k]);
      if (r < 0 || r >= R) throw Error(path + ": sub-goal " + std::to_string(i) + " names recipe " + std::to_string(r));
      s.recipes.push_back(r);
      s.pointOffset.push_back(int((size_t(i) * K + k) * P * 3));
    }
  }
  d.subgoalPoints.assign(gpts.ptr(), gpts.ptr() + gpts.numel());
  return d;
}

Vec3 restPelvis(const BodyModel& model, const Eigen::Matrix<float, kBetas, 1>& beta, BodyWorkspace& ws) {
  shapeBody(model, beta, ws);
  return ws.restJoints.row(0).transpose();
}

namespace {
BodyVec moveVec(const BodyVec& b, float headingDeg, const Vec3& shift, const Vec3& rest, bool inverse) {
  BodyVec o = b;
  const Mat3 Q = rotationY<float>((inverse ? -headingDeg : headingDeg) * kRadPerDeg);
  const Mat3 R = Q * rot6dToMatrix<float>(b.data() + 3);
  matrixToRot6d<float>(R, o.data() + 3);
  const Vec3 t = b.segment<3>(0);
  if (!inverse) o.segment<3>(0) = Q * (rest + t) + shift - rest;
  else o.segment<3>(0) = Q * (rest + t - shift) - rest;
  return o;
}
}  // namespace

BodyVec bodyVecToWorld(const BodyVec& b, const CanonicalFrame& f, const Vec3& rest) {
  return moveVec(b, f.headingDeg, f.origin, rest, false);
}
BodyVec bodyVecToCanonical(const BodyVec& b, const CanonicalFrame& f, const Vec3& rest) {
  return moveVec(b, f.headingDeg, f.origin, rest, true);
}

void interpolateSegment(const BodyVec& a, const BodyVec& b, std::vector<BodyVec>& out) {
  out.resize(kSegmentFrames - 2);
  const Eigen::Quaternionf qa = matrixToQuaternion<float>(rot6dToMatrix<float>(a.data() + 3));
  const Eigen::Quaternionf qb = matrixToQuaternion<float>(rot6dToMatrix<float>(b.data() + 3));
  for (int k = 1; k <= kSegmentFrames - 2; ++k) {
    const float s = float(k) / float(kSegmentFrames - 1);
    BodyVec v = (1 - s) * a + s * b;
    const Mat3 R = slerp<float>(qa, qb, s).toRotationMatrix();
    matrixToRot6d<float>(R, v.data() + 3);
    out[size_t(k - 1)] = v;
  }
}

void cvaeCondition(float* out, float x, float z, float headingRad, BodyState state) {
  out[0] = x, out[1] = z, out[2] = pm::sin(headingRad), out[3] = pm::cos(headingRad);
  for (int k = 0; k < 4; ++k) out[4 + k] = int(state) == k ? 1.f : 0.f;
}

namespace {
// Crop points: a random subset (training) or every stride-th (deterministic).
void fillPoints(const float* src, int P, int count, nn::Rng* rng, const Vec3& origin, float headingDeg, bool world,
                float* dst) {
  const Mat3 Q = rotationY<float>(headingDeg * kRadPerDeg);
  const int stride = std::max(1, P / count);
  for (int i = 0; i < count; ++i) {
    const int j = rng ? int(rng->next() % uint64_t(P)) : std::min(P - 1, i * stride);
    Vec3 p(src[3 * j], src[3 * j + 1], src[3 * j + 2]);
    if (world) p = Q * p + origin;
    dst[3 * i] = p.x(), dst[3 * i + 1] = p.y(), dst[3 * i + 2] = p.z();
  }
}
}  // namespace

Vec3 sceneProbePoint(const Vec3& pelvis, float headingRad, int q) {
  static const float lateral[3] = {-0.25f, 0.f, 0.25f}, forward[4] = {-0.25f, 0.f, 0.25f, 0.5f},
                     height[4] = {-0.8f, -0.45f, -0.15f, 0.2f};
  const float c = pm::cos(headingRad), s = pm::sin(headingRad);
  const float x = lateral[q % 3], z = forward[(q / 3) % 4], y = height[q / 12];
  // rotationY(h) · (x, y, z): the body's forward axis is +Z at heading 0 (rotations.h)
  return pelvis + Vec3(c * x + s * z, y, -s * x + c * z);
}

void sceneProbeFeatures(const float* interp, const Vec3& restPelvis, const std::function<float(const Vec3&)>& sdf, float* out) {
  for (int k = 0; k < kSegmentFrames - 2; ++k) {
    const float* v = interp + size_t(k) * kBodyVec;
    const Vec3 pelvis = restPelvis + Vec3(v[0], v[1], v[2]);
    const float h = headingOf<float>(rot6dToMatrix<float>(v + 3));
    for (int q = 0; q < kSceneProbes; ++q) {
      const float d = sdf(sceneProbePoint(pelvis, h, q));
      out[size_t(k) * kSceneProbes + size_t(q)] = std::min(0.5f, std::max(-0.2f, std::isfinite(d) ? d : 0.5f)) / 0.25f;
    }
  }
}

namespace {
// A pairing's recipe boxes in a sample's batch frame (canonical, or the recipe's world).
void boxesOf(const TrainingData& d, const std::vector<int>& recipes, int k, const CanonicalFrame& f, bool world,
             std::vector<OrientedBox>& out) {
  out.clear();
  if (size_t(k) >= recipes.size()) return;
  for (const OrientedBox& ob : d.recipeBoxes.at(size_t(recipes[size_t(k)])))
    out.push_back(world ? ob : boxToCanonical(ob, f.origin, f.headingDeg));
}
}  // namespace

void makeSegmentBatch(const TrainingData& d, const std::vector<int>& idx, const BodyModel& model,
                      const BatchOptions& o, nn::Rng* rng, SegmentBatch& batch) {
  const int B = int(idx.size()), T = kSegmentFrames - 2, P = std::min(o.points, d.points);
  batch.index = idx;
  batch.pairing.assign(size_t(B), 0);
  batch.start.resize(nn::Shape{B, kBodyVec});
  batch.end.resize(nn::Shape{B, kBodyVec});
  batch.target.resize(nn::Shape{B, T, kBodyVec});
  batch.interp.resize(nn::Shape{B, T, kBodyVec});
  batch.points.resize(nn::Shape{B, P, 3});
  batch.beta.resize(nn::Shape{B, kBetas});
  batch.probes.resize(nn::Shape{B, T, kSceneProbes});
  batch.boxes.resize(size_t(B));
  BodyWorkspace ws = makeWorkspace(model);
  std::vector<BodyVec> frames(kSegmentFrames), interp;
  for (int i = 0; i < B; ++i) {
    const SegmentSample& s = d.segments.at(size_t(idx[size_t(i)]));
    const int k = rng ? int(rng->next() % uint64_t(d.pairings)) : 0;
    batch.pairing[size_t(i)] = k;
    const Vec3 rest = restPelvis(model, s.beta, ws);
    if (o.world) {
      for (int f = 0; f < kSegmentFrames; ++f) frames[size_t(f)] = bodyVecToWorld(s.frames[size_t(f)], s.frame, rest);
    } else {
      frames = s.frames;
    }
    interpolateSegment(frames.front(), frames.back(), interp);
    std::copy_n(frames.front().data(), kBodyVec, batch.start.ptr() + size_t(i) * kBodyVec);
    std::copy_n(frames.back().data(), kBodyVec, batch.end.ptr() + size_t(i) * kBodyVec);
    for (int f = 0; f < T; ++f) {
      std::copy_n(frames[size_t(f + 1)].data(), kBodyVec, batch.target.ptr() + (size_t(i) * T + f) * kBodyVec);
      std::copy_n(interp[size_t(f)].data(), kBodyVec, batch.interp.ptr() + (size_t(i) * T + f) * kBodyVec);
    }
    std::copy_n(s.beta.data(), kBetas, batch.beta.ptr() + size_t(i) * kBetas);
    boxesOf(d, s.recipes, k, s.frame, o.world, batch.boxes[size_t(i)]);
    const auto& bx = batch.boxes[size_t(i)];
    sceneProbeFeatures(batch.interp.ptr() + size_t(i) * T * kBodyVec, rest, [&](const Vec3& p) { return recipeSceneSdf(bx, p); },
                       batch.probes.ptr() + size_t(i) * T * kSceneProbes);
    fillPoints(d.segmentPoints.data() + s.pointOffset[size_t(k)], d.points, P, rng, s.frame.origin, s.frame.headingDeg,
               o.world, batch.points.ptr() + size_t(i) * P * 3);
  }
}

void makeSubgoalBatch(const TrainingData& d, const std::vector<int>& idx, const BodyModel& model,
                      const BatchOptions& o, nn::Rng* rng, SubgoalBatch& batch) {
  const int B = int(idx.size()), P = std::min(o.points, d.points);
  batch.index = idx;
  batch.body.resize(nn::Shape{B, kBodyVec});
  batch.beta.resize(nn::Shape{B, kBetas});
  batch.points.resize(nn::Shape{B, P, 3});
  batch.cond.resize(nn::Shape{B, kCvaeCondDim});
  batch.state.resize(size_t(B));
  batch.boxes.resize(size_t(B));
  BodyWorkspace ws = makeWorkspace(model);
  for (int i = 0; i < B; ++i) {
    const SubgoalSample& s = d.subgoals.at(size_t(idx[size_t(i)]));
    const int k = rng ? int(rng->next() % uint64_t(d.pairings)) : 0;
    const Vec3 rest = restPelvis(model, s.beta, ws);
    const BodyVec b = o.world ? bodyVecToWorld(s.body, s.frame, rest) : s.body;
    std::copy_n(b.data(), kBodyVec, batch.body.ptr() + size_t(i) * kBodyVec);
    std::copy_n(s.beta.data(), kBetas, batch.beta.ptr() + size_t(i) * kBetas);
    const Vec3 pelvis = rest + b.segment<3>(0);
    const float h = headingOf<float>(rot6dToMatrix<float>(b.data() + 3));
    cvaeCondition(batch.cond.ptr() + size_t(i) * kCvaeCondDim, pelvis.x(), pelvis.z(), h, s.state);
    batch.state[size_t(i)] = s.state;
    boxesOf(d, s.recipes, k, s.frame, o.world, batch.boxes[size_t(i)]);
    fillPoints(d.subgoalPoints.data() + s.pointOffset[size_t(k)], d.points, P, rng, s.frame.origin, s.frame.headingDeg,
               o.world, batch.points.ptr() + size_t(i) * P * 3);
  }
}

}  // namespace lm
