// Motion files out: JSON (and back), AMASS-style .npz (and back), BVH, GLB (see motion_export.h;
// the JSON schema is docs/motion-json.md).
#include "longmotion/motion_export.h"

#include <Eigen/Cholesky>
#include <array>
#include <cstdio>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <fstream>
#include <sstream>

#include "longmotion/atomic_write.h"
#include "longmotion/rotations.h"

namespace lm {
namespace {

using json = nlohmann::json;

template <class V>
bool finiteVec(const V& v) {
  return v.allFinite();
}

// An encoder's error ("motion: reason" or "GLB ...: reason") re-thrown naming the file.
[[noreturn]] void rethrowFor(const std::string& path, const Error& e) {
  const std::string m = e.what();
  const std::string prefix = "motion: ";
  throw Error(path + ": " + (m.compare(0, prefix.size(), prefix) == 0 ? m.substr(prefix.size()) : m));
}

std::string readWholeFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open file");
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw Error(path + ": read failed");
  return ss.str();
}

}  // namespace

void validateMotion(const Motion& motion, const std::string& what) {
  if (!(motion.fps > 0) || !std::isfinite(motion.fps)) throw Error(what + ": fps must be positive, got " + std::to_string(motion.fps));
  if (motion.frames.empty()) throw Error(what + ": the motion has no frames");
  if (motion.frames.size() > kMaxMotionFrames)
    throw Error(what + ": " + std::to_string(motion.frames.size()) + " frames, more than the limit of " + std::to_string(kMaxMotionFrames));
  if (!finiteVec(motion.beta)) throw Error(what + ": beta has a NaN or infinite value");
  for (size_t f = 0; f < motion.frames.size(); ++f) {
    const BodyParams& p = motion.frames[f];
    const char* bad = !finiteVec(p.t) ? "t" : !finiteVec(p.r) ? "r" : !finiteVec(p.pose) ? "pose" : !finiteVec(p.hands) ? "hands" : nullptr;
    if (bad) throw Error(what + ": frame " + std::to_string(f) + " " + bad + " has a NaN or infinite value");
  }
}

// ================================================================== motion JSON

namespace {

constexpr const char* kJsonFormat = "longmotion.motion";
constexpr int kJsonVersion = 1;

// The double whose shortest decimal text is the float's shortest round-trip text, so the JSON
// holds "0.1" rather than "0.10000000149011612" and reads back to the same float.
double shortDouble(float x) {
  char buf[32];
  for (int digits = 6; digits <= 9; ++digits) {  // (std::to_chars for floats is missing in emscripten's libc++)
    std::snprintf(buf, sizeof buf, "%.*g", digits, double(x));
    const double d = std::strtod(buf, nullptr);
    if (static_cast<float>(d) == x) return d;  // what the reader does: text → double → float
  }
  return double(x);  // exact
}

template <class V>
json floatArray(const V& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(shortDouble(v[i]));
  return a;
}

[[noreturn]] void jfail(const std::string& what, const std::string& reason) { throw Error(what + ": " + reason); }

const json& member(const json& o, const char* key, const std::string& what) {
  auto it = o.find(key);
  if (it == o.end()) jfail(what, std::string("missing \"") + key + "\"");
  return *it;
}

float toFloat(const json& v, const std::string& what, const std::string& field) {
  if (!v.is_number()) jfail(what, field + " must be a number");
  const double d = v.get<double>();
  const float f = static_cast<float>(d);
  if (!std::isfinite(f)) jfail(what, field + " is not a finite float");
  return f;
}

template <int N>
void readVec(const json& v, Eigen::Matrix<float, N, 1>& out, const std::string& what, const std::string& field) {
  if (!v.is_array() || v.size() != size_t(N))
    jfail(what, field + " must be an array of " + std::to_string(N) + " numbers");
  for (int i = 0; i < N; ++i) out[i] = toFloat(v[size_t(i)], what, field);
}

// A per-frame field: an array of F arrays of N numbers.
template <int N, class Set>
void readPerFrame(const json& doc, const char* key, size_t F, const std::string& what, Set set) {
  const json& a = member(doc, key, what);
  if (!a.is_array() || a.size() != F)
    jfail(what, std::string("\"") + key + "\" must be an array of " + std::to_string(F) + " frames");
  Eigen::Matrix<float, N, 1> v;
  for (size_t f = 0; f < F; ++f) {
    readVec<N>(a[f], v, what, std::string(key) + "[" + std::to_string(f) + "]");
    set(f, v);
  }
}

}  // namespace

