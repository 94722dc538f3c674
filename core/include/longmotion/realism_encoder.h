// longmotion — the learned realism distance: an FID-style Fréchet distance between features of
// 2-second motion windows (the motion counterpart of image FID, as text-to-motion papers report).
//
// Windows: 60 frames at 30 fps of the 22 body joints (rows 0..21 of the 55 joints: pelvis + the
// 21 body joints), canonicalized to the window's first frame: translated so that frame's pelvis
// floor point (x, floorY, z) is the origin (heights stay heights above the floor), turned about
// +Y so that frame's body heading is +Z. The heading comes from the hip axis, not the pelvis
// rotation (so any joint source works: retargeted capture, synthesis, another body model):
// a = left_hip (1) − right_hip (2), forward = a × up = (−a_z, 0, a_x), heading = atan2(f_x, f_z).
// Per frame the encoder reads 132 numbers: the 66 canonical joint coordinates (m) and their 66
// velocities (m/s, backward difference; frame 0 takes frame 1's), normalized per channel by the
// training set's mean and standard deviation (stored with the weights).
//
// Encoder (the feature): three strided temporal convolutions (kernel 5, stride 2, zero padding,
// LeakyReLU 0.2) 132 → 64 → 128 → 128 channels over 60 → 30 → 15 → 8 frames, mean over time,
// Linear 128 → 64. It is trained as the encoder of an autoencoder (decoder: Linear 64 → 8 × 128,
// three ×2 transposed convolutions (kernel 2, stride 2) each followed by a kernel-3 convolution,
// 8 → 64 frames cropped to 60, Linear → 132) on the captured training subjects and their mirror
// images, together with a realism head (Linear 64 → 1, captured vs corrupted windows, see
// corruptRealismWindow): a plain autoencoder's feature barely moves when the feet slide (its
// 64 dimensions spend themselves on the large pose and path variations), and sliding feet,
// jitter and floating are what synthesized motion gets wrong. `longmotion train
// realism-encoder` trains it; models/README.md gives the recipe and numbers.
// Parameter names "realism.enc<k>", "realism.fc", "realism.dec_*", "realism.cls", "realism.norm_mean" /
// "norm_std"; the file's metadata "format" is "longmotion-realism-encoder-1".
#pragma once
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/common.h"
#include "longmotion/mocap_corpus.h"
#include "longmotion/nn/layers.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/nn/tape.h"
#include "longmotion/retarget.h"

namespace lm {

constexpr int kRealismFrames = 60;        ///< frames per window (2 s)
constexpr float kRealismFps = 30.0f;      ///< window frame rate
constexpr int kRealismJoints = 22;        ///< joints 0..21
constexpr int kRealismPosDim = 3 * kRealismJoints;   ///< 66 canonical coordinates per frame
constexpr int kRealismFrameDim = 2 * kRealismPosDim;  ///< 132 = positions + velocities
constexpr int kRealismFeatureDim = 64;    ///< encoder output
constexpr int kRealismDefaultStride = 5;  ///< frames between window starts (evaluation and training)

/// One canonical window: row f = frame f's 22 joints (x, y, z) in the window's canonical frame.
struct RealismWindow {
  Eigen::Matrix<float, kRealismFrames, kRealismPosDim, Eigen::RowMajor> joints;
};

/// Cuts a joint sequence into canonical windows starting at frames 0, stride, 2·stride, … (every
/// window lies wholly inside the sequence; a sequence shorter than 60 frames at 30 fps gives
/// none). joints[f] holds ≥ 22 rows (the first 22 are used; 55-row poseMotion output works as
/// is), metres, +Y up. A sequence at another rate (0 < fps ≤ 1000) is first resampled to 30 fps
/// by linear interpolation of the joint positions (frames at k / 30 s up to its last frame).
/// Throws lm::Error "realism windows: …" on fps out of range, stride < 1, frames with fewer than
/// 22 rows or differing row counts, or non-finite values.
std::vector<RealismWindow> realismWindows(const std::vector<Points>& joints, float fps, float floorY = 0.0f,
                                          int stride = kRealismDefaultStride);

/// The encoder's un-normalized per-frame input of a window: row f = 66 positions + 66 velocities.
Eigen::Matrix<float, kRealismFrames, kRealismFrameDim, Eigen::RowMajor> realismFrameFeatures(const RealismWindow& w);

class RealismEncoder {
 public:
  /// Randomly initialized (PyTorch defaults) from seed, with identity normalization.
  explicit RealismEncoder(uint64_t seed = 1);
  RealismEncoder(const RealismEncoder&) = delete;
  RealismEncoder& operator=(const RealismEncoder&) = delete;

