// longmotion — differentiable body and scene operations on the nn tape (the
// MotionOptimizer's energies and the training losses).
//
// Three custom ops (lm::nn::CustomOp) with hand-written backward passes:
//   bodyPoints      (t [B,3], r6 [B,6], pose6 [B,126], hands [B,24]; β [B,10] or [1,10] constant)
//                   → [B, V' (+55), 3]: a chosen vertex subset of the posed bodies, then (if asked)
//                   the 55 joints. Raw 6D in, Gram-Schmidt inside, exactly as bodyForward.
//   sdfDistance     points [..., 3] → signed distance [...] (trilinear; gradient = SDF gradient).
//   contactDistance points [..., 3] → distance to the nearest ContactIndex sample [...];
//                   gradient (p − q)/|p − q| with the sample q held constant (0 at p = q).
//
//   auto body = std::make_shared<lm::BodyOpContext>(model, lm::BodyOpConfig{subset, true});
//   lm::nn::Tape tape;
//   Var t = tape.param(T), r = tape.param(R), h = tape.param(H);             // [B,3] [B,6] [B,24]
//   Var pose6 = prior.decode(tape, tape.param(Z));                           // [B,126]
//   lm::BodyOutput out = lm::bodyPoints(tape, body, t, r, pose6, h, tape.constant(betas));
//   Var d = lm::sdfDistance(tape, sdf, out.vertices);                        // [B, V']
//   Var loss = lm::nn::mean(lm::nn::relu(lm::nn::scale(d, -1.f)));          // penetration
//   tape.backward(loss);                                                     // T, R, H, Z grads
//
// β has no gradient (it is a per-row constant: pass it with tape.constant). The scene objects
// and the model are referenced, not copied: they must outlive the tape's backward pass.
#pragma once
#include <memory>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/contact_index.h"
#include "longmotion/nn/tape.h"
#include "longmotion/scene_sdf.h"

namespace lm {

struct BodyOpConfig {
  std::vector<int> vertices;  ///< vertex indices to output, in this order (repeats allowed); empty = all
  bool joints = false;        ///< append the 55 joints (posed, + t) after the vertices
};

/// Model reference + output selection + the workspace every bodyPoints call on it reuses (so the
/// ops allocate nothing per row). Create once and share across tape rebuilds. One context must
/// not be used by two threads at once (give each thread its own).
class BodyOpContext {
 public:
  /// Throws lm::Error if a vertex index is out of range. The model must outlive the context.
  BodyOpContext(const BodyModel& model, BodyOpConfig config);
  const BodyModel& model() const { return *model_; }
  const BodyOpConfig& config() const { return config_; }
  int vertexCount() const { return static_cast<int>(subset_.size()); }  ///< V' (V when config.vertices is empty)
  int pointCount() const { return vertexCount() + (config_.joints ? kJoints : 0); }
  const std::vector<int>& subset() const { return subset_; }             ///< resolved vertex indices

  // internal (used by the op): per-row scratch
  BodyWorkspace ws;
  Points rest;     ///< V'×3 rest vertices of the current row (shaped, + correctives)
  Points dPosed;   ///< V'×3
  BodyParams params;
  // internal: the subset's skinning influences grouped by joint (offsets kJoints + 1), so the
  // backward accumulates each joint's transform gradient in registers instead of scattering
  std::vector<int> inflBegin, inflVertex;
  std::vector<float> inflWeight;
  std::vector<float> inflU;  ///< w·[p; 1] per influence, 4 floats each (the current rest pose)
  // internal: per-row kinematics the last forward saved for its backward (rows × kJoints), valid
  // while rowStamp is that forward's stamp; another forward on this context invalidates them
  std::vector<Mat3> rowGlobalR, rowLocalR;
  std::vector<Vec3> rowHandAxisAngle;  ///< rows × 30
  unsigned long long rowStamp = 0, nextStamp = 0;

 private:
  const BodyModel* model_;
  BodyOpConfig config_;
  std::vector<int> subset_;
};

struct BodyOutput {
  nn::Var points;    ///< [B, pointCount, 3]
  nn::Var vertices;  ///< [B, V', 3] slice of points
  nn::Var joints;    ///< [B, 55, 3] slice of points, or none when config.joints is false
};

/// Poses B bodies. Inputs as in the header comment (beta may be [1,10], shared by all rows, or
/// none = β 0). Throws lm::Error naming the input on a shape mismatch or a non-finite value.
/// Cost per row: forward kinematics + skinning of V' vertices (forward), the same again plus the
/// reverse pass (backward: kinematics are recomputed, not stored). Mannequin, 1077 vertices +
/// joints, 181 rows: ≈ 5.5 ms forward + backward. A model with pose correctives (SMPL-X) adds a
/// 3×486 product per vertex and row each way.
BodyOutput bodyPoints(nn::Tape& tape, const std::shared_ptr<BodyOpContext>& ctx, nn::Var t, nn::Var r6,
                      nn::Var pose6, nn::Var hands, nn::Var beta = nn::Var());

/// Signed distance (negative inside) at every point of [..., 3] → [...]. Throws lm::Error if the
/// last dim is not 3 or a point is not finite.
nn::Var sdfDistance(nn::Tape& tape, const SceneSDF& sdf, nn::Var points);

/// Distance from every point of [..., 3] to its nearest ContactIndex sample → [...]. Same checks.
nn::Var contactDistance(nn::Tape& tape, const ContactIndex& index, nn::Var points);

}  // namespace lm