std::string encodeMotionJson(const MotionDocument& doc) {
  const Motion& m = doc.motion;
  validateMotion(m, "motion");
  if (!doc.metrics.is_object()) throw Error("motion: metrics must be a JSON object");
  for (size_t i = 0; i < doc.subgoalFrames.size(); ++i) {
    const int s = doc.subgoalFrames[i];
    if (s < 0 || s >= m.numFrames()) throw Error("motion: sub-goal frame " + std::to_string(s) + " is out of range");
    if (i > 0 && s <= doc.subgoalFrames[i - 1]) throw Error("motion: sub-goal frames must be ascending");
  }
  json j;
  j["format"] = kJsonFormat;
  j["version"] = kJsonVersion;
  j["fps"] = shortDouble(m.fps);
  j["frames"] = m.numFrames();
  j["body"] = doc.body;
  j["beta"] = floatArray(m.beta);
  j["pose_representation"] = "6d";
  json t = json::array(), r = json::array(), pose = json::array(), hands = json::array();
  for (const BodyParams& p : m.frames) {
    t.push_back(floatArray(p.t));
    r.push_back(floatArray(p.r));
    pose.push_back(floatArray(p.pose));
    hands.push_back(floatArray(p.hands));
  }
  j["t"] = std::move(t);
  j["r"] = std::move(r);
  j["pose"] = std::move(pose);
  j["hands"] = std::move(hands);
  if (!doc.subgoalFrames.empty()) j["subgoal_frames"] = doc.subgoalFrames;
  if (!doc.metrics.empty()) j["metrics"] = doc.metrics;
  return j.dump(1) + "\n";
}

MotionDocument decodeMotionJson(const std::string& text, const std::string& what) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    jfail(what, std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object()) jfail(what, "the top level must be a JSON object");
  const json& fmt = member(j, "format", what);
  if (!fmt.is_string() || fmt.get<std::string>() != kJsonFormat)
    jfail(what, std::string("\"format\" must be \"") + kJsonFormat + "\"");
  const json& ver = member(j, "version", what);
  if (!ver.is_number_integer() || ver.get<long long>() < 1)
    jfail(what, "\"version\" must be a positive integer");
  if (ver.get<long long>() > kJsonVersion)
    jfail(what, "version " + std::to_string(ver.get<long long>()) + " is newer than this reader (" +
                    std::to_string(kJsonVersion) + ")");
  if (auto it = j.find("pose_representation"); it != j.end() && (!it->is_string() || it->get<std::string>() != "6d"))
    jfail(what, "\"pose_representation\" must be \"6d\"");
  MotionDocument d;
  d.motion.fps = toFloat(member(j, "fps", what), what, "fps");
  if (!(d.motion.fps > 0)) jfail(what, "fps must be positive");
  const json& fr = member(j, "frames", what);
  if (!fr.is_number_integer() || fr.get<long long>() < 1 || fr.get<long long>() > 10000000)
    jfail(what, "\"frames\" must be a positive integer");
  const size_t F = size_t(fr.get<long long>());
  if (auto it = j.find("body"); it != j.end()) {
    if (!it->is_string()) jfail(what, "\"body\" must be a string");
    d.body = it->get<std::string>();
  }
  readVec<kBetas>(member(j, "beta", what), d.motion.beta, what, "beta");
  d.motion.frames.assign(F, BodyParams{});
  auto& frames = d.motion.frames;
  readPerFrame<3>(j, "t", F, what, [&](size_t f, const Vec3& v) { frames[f].t = v; });
  readPerFrame<6>(j, "r", F, what, [&](size_t f, const Vec6& v) { frames[f].r = v; });
  readPerFrame<6 * kBodyJoints>(j, "pose", F, what,
                                [&](size_t f, const Eigen::Matrix<float, 6 * kBodyJoints, 1>& v) { frames[f].pose = v; });
  readPerFrame<2 * kHandPca>(j, "hands", F, what,
                             [&](size_t f, const Eigen::Matrix<float, 2 * kHandPca, 1>& v) { frames[f].hands = v; });
  for (BodyParams& p : frames) p.beta = d.motion.beta;
  if (auto it = j.find("subgoal_frames"); it != j.end()) {
    if (!it->is_array()) jfail(what, "\"subgoal_frames\" must be an array of frame indices");
    for (const json& s : *it) {
      if (!s.is_number_integer() || s.get<long long>() < 0 || s.get<long long>() >= (long long)F)
        jfail(what, "\"subgoal_frames\" holds an index outside 0.." + std::to_string(F - 1));
      const int v = int(s.get<long long>());
      if (!d.subgoalFrames.empty() && v <= d.subgoalFrames.back()) jfail(what, "\"subgoal_frames\" must be ascending");
      d.subgoalFrames.push_back(v);
    }
  }
  if (auto it = j.find("metrics"); it != j.end()) {
    if (!it->is_object()) jfail(what, "\"metrics\" must be a JSON object");
    d.metrics = *it;
  }
  return d;
}

