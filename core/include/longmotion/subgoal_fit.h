// longmotion — SubgoalFit: scene-geometry fitting of sub-goal bodies.
//
// The SubgoalCVAE proposes a posture at a sub-goal; this step puts that posture onto the scene,
// as PSI (Zhang et al. 2020, "Generating 3D People in Scenes without People" — the CVAE the
// paper's sub-goal stage follows) refines its samples with contact and collision terms. Trained on
// a few dozen seated bodies (one training subject sits), the CVAE decodes seated postures at a seat
// but 0.2–0.3 m too high and with the feet in the air; placement plus a short fit lands them.
//
// Per body (one row of a batch; every row is independent):
//  0. Target (optional, per row): the planner decides where the pelvis stands and where the body
//     faces — the sample's pelvis floor point moves to (x, z) and its heading turns to h (about +Y,
//     tilt and posture kept), as the CVAE's condition asked (it follows (x, z, h) only loosely).
//  1. Placement: the body moves vertically until its support vertices touch the scene — seated:
//     the gluteus; standing: the foot soles; floor / lying: any vertex of the subset — by sphere
//     tracing along −Y/+Y with the scene distance (a few steps; the distance bounds the vertical gap
//     from above, so it never overshoots a surface below).
//  2. Adam over the root translation t (3) and the pose-prior latent p (32) — orientation and hands
//     stay the sample's — minimizing
//       λ_col·mean_v max(0, −d_v)                       (penetration, m; every subset vertex)
//     + λ_cont·mean_c d_c² / (d_c² + σ²)                (Geman-McClure contact, d = scene distance;
//                                                        c = soles, + gluteus and thighs seated)
//     + λ_pose·mean_k (p_k − p_k,sample)²                (stay the CVAE's posture)
//     + λ_hold·|t_xz − t_xz,placed|²                     (the planner's floor position)
//     ending at the iterate with the lowest energy.
// The scene distance is a callback (points [B, N, 3] → signed distance [B, N], negative inside, with
// its gradient on the tape): boxSdfOp for the training recipes, sdfDistance for a prepared scene.
// Deterministic: same inputs → same bits.
#pragma once
#include <cmath>
#include <functional>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/dataset.h"
#include "longmotion/nn/tape.h"
#include "longmotion/pose_prior.h"

namespace lm {

struct SubgoalFitOptions {
  int iterations = 40;        ///< Adam steps (0 = placement only)
  float lrT = 0.005f;         ///< Adam lr of t (m)
  float lrP = 0.05f;          ///< Adam lr of the latent p
  float collision = 1000.f;   ///< λ_col (1 mm mean penetration costs 1)
  float contact = 1.f;        ///< λ_cont
  float contactSigma = 0.15f; ///< σ (m) of the contact term (wide: a seated posture starts cm off)
  float pose = 0.05f;         ///< λ_pose
  float hold = 100.f;         ///< λ_hold (1 cm of floor drift costs 0.01)
  int vertexStride = 8;       ///< penetration on every stride-th vertex (+ all contact vertices)
  int placementSteps = 8;     ///< sphere-tracing steps of the placement
};

/// Scene distance on the tape: points [B, N, 3] → SDF [B, N] (row b in row b's scene).
using SceneDistanceFn = std::function<nn::Var(nn::Tape&, nn::Var points)>;

struct SubgoalFitResult {
  nn::Tensor bodies;              ///< [B, 65] fitted body vectors (t, 6D r, p, h)
  std::vector<float> placementDy; ///< per row, the placement's vertical move (m)
  std::vector<float> energyBefore, energyAfter;  ///< per row, the fit energy after placement and at the end
};

/// Per row: the pelvis floor point (x, z) and heading (rad, 0 = facing +Z) to snap to; a NaN x
/// leaves the row where the sample put it.
struct SubgoalTarget {
  float x = NAN, z = NAN, headingRad = 0;
};

/// Fits B bodies (body vectors [B, 65] in the frame the scene distance works in; betas [B, 10] or
/// [1, 10]; one state per row; targets empty or one per row). Throws lm::Error naming the input on a shape mismatch, a state
/// count ≠ B, non-finite bodies or options out of range (negative weights or iterations, lr ≤ 0).
SubgoalFitResult fitSubgoalBodies(const BodyModel& model, const PosePrior& prior, const nn::Tensor& bodies,
                                  const nn::Tensor& betas, const std::vector<BodyState>& states,
                                  const std::vector<SubgoalTarget>& targets, const SceneDistanceFn& distance,
                                  const SubgoalFitOptions& options = {});

}  // namespace lm
