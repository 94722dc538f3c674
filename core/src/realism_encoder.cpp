// The realism encoder and the Fréchet distance (see realism_encoder.h).
#include "longmotion/realism_encoder.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "longmotion/bvh.h"
#include "longmotion/metrics.h"
#include "longmotion/nn/ops.h"
#include "longmotion/portable_math.h"

namespace lm {

namespace {

using nn::Var;
constexpr float kSlope = 0.2f;
constexpr const char* kFormat = "longmotion-realism-encoder-1";
constexpr int kEncChannels[3] = {64, 128, 128};
constexpr int kDecFrames = 8;          // decoder's first temporal resolution
constexpr int kDecChannels = 128;
constexpr int kUpChannels[3] = {128, 128, 64};  // after each ×2 upsampling: 16, 32, 64 frames
constexpr int kBatch = 256;            // windows per tape in encode()

[[noreturn]] void failWindows(const std::string& reason) { throw Error("realism windows: " + reason); }

// Strided temporal convolution, kernel 5, stride 2, zero padding 2 (and 1 more at the end for an
// odd length): x [B, T, C] → [B, ⌈T/2⌉, out]. Pairs of padded frames become one row (reshape),
// so output frame k's taps 2k−2 … 2k+2 are pairs k, k+1 and the first half of pair k+2.
Var conv5s2(nn::Tape& t, Var x, const nn::Linear& l) {
  const nn::Shape s = x.shape();
  const int B = s[0], T = s[1], C = s[2];
  const int To = (T + 1) / 2;
  Var p = nn::concat({t.constant(nn::Tensor::zeros(nn::Shape{B, 2, C})), x,
                      t.constant(nn::Tensor::zeros(nn::Shape{B, 2 + (T % 2), C}))}, 1);
  Var q = nn::reshape(p, nn::Shape{B, To + 2, 2 * C});
  Var taps = nn::concat({nn::slice(q, 1, 0, To), nn::slice(q, 1, 1, To), nn::slice(nn::slice(q, 1, 2, To), 2, 0, C)}, 2);
  return nn::leakyRelu(l(t, taps), kSlope);
}

// y[:, k] = x[:, k + o], zero outside [0, T).
Var shiftTime(nn::Tape& t, Var x, int o) {
  const nn::Shape s = x.shape();
  const int B = s[0], T = s[1], C = s[2];
  Var z = t.constant(nn::Tensor::zeros(nn::Shape{B, 1, C}));
  if (o > 0) return nn::concat({nn::slice(x, 1, 1, T - 1), z}, 1);
  return nn::concat({z, nn::slice(x, 1, 0, T - 1)}, 1);
}

// Transposed convolution kernel 2 stride 2 (each frame → two frames), then a residual kernel-3
// convolution: [B, T, C] → [B, 2T, out].
Var upsample(nn::Tape& t, Var x, const nn::Linear& up, const nn::Linear& refine, int out) {
  const nn::Shape s = x.shape();
  Var h = nn::leakyRelu(nn::reshape(up(t, x), nn::Shape{s[0], 2 * s[1], out}), kSlope);
  Var taps = nn::concat({shiftTime(t, h, -1), h, shiftTime(t, h, 1)}, 2);
  return nn::add(h, nn::leakyRelu(refine(t, taps), kSlope));
}

// Resamples a sequence to 30 fps by linear interpolation (frames at k / 30 s).
std::vector<Points> resampleTo30(const std::vector<Points>& in, float fps) {
  const double dur = double(in.size() - 1) / fps;
  const int n = int(std::floor(dur * kRealismFps + 1e-9)) + 1;
  std::vector<Points> out(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double src = k * double(fps) / kRealismFps;
    const int i0 = std::min(int(std::floor(src)), int(in.size()) - 1);
    const int i1 = std::min(i0 + 1, int(in.size()) - 1);
    const float w = float(src - i0);
    out[size_t(k)] = in[size_t(i0)] * (1.0f - w) + in[size_t(i1)] * w;
  }
  return out;
}

}  // namespace

// ------------------------------------------------------------------ windows

std::vector<RealismWindow> realismWindows(const std::vector<Points>& joints, float fps, float floorY, int stride) {
  if (!(fps > 0.0f && fps <= 1000.0f)) failWindows("fps must be in (0, 1000], got " + std::to_string(fps));
  if (stride < 1) failWindows("stride must be >= 1, got " + std::to_string(stride));
  if (!std::isfinite(floorY)) failWindows("floorY is not finite");
  if (joints.empty()) return {};
  const Eigen::Index rows = joints[0].rows();
  for (size_t f = 0; f < joints.size(); ++f) {
    if (joints[f].rows() < kRealismJoints)
      failWindows("frame " + std::to_string(f) + " has " + std::to_string(joints[f].rows()) + " joints, needs >= 22");
    if (joints[f].rows() != rows)
      failWindows("frame " + std::to_string(f) + " has " + std::to_string(joints[f].rows()) + " joints, frame 0 " + std::to_string(rows));
    if (!joints[f].topRows(kRealismJoints).allFinite()) failWindows("frame " + std::to_string(f) + " has a NaN or infinite joint");
  }
  const bool same = std::abs(fps - kRealismFps) < 1e-4f;
  const std::vector<Points> resampled = same ? std::vector<Points>() : resampleTo30(joints, fps);
  const std::vector<Points>& seq = same ? joints : resampled;
  std::vector<RealismWindow> out;
  for (size_t s = 0; s + kRealismFrames <= seq.size(); s += size_t(stride)) {
    const Points& f0 = seq[s];
    // heading from the hip axis: forward = (left_hip − right_hip) × up
    const Vec3 a = f0.row(1) - f0.row(2);
    const double fx = -a.z(), fz = a.x();
    const double th = (fx * fx + fz * fz) > 1e-16 ? pm::atan2(fx, fz) : 0.0;
    const float c = float(pm::cos(th)), sn = float(pm::sin(th));
    const float ox = f0(0, 0), oz = f0(0, 2);
    RealismWindow w;
    for (int k = 0; k < kRealismFrames; ++k) {
      const Points& p = seq[s + size_t(k)];
      for (int j = 0; j < kRealismJoints; ++j) {
        const float dx = p(j, 0) - ox, dz = p(j, 2) - oz;
        w.joints(k, 3 * j + 0) = c * dx - sn * dz;
        w.joints(k, 3 * j + 1) = p(j, 1) - floorY;
        w.joints(k, 3 * j + 2) = sn * dx + c * dz;
      }
    }
    out.push_back(w);
  }
  return out;
}

Eigen::Matrix<float, kRealismFrames, kRealismFrameDim, Eigen::RowMajor> realismFrameFeatures(const RealismWindow& w) {
  Eigen::Matrix<float, kRealismFrames, kRealismFrameDim, Eigen::RowMajor> f;
  f.leftCols<kRealismPosDim>() = w.joints;
  for (int k = 1; k < kRealismFrames; ++k)
    f.block<1, kRealismPosDim>(k, kRealismPosDim) = (w.joints.row(k) - w.joints.row(k - 1)) * kRealismFps;
  f.block<1, kRealismPosDim>(0, kRealismPosDim) = f.block<1, kRealismPosDim>(1, kRealismPosDim);
  return f;
}

// ------------------------------------------------------------------ encoder

RealismEncoder::RealismEncoder(uint64_t seed) {
  nn::Rng rng(seed);
  mean_ = &params_.add("realism.norm_mean", nn::Shape{kRealismFrameDim});
  std_ = &params_.add("realism.norm_std", nn::Shape{kRealismFrameDim});
  std_->value.data.setOnes();
  mean_->trainable = std_->trainable = false;
  int in = kRealismFrameDim;
  for (int k = 0; k < 3; ++k) {
    enc_.emplace_back(params_, "realism.enc" + std::to_string(k + 1), 5 * in, kEncChannels[k], rng);
    in = kEncChannels[k];
  }
  fc_ = nn::Linear(params_, "realism.fc", in, kRealismFeatureDim, rng);
  decIn_ = nn::Linear(params_, "realism.dec_in", kRealismFeatureDim, kDecFrames * kDecChannels, rng);
  in = kDecChannels;
  for (int k = 0; k < 3; ++k) {
    up_.emplace_back(params_, "realism.dec_up" + std::to_string(k + 1), in, 2 * kUpChannels[k], rng);
    refine_.emplace_back(params_, "realism.dec_conv" + std::to_string(k + 1), 3 * kUpChannels[k], kUpChannels[k], rng);
    in = kUpChannels[k];
  }
  decOut_ = nn::Linear(params_, "realism.dec_out", in, kRealismFrameDim, rng);
  cls_ = nn::Linear(params_, "realism.cls", kRealismFeatureDim, 1, rng);
}

void RealismEncoder::load(const std::string& path) {
  std::map<std::string, std::string> meta;
  const auto tensors = nn::loadSafetensors(path, &meta);
  if (meta["format"] != kFormat) throw Error(path + ": not a realism encoder file (metadata format '" + meta["format"] + "')");
  nn::assignParams(params_, tensors, path);
}

void RealismEncoder::loadBytes(const std::string& bytes, const std::string& source) {
  std::map<std::string, std::string> meta;
  const auto tensors = nn::decodeSafetensors(bytes, source, &meta);
  if (meta["format"] != kFormat) throw Error(source + ": not a realism encoder file (metadata format '" + meta["format"] + "')");
  nn::assignParams(params_, tensors, source);
}

void RealismEncoder::save(const std::string& path, nn::Dtype dtype, const std::map<std::string, std::string>& metadata) const {
  std::map<std::string, std::string> meta = metadata;
  meta["format"] = kFormat;
  nn::saveParams(params_, path, dtype, meta);
}

void RealismEncoder::setNormalization(const std::vector<RealismWindow>& windows) {
  if (windows.empty()) throw Error("realism encoder: normalization needs at least one window");
  Eigen::ArrayXd s = Eigen::ArrayXd::Zero(kRealismFrameDim), s2 = Eigen::ArrayXd::Zero(kRealismFrameDim);
  for (const auto& w : windows) {
    const Eigen::MatrixXd f = realismFrameFeatures(w).cast<double>();
    s += f.colwise().sum().transpose().array();
    s2 += f.array().square().colwise().sum().transpose();
  }
  const double n = double(windows.size()) * kRealismFrames;
  const Eigen::ArrayXd mu = s / n;
  const Eigen::ArrayXd sd = (s2 / n - mu.square()).max(0.0).sqrt().max(1e-3);
  for (int c = 0; c < kRealismFrameDim; ++c) {
    mean_->value.ptr()[c] = float(mu[c]);
    std_->value.ptr()[c] = float(sd[c]);
  }
}

nn::Tensor RealismEncoder::batchInput(const std::vector<RealismWindow>& windows, const int* indices, int count) const {
  nn::Tensor x(nn::Shape{count, kRealismFrames, kRealismFrameDim});
  const Eigen::Map<const Eigen::RowVectorXf> mu(mean_->value.ptr(), kRealismFrameDim);
  const Eigen::RowVectorXf inv = Eigen::Map<const Eigen::RowVectorXf>(std_->value.ptr(), kRealismFrameDim).cwiseInverse();
  for (int b = 0; b < count; ++b) {
    const auto f = realismFrameFeatures(windows.at(size_t(indices[b])));
    Eigen::Map<Eigen::Matrix<float, kRealismFrames, kRealismFrameDim, Eigen::RowMajor>> dst(
        x.ptr() + size_t(b) * kRealismFrames * kRealismFrameDim);
    for (int k = 0; k < kRealismFrames; ++k) dst.row(k) = (f.row(k) - mu).cwiseProduct(inv);
  }
  return x;
}

nn::Var RealismEncoder::encode(nn::Tape& t, nn::Var x) const {
  Var h = x;
  for (const auto& l : enc_) h = conv5s2(t, h, l);
  return fc_(t, nn::mean(h, 1));
}

nn::Var RealismEncoder::decode(nn::Tape& t, nn::Var z) const {
  const int B = z.shape()[0];
  Var h = nn::leakyRelu(nn::reshape(decIn_(t, z), nn::Shape{B, kDecFrames, kDecChannels}), kSlope);
  for (size_t k = 0; k < up_.size(); ++k) h = upsample(t, h, up_[k], refine_[k], kUpChannels[k]);
  const int T = h.shape()[1];
  return decOut_(t, nn::slice(h, 1, (T - kRealismFrames) / 2, kRealismFrames));
}

nn::Var RealismEncoder::realismLogit(nn::Tape& t, nn::Var z) const { return cls_(t, z); }

void corruptRealismWindow(RealismWindow& w, RealismCorruption kind, nn::Rng& rng) {
  switch (kind) {
    case RealismCorruption::FootDrift: {
      const float speed = rng.uniform(0.05f, 0.5f), dir = rng.uniform(0.0f, float(2.0 * M_PI));
      const float vx = speed * float(pm::sin(dir)) / kRealismFps, vz = speed * float(pm::cos(dir)) / kRealismFps;
      const int which = int(rng.next() % 3);  // 0 left, 1 right, 2 both
      for (int k = 0; k < kRealismFrames; ++k)
        for (int j : {7, 8, 10, 11}) {
          const bool left = j == 7 || j == 10;
          if (which == 2 || (which == 0) == left) w.joints(k, 3 * j) += vx * k, w.joints(k, 3 * j + 2) += vz * k;
        }
      break;
    }
    case RealismCorruption::Jitter: {
      const float sigma = rng.uniform(0.005f, 0.03f);
      for (int k = 0; k < kRealismFrames; ++k)
        for (int c = 0; c < kRealismPosDim; ++c) w.joints(k, c) += sigma * rng.normal();
      break;
    }
    case RealismCorruption::Float: {
      const float h = rng.uniform(0.03f, 0.2f) * (rng.uniform() < 0.5f ? -1.0f : 1.0f);
      for (int k = 0; k < kRealismFrames; ++k)
        for (int j = 0; j < kRealismJoints; ++j) w.joints(k, 3 * j + 1) += h;
      break;
    }
  }
}

Eigen::MatrixXd RealismEncoder::encode(const std::vector<RealismWindow>& windows) const {
  Eigen::MatrixXd out(Eigen::Index(windows.size()), kRealismFeatureDim);
  std::vector<int> idx(windows.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = int(i);
  nn::Tape t;
  for (size_t b0 = 0; b0 < windows.size(); b0 += kBatch) {
    const int n = int(std::min<size_t>(kBatch, windows.size() - b0));
    t.clear();
    Var z = encode(t, t.constant(batchInput(windows, idx.data() + b0, n)));
    for (int i = 0; i < n; ++i)
      for (int c = 0; c < kRealismFeatureDim; ++c) out(Eigen::Index(b0) + i, c) = z.value().ptr()[i * kRealismFeatureDim + c];
  }
  return out;
}

Eigen::MatrixXd realismFeatures(const RealismEncoder& encoder, const std::vector<std::vector<Points>>& jointSeqs, float fps,
                                float floorY, int stride) {
  std::vector<RealismWindow> all;
  for (const auto& s : jointSeqs) {
    auto w = realismWindows(s, fps, floorY, stride);
    all.insert(all.end(), w.begin(), w.end());
  }
  return encoder.encode(all);
}

Eigen::MatrixXd realismFeatures(const RealismEncoder& encoder, const BodyModel& model, const std::vector<Motion>& motions,
                                float floorY, int stride) {
  std::vector<RealismWindow> all;
  for (const auto& m : motions) {
    auto w = realismWindows(poseMotion(model, m, false).joints, m.fps, floorY, stride);
    all.insert(all.end(), w.begin(), w.end());
  }
  return encoder.encode(all);
}

// ------------------------------------------------------------------ Fréchet distance

double frechetDistance(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  auto fail = [](const std::string& r) { throw Error("frechet distance: " + r); };
  if (A.rows() < 2 || B.rows() < 2)
    fail("needs >= 2 rows in each set, got " + std::to_string(A.rows()) + " and " + std::to_string(B.rows()));
  if (A.cols() != B.cols()) fail("sets have " + std::to_string(A.cols()) + " and " + std::to_string(B.cols()) + " columns");
  if (A.cols() == 0) fail("no columns");
  if (!A.allFinite() || !B.allFinite()) fail("a feature is NaN or infinite");
  auto stats = [](const Eigen::MatrixXd& X, Eigen::RowVectorXd& mu, Eigen::MatrixXd& cov) {
    mu = X.colwise().mean();
    const Eigen::MatrixXd C = X.rowwise() - mu;
    cov = (C.transpose() * C) / double(X.rows() - 1);
  };
  Eigen::RowVectorXd ma, mb;
  Eigen::MatrixXd Sa, Sb;
  stats(A, ma, Sa);
  stats(B, mb, Sb);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ea(Sa);
  const Eigen::VectorXd la = ea.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  const Eigen::MatrixXd sqrtA = ea.eigenvectors() * la.asDiagonal() * ea.eigenvectors().transpose();
  Eigen::MatrixXd M = sqrtA * Sb * sqrtA;
  M = 0.5 * (M + M.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> em(M, Eigen::EigenvaluesOnly);
  const double trSqrt = em.eigenvalues().cwiseMax(0.0).cwiseSqrt().sum();
  const double d = (ma - mb).squaredNorm() + Sa.trace() + Sb.trace() - 2.0 * trSqrt;
  return std::max(0.0, d);
}

// ------------------------------------------------------------------ captured data, corruptions, reference

std::vector<CapturedJoints> capturedJoints(const std::string& dataDir, Split split, const BodyModel& model, bool mirror, int limit) {
  std::vector<CapturedJoints> out;
  int n = 0;
  for (const auto& c : listMocap(dataDir)) {
    if (c.split != split) continue;
    if (limit > 0 && n >= limit) break;
    ++n;
    const Motion m = retargetBvh(loadBvh(c.path), model, RetargetOptions{}, nullptr, c.path);
    out.push_back({c.file, poseMotion(model, m, false).joints});
    if (mirror) out.push_back({c.file + " (mirrored)", poseMotion(model, mirrorMotion(m), false).joints});
  }
  return out;
}

std::vector<Points> footSlideCopy(const std::vector<Points>& joints, float fps, float amplitudeM, float periodS) {
  if (!(fps > 0.0f)) throw Error("foot slide copy: fps must be > 0");
  if (!(periodS > 0.0f)) throw Error("foot slide copy: period must be > 0");
  std::vector<Points> out = joints;
  for (size_t f = 0; f < out.size(); ++f) {
    if (out[f].rows() < 12) throw Error("foot slide copy: frame " + std::to_string(f) + " has fewer than 12 joints");
    const double ph = 2.0 * M_PI * double(f) / fps / periodS;
    const float dx = float(amplitudeM * pm::sin(ph)), dz = float(amplitudeM * (pm::cos(ph) - 1.0));
    for (int j : {7, 8, 10, 11}) out[f](j, 0) += dx, out[f](j, 2) += dz;
  }
  return out;
}

std::vector<Points> jitterCopy(const std::vector<Points>& joints, float sigmaM, uint64_t seed) {
  nn::Rng rng(seed);
  std::vector<Points> out = joints;
  for (auto& p : out)
    for (int j = 0; j < std::min<int>(kRealismJoints, int(p.rows())); ++j)
      for (int c = 0; c < 3; ++c) p(j, c) += sigmaM * rng.normal();
  return out;
}

RealismReference realismReference(const RealismEncoder& encoder, const std::vector<CapturedJoints>& train,
                                  const std::vector<CapturedJoints>& test, int stride, const RealismCorruptionParams& cp) {
  std::vector<std::vector<Points>> tr, te, halfA, halfB, slide, jit;
  for (const auto& c : train) tr.push_back(c.joints);
  for (size_t i = 0; i < test.size(); ++i) {
    te.push_back(test[i].joints);
    (i % 2 == 0 ? halfA : halfB).push_back(test[i].joints);
    slide.push_back(footSlideCopy(test[i].joints, kRealismFps, cp.slideAmplitudeM, cp.slidePeriodS));
    jit.push_back(jitterCopy(test[i].joints, cp.jitterM, 1 + i));
  }
  const Eigen::MatrixXd fTr = realismFeatures(encoder, tr, kRealismFps, 0.0f, stride);
  const Eigen::MatrixXd fTe = realismFeatures(encoder, te, kRealismFps, 0.0f, stride);
  const Eigen::MatrixXd fA = realismFeatures(encoder, halfA, kRealismFps, 0.0f, stride);
  const Eigen::MatrixXd fB = realismFeatures(encoder, halfB, kRealismFps, 0.0f, stride);
  RealismReference r;
  r.trainWindows = int(fTr.rows());
  r.testWindows = int(fTe.rows());
  r.halfWindowsA = int(fA.rows());
  r.halfWindowsB = int(fB.rows());
  r.trainVsTest = frechetDistance(fTr, fTe);
  r.testHalves = frechetDistance(fA, fB);
  r.testVsSelf = frechetDistance(fTe, fTe);
  r.footSlide = frechetDistance(fTe, realismFeatures(encoder, slide, kRealismFps, 0.0f, stride));
  r.jitter = frechetDistance(fTe, realismFeatures(encoder, jit, kRealismFps, 0.0f, stride));
  return r;
}

}  // namespace lm
