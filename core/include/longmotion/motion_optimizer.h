// longmotion — MotionOptimizer: the geometric optimization of a long motion in a scene
// (the paper's optimization step).
//
// Variables per frame: t (3), r (6D, 6), p (pose-prior latent, 32; decoded by PosePrior into the
// 21 body-joint rotations), h (hand PCA, 24). β is fixed for the sequence. Adam minimizes, per stage,
//   λ_foot·E_foot + λ_col·E_col + λ_cont·E_cont + λ_smooth·E_smooth
//   + λ_prior·E_prior + λ_input·E_input (+ λ_anchor·E_anchor when anchors are soft)
// with gradients through the body (body_ops.h) and the PosePrior decoder (the decoder weights are
// read as constants). Terms, all means so the weights do not depend on the sequence length:
//   E_col    mean over frames of 100 × the mean over the sample vertices of φ(max(0, −SDF)) (m), with
//            φ(a) = a²/2h for a < h = 5 mm, a − h/2 beyond (no kink where a vertex enters).
//   E_cont   mean over frames with an active part of the mean over their active contact vertices of
//            ρ(d) = s/(s + σ), s = √(d² + 1e-4), d = distance to the closest point on the triangle
//            of the nearest ContactIndex sample (ContactIndex::nearestSurface; held constant
//            within an iteration). The sample itself would pull soles onto the 2 cm sample grid.
//   E_smooth mean over consecutive frame pairs of mean_v |x_{i+1,v} − x_{i,v}|² over the sample
//            vertices, plus the same over each foot sole's vertices (the reference's motion loss).
//   E_foot   pivot runs, found at the start of each stage (or, with pivotLabelsOnce — the
//            synthesis default — labelled once from the input and only re-averaged) from the ankles (joints 7, 8): at frame i
//            (1..F−2) the left foot is the pivot when the right ankle's squared step i→i+1 AND its
//            squared step i−1→i+1 both exceed pivotRatio × the left's (and vice versa); undecided
//            frames take the neighbouring labels (split at the middle between two different ones),
//            the end frames copy their neighbours. Within a run the pivot sole's vertices are pulled
//            to their mean over the run (mean taken at the stage start, then fixed); at a switch the
//            next pivot foot is pulled to its next run's mean; plus footLift × (swing ankle height at
//            the run's middle frame − the run's lowest ankle height)². Sum over frames / F, the
//            lift part averaged over runs. With MotionProblem::footContacts given instead, each
//            foot labelled in contact is pulled to its own run's mean (both when both are), no
//            lift part (synthesis keeps the pivot runs: they measured better, docs/decisions.md).
//   E_prior  mean over frames of mean_k p_k².
//   E_input  mean over frames of mean c(x − x_input) over the 65 variables, c(d) = √(d² + δ²) − δ,
//            δ = 1e-3 (the reference's 0.1·L1 reconstruction term, smoothed at 0; keeps
//            unconstrained frames near the network output).
//   anchors  the given frames (sub-goal bodies: first, last, every 61st, …) keep their input values:
//            hard (their variables are frozen; default) or soft (E_anchor = mean over anchors of
//            mean_v |x_v − x_v,input|² over the sample vertices, as the reference's start/end loss).
// Every term is continuous with a continuous gradient, and one Adam runs through all stages (only
// lr changes), so the result moves smoothly with the input: a 1e-6 m change of the input frames
// moves the optimized joints by ~1e-4 m, where the mean-over-penetrating normalization, the L1
// kink, sample-grid contact and a fresh Adam's sign step per stage had made it ~1e-2 m (that
// amplification is what made WebAssembly and native results differ by cm).
// Departures from the reference (utils_optimize.py): it SUMS E_col and E_smooth over frames and
// takes one mean of ρ over all contact vertices of all frames with one fixed part list; here every
// term is a per-frame mean (normalized by frame / pair / run counts) and the contact parts are chosen
// per frame. It compares squared ankle steps against 1.6 as here. Its VPoser prior term is computed
// but unused (λ_prior = 0 reproduces that). Its anchors are soft (weight 1 inside the 0.5-weighted
// motion loss); ours default to hard. Its squared distances are torch.mean over x, y, z (a third
// of our squared norms). It uses every vertex; we use the samples below.
// Cost: collision and smoothness use a strided vertex sample (sampleVertices, ~1000), contact and
// feet ≤ partVertices per part. 184 frames (6 s) through the synthesis stages
// (synthesisOptimizerDefaults, contact re-queried every 4th iteration): ≈ 0.46 s CPU single thread
// on the development machine (decoder ≈ 0.18 s forward + backward, body ≈ 0.17 s, energies ≈ 0.13 s;
// SDF lookups are mostly skipped, see sdfSkip); `longmotion bench` measures it. Deterministic (same
// inputs → same bits).
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/contact_index.h"
#include "longmotion/pose_prior.h"
#include "longmotion/scene_sdf.h"