  /// Loads weights (safetensors, F32 / F16 / Q8) by name; throws lm::Error naming the source on
  /// a missing or misshapen tensor or a file that is not a realism encoder.
  void load(const std::string& path);
  void loadBytes(const std::string& bytes, const std::string& source);
  /// Saves every parameter (weights, decoder, normalization) with the given storage and metadata.
  void save(const std::string& path, nn::Dtype dtype = nn::Dtype::Q8,
            const std::map<std::string, std::string>& metadata = {}) const;

  /// Sets the per-channel normalization to the mean and standard deviation (floored at 1e-3)
  /// of every frame of the windows' features. Throws lm::Error on an empty set.
  void setNormalization(const std::vector<RealismWindow>& windows);

  // --- graph building (training)
  /// Normalized features of windows[indices[0]], …, windows[indices[count − 1]] as a
  /// [count, 60, 132] tensor (std::out_of_range on a bad index).
  nn::Tensor batchInput(const std::vector<RealismWindow>& windows, const int* indices, int count) const;
  /// x [B, 60, 132] (normalized) → features [B, 64].
  nn::Var encode(nn::Tape& t, nn::Var x) const;
  /// z [B, 64] → reconstruction [B, 60, 132] (normalized units).
  nn::Var decode(nn::Tape& t, nn::Var z) const;

  /// Training head: features [B, 64] → realism logit [B, 1] (captured > 0, corrupted < 0).
  nn::Var realismLogit(nn::Tape& t, nn::Var z) const;

  /// Features of windows, one row each (N × 64; N = 0 gives 0 × 64). Deterministic: the same
  /// windows and weights give the same bits. Batches of 256 windows on one tape.
  Eigen::MatrixXd encode(const std::vector<RealismWindow>& windows) const;

  nn::ParamStore& params() { return params_; }
  const nn::ParamStore& params() const { return params_; }

