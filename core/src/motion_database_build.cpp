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

TransitionClip makeTransition(TransitionKind kind, const std::string& name, const Motion& m, const std::vector<Points>& joints,
                              const PosePrior& prior, float H, int a, int b, int seatedFrame) {
  TransitionClip t;
  t.kind = kind;
  t.name = name + (kind == TransitionKind::SitDown ? " sit-down @" : " stand-up @") + std::to_string(a);
  t.frames = b - a;
  const Vec3 Ps = joints[size_t(seatedFrame)].row(0).transpose();
  const float hs = headingOf<float>(rot6dToMatrix<float>(m.frames[size_t(seatedFrame)].r.data()));
  t.seatedHeight = Ps.y() / H;
  for (int f = a; f < b; ++f) {
    const Vec3 P = joints[size_t(f)].row(0).transpose();
    const Vec3 d = local(Vec3(P.x() - Ps.x(), 0.f, P.z() - Ps.z()), hs) / H;
    float row[kTransitionFrame];
    row[0] = d.x(), row[1] = d.z(), row[2] = P.y() / H;
    matrixToRot6d<float>(Mat3(rotationY<float>(-hs) * rot6dToMatrix<float>(m.frames[size_t(f)].r.data())), row + 3);
    const Eigen::Matrix<float, kPoseLatent, 1> z = prior.encodeMean(m.frames[size_t(f)].pose);
    std::copy_n(z.data(), kPoseLatent, row + 9);
    t.data.insert(t.data.end(), row, row + kTransitionFrame);
  }
  return t;
}

}  // namespace

std::vector<NamedMotion> standingPieces(const BodyModel& model, const NamedMotion& clip) {
  const Motion& m = clip.motion;
  BodyWorkspace ws = makeWorkspace(model);
  const float H = restPelvis(model, m.beta, ws).y();
  const std::vector<Points> joints = poseMotion(model, m, false).joints;
  std::vector<NamedMotion> out;
  const int n = m.numFrames();
  for (int f = 0; f < n;) {
    if (joints[size_t(f)](0, 1) < 0.95f * H) { ++f; continue; }
    int e = f;
    while (e + 1 < n && joints[size_t(e + 1)](0, 1) >= 0.95f * H) ++e;
    // the frames next to a sit-down or stand-up already lean into it: 20 are left out there
    const int a = f > 0 ? f + 20 : f, b = e < n - 1 ? e - 20 : e;
    if (b - a + 1 >= 30) {
      NamedMotion piece{clip.name + " standing @" + std::to_string(a), m};
      piece.motion.frames.assign(m.frames.begin() + a, m.frames.begin() + b + 1);
      out.push_back(std::move(piece));
    }
    f = e + 1;
  }
  return out;
}

std::vector<TransitionClip> findTransitions(const BodyModel& model, const PosePrior& prior, const NamedMotion& clip) {
  const Motion& m = clip.motion;
  if (std::abs(m.fps - 30.f) > 1e-3f) throw Error("motion database: clip " + clip.name + " is not at 30 fps");
  BodyWorkspace ws = makeWorkspace(model);
  const float H = restPelvis(model, m.beta, ws).y();
  const std::vector<Points> joints = poseMotion(model, m, false).joints;
  const int n = m.numFrames();
  std::vector<float> h(static_cast<size_t>(n));
  for (int f = 0; f < n; ++f) h[size_t(f)] = joints[size_t(f)](0, 1) / H;
  std::vector<TransitionClip> out;
  for (int f = 0; f < n;) {
    if (h[size_t(f)] >= 0.82f) { ++f; continue; }
    int e = f;
    while (e + 1 < n && h[size_t(e + 1)] < 0.82f) ++e;
    if (e - f + 1 >= 20) {
      // sit-down: standing before the run, settled after its start
      int stand = f;
      while (stand > 0 && h[size_t(stand)] < 0.95f) --stand;
      int settle = f;
      for (; settle + 15 < e; ++settle) {
        float lo = h[size_t(settle)];
        for (int k = settle; k <= settle + 15; ++k) lo = std::min(lo, h[size_t(k)]);
        if (h[size_t(settle)] - lo < 0.01f) break;
      }
      const int a = stand - 10, b = std::min(e, settle + 10) + 1;
      if (a >= 0 && h[size_t(stand)] >= 0.95f && b - a >= 20)
        out.push_back(makeTransition(TransitionKind::SitDown, clip.name, m, joints, prior, H, a, b, b - 1));
      // stand-up: from late in the seated run to standing after it
      int up = e + 1;
      while (up < n && h[size_t(up)] < 0.95f) ++up;
      const int a2 = std::max(f, e - 30), b2 = up + 11;
      if (up < n && b2 <= n && b2 - a2 >= 20)
        out.push_back(makeTransition(TransitionKind::StandUp, clip.name, m, joints, prior, H, a2, b2, a2));
    }
    f = e + 1;
  }
  return out;
}

MotionDatabase motionDatabaseFromMotions(const BodyModel& model, const PosePrior& prior, const std::vector<NamedMotion>& clips,
                                         const std::vector<NamedMotion>& sitClips) {
  MotionDatabase db;
  db.clipStart = {0};
  std::vector<float> raw;
  BodyWorkspace ws = makeWorkspace(model);
  std::vector<NamedMotion> all = clips;
  for (const NamedMotion& c : sitClips) {
    const std::vector<NamedMotion> p = standingPieces(model, c);
    all.insert(all.end(), p.begin(), p.end());
  }
  for (const NamedMotion& c : all) {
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
  for (const NamedMotion& c : sitClips) {
    const std::vector<TransitionClip> t = findTransitions(model, prior, c);
    db.transitions.insert(db.transitions.end(), t.begin(), t.end());
  }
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
  auto has = [](const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); };
  std::vector<MocapClipInfo> use, sits;
  for (const MocapClipInfo& c : listMocap(o.dataDir)) {
    if (c.split != Split::Train) continue;
    if (has(o.categories, c.category)) use.push_back(c);
    else if (has(o.transitionCategories, c.category)) sits.push_back(c);
  }
  if (o.limit > 0 && int(use.size()) > o.limit) use.resize(size_t(o.limit));
  if (o.limit > 0 && int(sits.size()) > o.limit) sits.resize(size_t(o.limit));
  if (use.empty()) throw Error(o.dataDir + ": no training clip of the requested categories in mocap/cmu");
  std::vector<NamedMotion> clips, sitClips;
  const int total = int(use.size() + sits.size());
  for (size_t i = 0; i < use.size() + sits.size(); ++i) {
    const MocapClipInfo& c = i < use.size() ? use[i] : sits[i - use.size()];
    std::vector<NamedMotion>& to = i < use.size() ? clips : sitClips;
    const Motion m = retargetBvh(loadBvh(c.path), model, RetargetOptions{}, nullptr, c.file);
    to.push_back({c.file, m});
    if (o.mirror) to.push_back({c.file + " (mirrored)", mirrorMotion(m)});
    if (progress) progress(int(i + 1), total);
  }
  return motionDatabaseFromMotions(model, prior, clips, sitClips);
}

}  // namespace lm
