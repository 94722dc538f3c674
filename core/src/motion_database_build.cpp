// Building the motion-matching database. Contract in motion_database_build.h.
#include "longmotion/motion_database_build.h"

#include <algorithm>
#include <cmath>

#include "longmotion/bvh.h"
#include "longmotion/metrics.h"
#include "longmotion/mocap_corpus.h"
#include "longmotion/rotations.h"
#include "longmotion/training_data.h"

namespace lm {

namespace {

constexpr int kMaxClipFrames = 2047;
constexpr int kSearchTail = 15;
// feature groups: [begin, end) and weight
struct Group { int begin, end; float weight; };
constexpr Group kGroups[] = {{0, 6, 1.0f}, {6, 12, 1.5f}, {12, 18, 0.75f}, {18, 24, 1.0f}, {24, 27, 1.0f}};

Vec3 local(const Vec3& v, float heading) { return rotationY<float>(-heading) * v; }

// Raw features and playback data of one clip piece [a, b) of a posed motion.
void addPiece(const Motion& m, const std::vector<Points>& joints, const PosePrior& prior, float H, int a, int b,
              std::vector<float>& data, std::vector<float>& feats) {
  auto pelvis = [&](int f) { return Vec3(joints[size_t(f)].row(0).transpose()); };
  auto joint = [&](int f, int j) { return Vec3(joints[size_t(f)].row(j).transpose()); };
  auto headingAt = [&](int f) { return headingOf<float>(rot6dToMatrix<float>(m.frames[size_t(f)].r.data())); };
  for (int f = a; f < b; ++f) {
    const float h = headingAt(f);
    const Mat3 R = rot6dToMatrix<float>(m.frames[size_t(f)].r.data());
    const Vec3 P = pelvis(f), floorP(P.x(), 0.f, P.z());
    float row[kMatchFrame];
    row[0] = P.y() / H;
    matrixToRot6d<float>(Mat3(rotationY<float>(-h) * R), row + 1);
    const Eigen::Matrix<float, kPoseLatent, 1> z = prior.encodeMean(m.frames[size_t(f)].pose);
    std::copy_n(z.data(), kPoseLatent, row + 7);
    const int fn = f + 1 < b ? f + 1 : f, fp = f + 1 < b ? f : std::max(a, f - 1);
    const Vec3 d = local(pelvis(fn) - pelvis(fp), h) / H;
    row[7 + kPoseLatent] = d.x(), row[8 + kPoseLatent] = d.z();
    float dh = headingAt(fn) - headingAt(fp);
    while (dh > float(M_PI)) dh -= float(2 * M_PI);
    while (dh < -float(M_PI)) dh += float(2 * M_PI);
    row[9 + kPoseLatent] = dh;
    data.insert(data.end(), row, row + kMatchFrame);

    float x[kMatchFeatures];
    for (size_t j = 0; j < kMatchTrajectoryFrames.size(); ++j) {
      const int g = std::min(b - 1, f + kMatchTrajectoryFrames[j]);
      const Vec3 dp = local(pelvis(g) - P, h) / H;
      const float hg = headingAt(g);
      const Vec3 dir = local(Vec3(std::sin(hg), 0.f, std::cos(hg)), h);
      x[2 * j] = dp.x(), x[2 * j + 1] = dp.z();
      x[6 + 2 * j] = dir.x(), x[6 + 2 * j + 1] = dir.z();
    }
    const int f1 = std::min(b - 1, f + 1), f0 = std::max(a, f - 1);
    const float dt = float(f1 - f0) / m.fps;
    for (int k = 0; k < 2; ++k) {
      const Vec3 p = local(joint(f, 7 + k) - floorP, h) / H;
      const Vec3 v = dt > 0 ? Vec3(local(joint(f1, 7 + k) - joint(f0, 7 + k), h) / (H * dt)) : Vec3::Zero();
      for (int c = 0; c < 3; ++c) x[12 + 3 * k + c] = p[c], x[18 + 3 * k + c] = v[c];
    }
    const Vec3 v = dt > 0 ? Vec3(local(pelvis(f1) - pelvis(f0), h) / (H * dt)) : Vec3::Zero();
    for (int c = 0; c < 3; ++c) x[24 + c] = v[c];
    feats.insert(feats.end(), x, x + kMatchFeatures);
  }
}

}  // namespace

MotionDatabase motionDatabaseFromMotions(const BodyModel& model, const PosePrior& prior, const std::vector<NamedMotion>& clips) {
  MotionDatabase db;
  db.clipStart = {0};
  std::vector<float> raw;
  BodyWorkspace ws = makeWorkspace(model);
  for (const NamedMotion& c : clips) {
    if (std::abs(c.motion.fps - 30.f) > 1e-3f) throw Error("motion database: clip " + c.name + " is not at 30 fps");
    const int n = c.motion.numFrames();
    if (n < 20) continue;
    const float H = restPelvis(model, c.motion.beta, ws).y();
    const std::vector<Points> joints = poseMotion(model, c.motion, false).joints;
    for (int a = 0; a < n; a += kMaxClipFrames) {
      const int b = std::min(n, a + kMaxClipFrames);
      if (b - a < 20) break;
      addPiece(c.motion, joints, prior, H, a, b, db.data, raw);
      for (int f = a; f < b; ++f) db.searchable.push_back(b - f > kSearchTail ? 1 : 0);
      db.clipStart.push_back(db.clipStart.back() + (b - a));
      db.clipNames.push_back(a == 0 ? c.name : c.name + " @" + std::to_string(a));
    }
  }
  db.frames = db.clipStart.back();
  if (db.frames == 0) throw Error("motion database: no clip of 20 frames or more");
  db.featureMean.assign(kMatchFeatures, 0.f);
  db.featureScale.assign(kMatchFeatures, 1.f);
  for (const Group& g : kGroups) {
    double var = 0;
    for (int k = g.begin; k < g.end; ++k) {
      double s = 0, s2 = 0;
      for (int f = 0; f < db.frames; ++f) s += raw[size_t(f) * kMatchFeatures + size_t(k)];
      const double mean = s / db.frames;
      for (int f = 0; f < db.frames; ++f) {
        const double d = raw[size_t(f) * kMatchFeatures + size_t(k)] - mean;
        s2 += d * d;
      }
      db.featureMean[size_t(k)] = float(mean);
      var += s2 / db.frames;
    }
    const float sd = float(std::sqrt(std::max(1e-8, var / (g.end - g.begin))));
    for (int k = g.begin; k < g.end; ++k) db.featureScale[size_t(k)] = sd / g.weight;
  }
  db.features.resize(raw.size());
  for (int f = 0; f < db.frames; ++f)
    for (int k = 0; k < kMatchFeatures; ++k)
      db.features[size_t(f) * kMatchFeatures + size_t(k)] =
          (raw[size_t(f) * kMatchFeatures + size_t(k)] - db.featureMean[size_t(k)]) / db.featureScale[size_t(k)];
  return db;
}

MotionDatabase buildMotionDatabase(const BodyModel& model, const PosePrior& prior, const MotionDatabaseBuildOptions& o,
                                   const std::function<void(int, int)>& progress) {
  std::vector<MocapClipInfo> use;
  for (const MocapClipInfo& c : listMocap(o.dataDir))
    if (c.split == Split::Train && std::find(o.categories.begin(), o.categories.end(), c.category) != o.categories.end())
      use.push_back(c);
  if (o.limit > 0 && int(use.size()) > o.limit) use.resize(size_t(o.limit));
  if (use.empty()) throw Error(o.dataDir + ": no training clip of the requested categories in mocap/cmu");
  std::vector<NamedMotion> clips;
  for (size_t i = 0; i < use.size(); ++i) {
    const Motion m = retargetBvh(loadBvh(use[i].path), model, RetargetOptions{}, nullptr, use[i].file);
    clips.push_back({use[i].file, m});
    if (o.mirror) clips.push_back({use[i].file + " (mirrored)", mirrorMotion(m)});
    if (progress) progress(int(i + 1), int(use.size()));
  }
  return motionDatabaseFromMotions(model, prior, clips);
}

}  // namespace lm