 private:
  nn::ParamStore params_;
  nn::Parameter *mean_ = nullptr, *std_ = nullptr;  ///< [132] each, not trained
  std::vector<nn::Linear> enc_;   ///< strided convolutions, weights [out, 5·in]
  nn::Linear fc_;                 ///< 128 → 64
  nn::Linear decIn_;              ///< 64 → 8·128
  std::vector<nn::Linear> up_;    ///< transposed convolutions [2·out, in]
  std::vector<nn::Linear> refine_;  ///< kernel-3 convolutions [out, 3·out]
  nn::Linear decOut_;             ///< → 132
  nn::Linear cls_;                ///< 64 → 1, the training head
};

/// Artifacts of synthesized motion, applied to a canonical window in place (training negatives
/// for the realism head; every parameter drawn from rng):
///   FootDrift  the ankles and feet (7, 8, 10, 11) of one foot or both drift in a straight line
///              from frame 0, random horizontal direction, 0.05–0.5 m/s;
///   Jitter     every coordinate + N(0, σ²), σ ∈ [0.005, 0.03] m;
///   Float      the whole body floats or sinks by 3–20 cm.
enum class RealismCorruption { FootDrift, Jitter, Float };
constexpr int kRealismCorruptions = 3;
void corruptRealismWindow(RealismWindow& w, RealismCorruption kind, nn::Rng& rng);

/// Features (N × 64) of all windows of several joint sequences (realismWindows of each, stacked
/// in order). Sequences shorter than one window contribute nothing.
Eigen::MatrixXd realismFeatures(const RealismEncoder& encoder, const std::vector<std::vector<Points>>& jointSeqs,
                                float fps, float floorY = 0.0f, int stride = kRealismDefaultStride);
/// The same for motions on a body: each posed with poseMotion (joints only) at its own fps.
Eigen::MatrixXd realismFeatures(const RealismEncoder& encoder, const BodyModel& model, const std::vector<Motion>& motions,
                                float floorY = 0.0f, int stride = kRealismDefaultStride);

/// Fréchet distance between Gaussians fitted to two feature sets (rows = samples):
///   |μa − μb|² + tr(Σa + Σb − 2 (Σa Σb)^{1/2}),
/// Σ the sample covariance (N − 1 denominator, as FID implementations use). The trace of
/// (Σa Σb)^{1/2} is computed as Σ √λ of the symmetric PSD matrix Σa^{1/2} Σb Σa^{1/2} (symmetric
/// eigen decompositions, negative rounding eigenvalues clamped to 0), so it is stable for
/// singular covariances; the result is clamped at 0. Throws lm::Error "frechet distance: …" on
/// fewer than 2 rows in either set, different column counts, no columns, or non-finite values.
double frechetDistance(const Eigen::MatrixXd& featuresA, const Eigen::MatrixXd& featuresB);

// ------------------------------------------------------------------ captured data and reference numbers

/// One captured clip posed on a body: its 55×3 joints per frame (30 fps, floor y = 0).
struct CapturedJoints {
  std::string file;                 ///< manifest path inside mocap/cmu
  std::vector<Points> joints;
};
/// Every clip of `split` under dataDir/mocap/cmu (listMocap), retargeted onto `model`
/// (RetargetOptions defaults) and posed; with mirror, each clip's mirror image follows it (file
/// name + " (mirrored)"). `limit` > 0 keeps only the first `limit` clips of the split (before
/// mirroring). Errors from listMocap / loadBvh / retargetBvh propagate.
std::vector<CapturedJoints> capturedJoints(const std::string& dataDir, Split split, const BodyModel& model, bool mirror,
                                           int limit = 0);

/// Foot-sliding copy of a joint sequence: the ankles (7, 8) and feet (10, 11) get a horizontal
/// offset (amplitudeM · sin(2π t / periodS), amplitudeM · cos(2π t / periodS) − amplitudeM) that
/// starts at 0, so planted feet slide at up to 2π · amplitudeM / periodS m/s. Rows beyond 11
/// untouched. Throws lm::Error on frames with fewer than 12 rows, fps ≤ 0 or periodS ≤ 0.
std::vector<Points> footSlideCopy(const std::vector<Points>& joints, float fps, float amplitudeM = 0.05f,
                                  float periodS = 2.0f);
/// Jittered copy: every coordinate of the first 22 rows plus N(0, sigmaM²) noise from seed.
std::vector<Points> jitterCopy(const std::vector<Points>& joints, float sigmaM = 0.01f, uint64_t seed = 1);

/// Reference distances of the realism encoder on captured motion (what a synthesized set's FID
/// against the captured test windows is read against).
struct RealismReference {
  int trainWindows = 0, testWindows = 0, halfWindowsA = 0, halfWindowsB = 0;
  double trainVsTest = 0;     ///< FID(captured train, captured test): the floor
  double testHalves = 0;      ///< FID(test clips 0, 2, 4, … ; test clips 1, 3, 5, …): split noise
  double testVsSelf = 0;      ///< FID(test, test) (≈ 0)
  double footSlide = 0;       ///< FID(test, footSlideCopy of every test clip)
  double jitter = 0;          ///< FID(test, jitterCopy of every test clip)
};
/// The corruptions realismReference applies to the test clips.
struct RealismCorruptionParams {
  float slideAmplitudeM = 0.08f;  ///< footSlideCopy amplitude (default: feet slide at 0.50 m/s)
  float slidePeriodS = 1.0f;      ///< footSlideCopy period
  float jitterM = 0.01f;          ///< jitterCopy σ
};
/// Computes them from train and test clips' joints (30 fps, floor y = 0; no mirror images in
/// `test`). Throws lm::Error when a set yields fewer than 2 windows.
RealismReference realismReference(const RealismEncoder& encoder, const std::vector<CapturedJoints>& train,
                                  const std::vector<CapturedJoints>& test, int stride = kRealismDefaultStride,
                                  const RealismCorruptionParams& corruption = {});

}  // namespace lm