void writeMotionJson(const std::string& path, const MotionDocument& doc) {
  std::string text;
  try {
    text = encodeMotionJson(doc);
  } catch (const Error& e) {
    rethrowFor(path, e);
  }
  writeFileAtomically(path, text);
}

MotionDocument readMotionJson(const std::string& path) { return decodeMotionJson(readWholeFile(path), path); }

// ================================================================== AMASS .npz

namespace {

NpyArray npyArray(std::vector<int64_t> shape, std::vector<double> data, const char* dtype = "<f8") {
  NpyArray a;
  a.shape = std::move(shape);
  a.data = std::move(data);
  a.dtype = dtype;
  return a;
}

void putAxisAngle(std::vector<double>& out, size_t at, const Mat3& R) {
  const V3<double> w = matrixToAxisAngle<double>(R.cast<double>());
  for (int k = 0; k < 3; ++k) out[at + size_t(k)] = w[k];
}

uint32_t crc32(const std::string& s) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : s) c = table[(c ^ b) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void put16(std::string& b, uint32_t v) {
  b.push_back(char(v & 0xFF));
  b.push_back(char((v >> 8) & 0xFF));
}
void put32(std::string& b, uint32_t v) {
  put16(b, v & 0xFFFF);
  put16(b, v >> 16);
}

// One .npy (version 1.0) buffer, little-endian float64 or int64 data.
std::string encodeNpy(const NpyArray& a) {
  std::string shape = "(";
  for (size_t i = 0; i < a.shape.size(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape[i]);
  shape += a.shape.size() == 1 ? ",)" : ")";
  std::string h = "{'descr': '" + a.dtype + "', 'fortran_order': False, 'shape': " + shape + ", }";
  const size_t total = 10 + h.size() + 1;
  h += std::string((64 - total % 64) % 64, ' ') + "\n";
  std::string b = "\x93NUMPY";
  b.push_back(char(1));
  b.push_back(char(0));
  put16(b, uint32_t(h.size()));
  b += h;
  const bool isInt = a.dtype == "<i8";
  for (double v : a.data) {
    uint64_t bits;
    if (isInt) {
      const int64_t i = static_cast<int64_t>(v);
      std::memcpy(&bits, &i, 8);
    } else {
      std::memcpy(&bits, &v, 8);
    }
    for (int k = 0; k < 8; ++k) b.push_back(char((bits >> (8 * k)) & 0xFF));
  }
  return b;
}

// A zip archive of stored members (classic 32-bit headers), as numpy.savez writes.
std::string zipStored(const std::vector<std::pair<std::string, std::string>>& members) {
  std::string z, cd;
  for (const auto& [name, data] : members) {
    if (data.size() >= 0xFFFFFFFFull || z.size() >= 0xFFFFFFFFull) throw Error("motion: npz member too large for a classic zip");
    const uint32_t crc = crc32(data), size = uint32_t(data.size()), offset = uint32_t(z.size());
    put32(z, 0x04034b50); put16(z, 20); put16(z, 0); put16(z, 0); put16(z, 0); put16(z, 0x21);
    put32(z, crc); put32(z, size); put32(z, size);
    put16(z, uint32_t(name.size())); put16(z, 0);
    z += name;
    z += data;
    put32(cd, 0x02014b50); put16(cd, 20); put16(cd, 20); put16(cd, 0); put16(cd, 0); put16(cd, 0); put16(cd, 0x21);
    put32(cd, crc); put32(cd, size); put32(cd, size);
    put16(cd, uint32_t(name.size())); put16(cd, 0); put16(cd, 0); put16(cd, 0); put16(cd, 0);
    put32(cd, 0); put32(cd, offset);
    cd += name;
  }
  const uint32_t cdOffset = uint32_t(z.size()), n = uint32_t(members.size());
  z += cd;
  put32(z, 0x06054b50); put16(z, 0); put16(z, 0); put16(z, n); put16(z, n);
  put32(z, uint32_t(cd.size())); put32(z, cdOffset); put16(z, 0);
  return z;
}

const NpyArray& need(const std::map<std::string, NpyArray>& a, const char* key, int64_t F, int64_t cols,
                     const std::string& what) {
  auto it = a.find(key);
  if (it == a.end()) throw Error(what + ": missing array '" + key + "'");
  const NpyArray& x = it->second;
  if (x.shape.size() != 2 || (F >= 0 && x.shape[0] != F) || x.shape[1] != cols)
    throw Error(what + ": '" + key + "' must have shape [" + (F >= 0 ? std::to_string(F) : std::string("F")) + ", " +
                std::to_string(cols) + "]");
  for (double v : x.data)
    if (!std::isfinite(v)) throw Error(what + ": '" + key + "' has a NaN or infinite value");
  return x;
}

}  // namespace

std::map<std::string, NpyArray> motionToAmass(const BodyModel& model, const Motion& motion) {
  validateMotion(motion, "motion");
  const int64_t F = motion.numFrames();
  std::vector<double> trans(size_t(F) * 3), root(size_t(F) * 3), body(size_t(F) * 63), hand(size_t(F) * 90),
      poses(size_t(F) * 165, 0.0);
  BodyWorkspace ws = makeWorkspace(model);
  for (int64_t f = 0; f < F; ++f) {
    const BodyParams& p = motion.frames[size_t(f)];
    localRotations(model, p, ws);
    for (int k = 0; k < 3; ++k) trans[size_t(f) * 3 + size_t(k)] = p.t[k];
    putAxisAngle(root, size_t(f) * 3, ws.localR[0]);
    for (int j = 0; j < kBodyJoints; ++j) putAxisAngle(body, size_t(f) * 63 + size_t(3 * j), ws.localR[size_t(1 + j)]);
    for (int k = 0; k < 2 * kHandJoints; ++k)  // the hand model's axis-angle itself (mean + PCA)
      for (int c = 0; c < 3; ++c) hand[size_t(f) * 90 + size_t(3 * k + c)] = ws.handAxisAngle[size_t(k)][c];
    // poses: root 3 | body 63 | jaw 3 | eyes 6 | hands 90
    double* P = poses.data() + size_t(f) * 165;
    std::copy(root.begin() + f * 3, root.begin() + f * 3 + 3, P);
    std::copy(body.begin() + f * 63, body.begin() + f * 63 + 63, P + 3);
    std::copy(hand.begin() + f * 90, hand.begin() + f * 90 + 90, P + 75);
  }
  std::map<std::string, NpyArray> a;
  a["trans"] = npyArray({F, 3}, std::move(trans));
  a["root_orient"] = npyArray({F, 3}, std::move(root));
  a["pose_body"] = npyArray({F, 63}, std::move(body));
  a["pose_hand"] = npyArray({F, 90}, std::move(hand));
  a["pose_jaw"] = npyArray({F, 3}, std::vector<double>(size_t(F) * 3, 0.0));
  a["pose_eye"] = npyArray({F, 6}, std::vector<double>(size_t(F) * 6, 0.0));
  a["poses"] = npyArray({F, 165}, std::move(poses));
  std::vector<double> betas(kBetas);
  for (int k = 0; k < kBetas; ++k) betas[size_t(k)] = motion.beta[k];
  a["betas"] = npyArray({kBetas}, std::move(betas));
  a["num_betas"] = npyArray({}, {double(kBetas)}, "<i8");
  a["mocap_framerate"] = npyArray({}, {double(motion.fps)});
  a["mocap_frame_rate"] = npyArray({}, {double(motion.fps)});
  return a;
}

std::string encodeAmassNpz(const BodyModel& model, const Motion& motion) {
  std::vector<std::pair<std::string, std::string>> members;
  for (const auto& [key, arr] : motionToAmass(model, motion)) members.emplace_back(key + ".npy", encodeNpy(arr));
  return zipStored(members);
}

void writeAmassNpz(const std::string& path, const BodyModel& model, const Motion& motion) {
  std::string bytes;
  try {
    bytes = encodeAmassNpz(model, motion);
  } catch (const Error& e) {
    rethrowFor(path, e);
  }
  writeFileAtomically(path, bytes);
}

Motion amassToMotion(const std::map<std::string, NpyArray>& arrays, const BodyModel& model, const std::string& what) {
  const NpyArray& trans = need(arrays, "trans", -1, 3, what);
  const int64_t F = trans.shape[0];
  if (F < 1) throw Error(what + ": 'trans' has no frames");
  const NpyArray& root = need(arrays, "root_orient", F, 3, what);
  const NpyArray& body = need(arrays, "pose_body", F, 63, what);
  Motion m;
  auto fps = arrays.find("mocap_framerate");
  if (fps == arrays.end()) fps = arrays.find("mocap_frame_rate");
  if (fps == arrays.end() || fps->second.data.size() != 1) throw Error(what + ": missing scalar 'mocap_framerate'");
  m.fps = float(fps->second.data[0]);
  if (!(m.fps > 0) || !std::isfinite(m.fps)) throw Error(what + ": mocap_framerate must be positive");
  if (auto b = arrays.find("betas"); b != arrays.end()) {
    if (b->second.shape.size() != 1) throw Error(what + ": 'betas' must be one-dimensional");
    for (size_t k = 0; k < b->second.data.size() && k < size_t(kBetas); ++k) m.beta[Eigen::Index(k)] = float(b->second.data[k]);
    if (!m.beta.allFinite()) throw Error(what + ": 'betas' has a NaN or infinite value");
  }
  const NpyArray* hand = arrays.count("pose_hand") ? &need(arrays, "pose_hand", F, 90, what) : nullptr;
  // least squares onto the PCA basis: h = (B Bᵀ)⁻¹ B (ω − mean)
  Eigen::Matrix<float, kHandPca, kHandPca> gl = model.handBasisLeft * model.handBasisLeft.transpose(),
                                           gr = model.handBasisRight * model.handBasisRight.transpose();
  Eigen::LDLT<Eigen::Matrix<float, kHandPca, kHandPca>> sl(gl), sr(gr);
  auto rot6 = [](const double* w) {
    Mat3 R = axisAngleToMatrix<double>(V3<double>(w[0], w[1], w[2])).cast<float>();
    Vec6 x;
    matrixToRot6d<float>(R, x.data());
    return x;
  };
  m.frames.resize(size_t(F));
  for (int64_t f = 0; f < F; ++f) {
    BodyParams& p = m.frames[size_t(f)];
    p.beta = m.beta;
    for (int k = 0; k < 3; ++k) p.t[k] = float(trans.data[size_t(f * 3 + k)]);
    p.r = rot6(root.data.data() + f * 3);
    for (int j = 0; j < kBodyJoints; ++j) p.pose.segment<6>(6 * j) = rot6(body.data.data() + f * 63 + 3 * j);
    if (hand) {
      HandPose l, r;
      for (int k = 0; k < 3 * kHandJoints; ++k) {
        l[k] = float(hand->data[size_t(f * 90 + k)]);
        r[k] = float(hand->data[size_t(f * 90 + 45 + k)]);
      }
      p.hands.head<kHandPca>() = sl.solve(model.handBasisLeft * (l - model.handMeanLeft));
      p.hands.tail<kHandPca>() = sr.solve(model.handBasisRight * (r - model.handMeanRight));
    }
  }
  return m;
}

Motion readAmassNpz(const std::string& path, const BodyModel& model) { return amassToMotion(readNpz(path), model, path); }

// ================================================================== BVH

namespace {

// R = Rz(a)·Ry(b)·Rx(c), degrees.
Eigen::Vector3d eulerZYX(const Mat3d& R) {
  const double sb = std::clamp(-R(2, 0), -1.0, 1.0);
  const double b = std::asin(sb);
  double a, c;
  if (std::abs(std::cos(b)) > 1e-9) {
    a = std::atan2(R(1, 0), R(0, 0));
    c = std::atan2(R(2, 1), R(2, 2));
  } else {  // gimbal lock: put everything into a
    c = 0;
    a = std::atan2(-R(0, 1), R(1, 1));
  }
  const double d = 180.0 / 3.14159265358979323846;
  return Eigen::Vector3d(a * d, b * d, c * d);
}

double unwrapNear(double x, double prev) {
  while (x - prev > 180.0) x -= 360.0;
  while (x - prev < -180.0) x += 360.0;
  return x;
}

}  // namespace

BvhClip motionToBvhClip(const BodyModel& model, const Motion& motion, const BvhExportOptions& options) {
  validateMotion(motion, "motion");
  const double s = options.unitsPerMetre;
  if (!(s > 0) || !std::isfinite(s)) throw Error("motion: BVH unitsPerMetre must be positive");
  BodyWorkspace ws = makeWorkspace(model);
  shapeBody(model, motion.beta, ws);
  const auto J = ws.restJoints;
  std::array<int, kJoints> childCount{};
  for (int j = 1; j < kJoints; ++j) ++childCount[size_t(kJointParents[size_t(j)])];
  BvhClip clip;
  clip.frameTime = 1.0 / double(motion.fps);
  using C = BvhChannel;
  for (int j = 0; j < kJoints; ++j) {
    BvhJoint b;
    b.name = kJointNames[size_t(j)];
    b.parent = kJointParents[size_t(j)];
    const Vec3d bone = b.parent < 0 ? Vec3d::Zero() : Vec3d((J.row(j) - J.row(b.parent)).transpose().cast<double>());
    b.offset = bone * s;
    b.channels = b.parent < 0 ? std::vector<C>{C::Xposition, C::Yposition, C::Zposition, C::Zrotation, C::Yrotation, C::Xrotation}
                              : std::vector<C>{C::Zrotation, C::Yrotation, C::Xrotation};
    b.firstChannel = clip.numChannels;
    clip.numChannels += int(b.channels.size());
    if (childCount[size_t(j)] == 0) {  // leaf: End Site continuing the bone (cosmetic, for viewers)
      b.hasEndSite = true;
      b.endSite = (bone.norm() > 0.01 ? Vec3d(0.8 * bone) : Vec3d(0, 0, 0.02)) * s;
    }
    clip.joints.push_back(b);
  }
  const int F = motion.numFrames();
  clip.frames.resize(F, clip.numChannels);
  std::array<Eigen::Vector3d, kJoints> prev;
  for (int f = 0; f < F; ++f) {
    const BodyParams& p = motion.frames[size_t(f)];
    localRotations(model, p, ws);
    const Vec3d root = (J.row(0).transpose() + p.t).cast<double>() * s;
    for (int k = 0; k < 3; ++k) clip.frames(f, k) = root[k];
    for (int j = 0; j < kJoints; ++j) {
      Eigen::Vector3d e = eulerZYX(ws.localR[size_t(j)].cast<double>());
      if (f > 0)
        for (int k = 0; k < 3; ++k) e[k] = unwrapNear(e[k], prev[size_t(j)][k]);
      prev[size_t(j)] = e;
      const int c0 = clip.joints[size_t(j)].firstChannel + (j == 0 ? 3 : 0);
      for (int k = 0; k < 3; ++k) clip.frames(f, c0 + k) = e[k];  // Z, Y, X
    }
  }
  return clip;
}

std::string encodeMotionBvh(const BodyModel& model, const Motion& motion, const BvhExportOptions& options) {
  return writeBvh(motionToBvhClip(model, motion, options));
}

void writeMotionBvh(const std::string& path, const BodyModel& model, const Motion& motion,
                    const BvhExportOptions& options) {
  std::string text;
  try {
    text = encodeMotionBvh(model, motion, options);
  } catch (const Error& e) {
    rethrowFor(path, e);
  }
  writeFileAtomically(path, text);
}

// ================================================================== GLB

namespace {

Eigen::Vector4f categoryColor(const std::string& c) {
  if (c == "floor") return {0.80f, 0.78f, 0.74f, 1.0f};
  if (c == "wall") return {0.92f, 0.91f, 0.88f, 1.0f};
  if (c == "sofa" || c == "chair" || c == "bench" || c == "stool" || c == "bed") return {0.42f, 0.50f, 0.62f, 1.0f};
  if (c == "table" || c == "desk") return {0.60f, 0.45f, 0.32f, 1.0f};
  return {0.70f, 0.70f, 0.68f, 1.0f};
}

GlbStaticMesh sceneObjectMesh(const Scene& scene, int first, int count, const std::string& name, const std::string& category) {
  GlbStaticMesh g;
  g.name = name;
  g.color = categoryColor(category);
  std::vector<int> remap(size_t(scene.vertices.rows()), -1);
  std::vector<int> used;
  g.faces.resize(count, 3);
  for (int t = 0; t < count; ++t)
    for (int k = 0; k < 3; ++k) {
      const int v = scene.faces(first + t, k);
      if (v < 0 || v >= scene.vertices.rows()) throw Error(scene.source + ": face index out of range");
      if (remap[size_t(v)] < 0) {
        remap[size_t(v)] = int(used.size());
        used.push_back(v);
      }
      g.faces(t, k) = remap[size_t(v)];
    }
  g.positions.resize(Eigen::Index(used.size()), 3);
  for (size_t i = 0; i < used.size(); ++i) g.positions.row(Eigen::Index(i)) = scene.vertices.row(used[i]);
  return g;
}

}  // namespace

GlbContent makeMotionGlb(const BodyModel& model, const Motion& motion, const MotionGlbOptions& options) {
  validateMotion(motion, "motion");
  GlbContent c;
  c.bodies.push_back(makeGlbBody(model, motion.beta, motion.frames, motion.fps, options.bodyName));
  if (options.scene) {
    const Scene& s = *options.scene;
    if (s.objects.empty()) {
      if (s.triangles() > 0) c.meshes.push_back(sceneObjectMesh(s, 0, s.triangles(), "scene", ""));
    } else {
      for (size_t o = 0; o < s.objects.size(); ++o) {
        const SceneObject& obj = s.objects[o];
        if (obj.triangleCount <= 0) continue;
        if (obj.firstTriangle < 0 || obj.firstTriangle + obj.triangleCount > s.triangles())
          throw Error(s.source + ": object " + obj.name + " has a triangle range outside the scene");
        const std::string name = obj.name.empty() ? "object_" + std::to_string(o) : obj.name;
        c.meshes.push_back(sceneObjectMesh(s, obj.firstTriangle, obj.triangleCount, name, obj.category));
      }
    }
  }
  std::vector<BodyParams> subgoals;
  for (int f : options.subgoalFrames) {
    if (f < 0 || f >= motion.numFrames()) throw Error("motion: sub-goal frame " + std::to_string(f) + " is out of range");
    subgoals.push_back(motion.frames[size_t(f)]);
  }
  subgoals.insert(subgoals.end(), options.subgoalBodies.begin(), options.subgoalBodies.end());
  BodyWorkspace ws = makeWorkspace(model);
  for (size_t k = 0; k < subgoals.size(); ++k) {
    BodyParams p = subgoals[k];
    p.beta = motion.beta;
    if (!p.t.allFinite() || !p.r.allFinite() || !p.pose.allFinite() || !p.hands.allFinite())
      throw Error("motion: sub-goal body " + std::to_string(k) + " has a NaN or infinite value");
    bodyForward(model, p, ws);
    GlbStaticMesh g;
    g.name = "subgoal_" + std::to_string(k);
    g.positions = ws.vertices;
    g.faces = model.faces;
    g.color = options.subgoalColor;
    c.meshes.push_back(std::move(g));
  }
  return c;
}

void writeMotionGlb(const std::string& path, const BodyModel& model, const Motion& motion,
                    const MotionGlbOptions& options) {
  std::string bytes;
  try {
    bytes = encodeGlb(makeMotionGlb(model, motion, options));
  } catch (const Error& e) {
    rethrowFor(path, e);
  }
  writeFileAtomically(path, bytes);
}

}  // namespace lm