namespace lm {

/// One frame of optimization variables.
struct MotionFrame {
  Vec3 t = Vec3::Zero();
  Vec6 r = BodyParams::identity6d();
  Eigen::Matrix<float, kPoseLatent, 1> p = Eigen::Matrix<float, kPoseLatent, 1>::Zero();
  Eigen::Matrix<float, 2 * kHandPca, 1> h = Eigen::Matrix<float, 2 * kHandPca, 1>::Zero();
};

/// Contact parts, one bit each, for the per-frame contact selection (names = BodyModel::contactParts).
enum ContactPart : std::uint32_t {
  kContactLeftFoot = 1u << 0,   ///< "left_foot_sole"
  kContactRightFoot = 1u << 1,  ///< "right_foot_sole"
  kContactGluteus = 1u << 2,    ///< "gluteus"
  kContactBack = 1u << 3,       ///< "back"
  kContactThighs = 1u << 4,     ///< "thighs"
  kContactLeftHand = 1u << 5,   ///< "left_hand"
  kContactRightHand = 1u << 6,  ///< "right_hand"
  kContactFeet = kContactLeftFoot | kContactRightFoot,
  kContactSeated = kContactFeet | kContactGluteus | kContactThighs,
};
constexpr int kContactPartCount = 7;
/// Model part name of bit k (0..6).
const char* contactPartName(int k);

struct MotionStage {
  int iterations = 20;
  float lr = 0.02f;
  float contact = 2.f, collision = 2.f, smooth = 0.5f, foot = 0.f;
};

struct MotionOptimizerOptions {
  /// Default = the reference's weights: stage 1 (20 it, contact 2, collision 2, smooth 0.5, foot 0),
  /// stage 2 (50 it, 1, 1, 0.5, 1); lr 0.02.
  std::vector<MotionStage> stages = {{20, 0.02f, 2.f, 2.f, 0.5f, 0.f}, {50, 0.02f, 1.f, 1.f, 0.5f, 1.f}};
  float prior = 0.01f;         ///< λ_prior
  float input = 0.1f;          ///< λ_input (reference 0.1 L1)
  bool hardAnchors = true;     ///< false: soft anchor term with λ_anchor
  float anchor = 1.f;          ///< λ_anchor (soft anchors only)
  float contactSigma = 1.f;    ///< σ of ρ (m); the reference's 1
  float pivotRatio = 1.6f;     ///< pivot test on squared ankle steps
  /// Decide which foot pivots in each frame once, from the input motion, and only re-average the
  /// runs' targets at each stage start (false: relabel from the current motion at every stage
  /// start, as the reference). Relabelling is a threshold test on the motion after stage 1: a
  /// 1e-4 m change of the input flips frames near the ratio and moves the result by cm.
  bool pivotLabelsOnce = false;
  float footLift = 0.05f;      ///< weight of the swing-ankle height part of E_foot
  int sampleVertices = 1000;   ///< ≈ count of the strided vertex sample (collision, smoothness, soft anchors); ≥ 1
  int partVertices = 24;       ///< ≤ vertices per contact part (strided); 0 = all
  /// Re-query the nearest contact samples every contactRefresh-th iteration of a stage (and at its
  /// first); in between the previous samples are reused (ICP-style; q is held constant in the
  /// gradient anyway). 1 = every iteration (the reference); larger is faster, slightly inexact.
  int contactRefresh = 1;
  /// Optimize the hand PCA too (the reference does); false keeps the input's hands.
  bool hands = true;
  /// Skip the SDF lookup of a vertex that provably stayed outside since its last lookup (exact:
  /// same result; false only to check that).
  bool sdfSkip = true;
  /// Frames posed, scored and backpropagated at a time: equal chunks of chunkFrames to
  /// 2·chunkFrames − 1 frames (0 = all at once), so the tape, points and gradients of one chunk
  /// stay in cache and the cost per frame does not grow with the motion's length (60 s: 25 MB
  /// per pass unchunked). Same energies and gradients up to float rounding (one halo frame per
  /// chunk is posed twice, for the smoothness pair across the boundary).
  int chunkFrames = 96;
};

/// Unweighted term values (and the weighted total) at one set of variables.
struct MotionEnergies {
  int stage = 0;               ///< stage index (the last stage for `after`)
  int iteration = 0;           ///< iteration within the stage (before its step)
  double total = 0;            ///< weighted sum with the stage's weights
  double foot = 0, collision = 0, contact = 0, smooth = 0, prior = 0, input = 0, anchor = 0;
  double penetratingFraction = 0;  ///< mean over frames of the fraction of sample vertices with SDF < 0
};

/// Where optimizeMotion's time went (wall seconds, all stages; `longmotion bench` reports it).
struct MotionOptimizerProfile {
  double decoder = 0;    ///< PosePrior decoder forward (latent → 6D pose)
  double body = 0;       ///< body forward (joints + sample/part vertices)
  double energies = 0;   ///< collision (SDF), contact (KD-tree), smoothness, feet, anchors, prior/input
  double backward = 0;   ///< tape backward: body and decoder
  double adam = 0;       ///< Adam updates
  std::vector<double> stageSeconds;  ///< per stage, its iterations in total
  int evaluations = 0;   ///< energy evaluations (iterations + before/after)
  int bodyPoints = 0;    ///< posed points per frame (vertex subset + joints)
};

struct MotionOptimizerResult {
  std::vector<MotionFrame> frames;      ///< optimized variables
  std::vector<BodyParams> bodies;       ///< decoded (pose = clean 6D of the decoded rotations, β set)
  std::vector<MotionEnergies> history;  ///< one entry per iteration of every stage, in order
  /// At the input (first stage's weights) and at the result (last stage's); each finds its pivot
  /// runs from its own frames, so E_foot compares the skating of the two motions.
  MotionEnergies before, after;
  std::vector<int> pivot;               ///< per frame, found at the last stage's start: 0 left, 1 right, −1 none
  double seconds = 0;                   ///< wall time of optimize()
  MotionOptimizerProfile profile;
};

struct MotionProblem {
  const BodyModel* model = nullptr;                 ///< required
  const PosePrior* prior = nullptr;                 ///< required
  Eigen::Matrix<float, kBetas, 1> beta = Eigen::Matrix<float, kBetas, 1>::Zero();
  const SceneSDF* sdf = nullptr;                    ///< null: no E_col
  const ContactIndex* contacts = nullptr;           ///< null: no E_cont
  std::vector<MotionFrame> frames;                  ///< initial variables (≥ 1 frame)
  std::vector<int> anchors;                         ///< frame indices kept at their input values
  std::vector<std::uint32_t> contactParts;          ///< per frame ContactPart bits; empty = feet everywhere
  /// Per frame, which feet are on the floor (bit 0 left, bit 1 right; e.g. foot_contact.h labels
  /// of the input). Given: E_foot holds each foot in contact — both when both are — at its run's
  /// target (mean sole position over the run, re-averaged at each stage start), with no pivot test
  /// and no lift part; the foot-lock stage lifts swings. Empty: the pivot runs below.
  std::vector<std::uint8_t> footContacts;
};

/// Runs the stages. `progress` (optional) sees every iteration's energies as they are computed.
/// Throws lm::Error naming the problem: missing model / prior, no frames, non-finite variables,
/// an anchor out of range, contactParts of the wrong length, a selected part the model lacks,
/// a stage with negative iterations or a non-positive lr.
MotionOptimizerResult optimizeMotion(const MotionProblem& problem, const MotionOptimizerOptions& options = {},
                                     const std::function<void(const MotionEnergies&)>& progress = {});

/// Energies of `frames` (same count as problem.frames) under `stage`'s weights, without
/// optimizing. Pivot runs and their targets come from `frames` themselves, or, with
/// pivotsFromProblem, from problem.frames (as during a stage: then they are constants of the
/// energy and the gradient is exact for E_foot too). `gradient` (if given) receives
/// dE/d(variables) per frame (anchors not frozen). Same errors as optimizeMotion.
MotionEnergies evaluateMotion(const MotionProblem& problem, const std::vector<MotionFrame>& frames,
                              const MotionStage& stage, const MotionOptimizerOptions& options = {},
                              std::vector<MotionFrame>* gradient = nullptr, bool pivotsFromProblem = false);

/// Frames → variables: t, r, h copied, p = the prior's latent mean of each frame's pose.
std::vector<MotionFrame> encodeMotionFrames(const PosePrior& prior, const std::vector<BodyParams>& bodies);
/// Variables → bodies (pose decoded and cleaned to 6D of rotations; β set).
std::vector<BodyParams> decodeMotionFrames(const PosePrior& prior, const std::vector<MotionFrame>& frames,
                                           const Eigen::Matrix<float, kBetas, 1>& beta);

}  // namespace lm
