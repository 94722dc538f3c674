// longmotion — motion files out: motion JSON (read back too),
// AMASS-style .npz, BVH, and a GLB of scene + animated body + sub-goal bodies.
//
// Every writer validates its input first (fps > 0, ≥ 1 frame, every value finite: a NaN is
// rejected naming the frame and field), encodes to bytes in memory, then writes through a
// temporary file + rename (writeFileAtomically). Errors are lm::Error with one line that names the
// file (or "motion" for in-memory encoding) and the reason.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/bvh.h"
#include "longmotion/gltf_export.h"
#include "longmotion/npz.h"
#include "longmotion/retarget.h"
#include "longmotion/scene.h"

namespace lm {

/// Throws lm::Error("<what>: ...") unless fps is positive and finite, there is ≥ 1 frame, and β
/// and every frame's t, r, pose and hands are finite (the message names the first bad frame and field).
void validateMotion(const Motion& motion, const std::string& what);
/// Longest motion read or written (frames; 10^6 = 9.3 hours at 30 fps).
constexpr std::size_t kMaxMotionFrames = 1'000'000;

// ------------------------------------------------------------------ motion JSON (docs/motion-json.md)

/// A motion with what travels with it in the JSON file.
struct MotionDocument {
  Motion motion;
  std::string body = "mannequin";   ///< body model name (informational; not checked on read)
  std::vector<int> subgoalFrames;   ///< frames holding a sub-goal body (optional; ascending, in range)
  nlohmann::json metrics = nlohmann::json::object();  ///< any JSON object, written and read unchanged
};

/// Encodes as the documented JSON (format "longmotion.motion", version 1; pose as 6D). Floats
/// are written with the shortest decimal text that reads back to the same float, so
/// decode(encode(d)) reproduces every value bit for bit.
std::string encodeMotionJson(const MotionDocument& doc);
/// Parses and checks a motion JSON text (format, version, sizes, finite numbers, sub-goal frames
/// in range, metrics an object). Sets every frame's beta to the file's beta.
/// Throws lm::Error("<what>: reason").
MotionDocument decodeMotionJson(const std::string& text, const std::string& what);
void writeMotionJson(const std::string& path, const MotionDocument& doc);
MotionDocument readMotionJson(const std::string& path);

// ------------------------------------------------------------------ AMASS-style .npz

/// The AMASS arrays of a motion, F frames, row-major float64 (axis-angle = rotations.h's
/// matrixToAxisAngle, angle in [0, π]):
///   trans [F,3] = t;  root_orient [F,3] = r;  pose_body [F,63] = joints 1..21;
///   pose_hand [F,90] = the 30 finger joints (left 15 then right 15, SMPL-X order), each the
///     absolute local rotation the body's hand model gives: mean + Σ h_k basis_k (load SMPL-X with
///     flat_hand_mean=True and use_pca=False);
///   pose_jaw [F,3], pose_eye [F,6] = zero (identity);
///   poses [F,165] = root, body, jaw, eyes, hands concatenated (SMPL-X full pose);
///   betas [10] (AMASS stores 16; ours has 10 components); num_betas = 10 (int64 scalar);
///   mocap_framerate and mocap_frame_rate = fps (float64 scalars; the SMPL+H and SMPL-X names).
/// No gender / surface_model_type strings (the body is ours, not SMPL-X's neutral model).
std::map<std::string, NpyArray> motionToAmass(const BodyModel& model, const Motion& motion);
/// Those arrays as an uncompressed (stored) .npz byte string, numpy-compatible (npy v1.0 headers).
std::string encodeAmassNpz(const BodyModel& model, const Motion& motion);
void writeAmassNpz(const std::string& path, const BodyModel& model, const Motion& motion);
/// Reads AMASS arrays back into a Motion on `model`: trans, root_orient, pose_body, betas (first
/// 10, missing ones 0) and mocap_framerate / mocap_frame_rate; pose_hand (if present) is projected
/// onto the model's hand PCA basis by least squares (exact for our own files). Throws
/// lm::Error("<what>: ...") for missing keys or wrong shapes.
Motion amassToMotion(const std::map<std::string, NpyArray>& arrays, const BodyModel& model, const std::string& what);
Motion readAmassNpz(const std::string& path, const BodyModel& model);

// ------------------------------------------------------------------ BVH

struct BvhExportOptions {
  double unitsPerMetre = 100.0;  ///< file units: 100 = centimetres (most tools), 1 = metres
};
/// Our 55-joint skeleton as a BvhClip: joints named as in kJointNames, in SMPL-X order (parents
/// first); OFFSET = rest bone J_i − J_parent(β) (root offset 0); the root has channels
/// Xposition Yposition Zposition Zrotation Yrotation Xrotation with position = J_0(β) + t, the
/// others Zrotation Yrotation Xrotation (degrees, R = Rz·Ry·Rx = our local rotation, angles
/// unwrapped frame to frame); leaf joints (finger tips, jaw, eyes) get an End Site; frame time
/// 1 / fps. bvhPose(clip, f, 1 / unitsPerMetre) reproduces bodyForward's joints.
BvhClip motionToBvhClip(const BodyModel& model, const Motion& motion, const BvhExportOptions& options = {});
std::string encodeMotionBvh(const BodyModel& model, const Motion& motion, const BvhExportOptions& options = {});
void writeMotionBvh(const std::string& path, const BodyModel& model, const Motion& motion,
                    const BvhExportOptions& options = {});

// ------------------------------------------------------------------ GLB

struct MotionGlbOptions {
  const Scene* scene = nullptr;           ///< optional: one static mesh per scene object
  std::vector<int> subgoalFrames;         ///< frames whose bodies are added as static meshes
  std::vector<BodyParams> subgoalBodies;  ///< more static bodies (posed with the motion's β)
  Eigen::Vector4f subgoalColor{0.55f, 0.55f, 0.55f, 1.0f};  ///< gray
  std::string bodyName = "body";
};
/// The content: the animated skinned body (makeGlbBody with the motion's β and fps), then the
/// scene objects (colored by category: floor, wall, furniture; objects without triangles skipped),
/// then the sub-goal bodies ("subgoal_<k>", posed vertices with the model's faces).
GlbContent makeMotionGlb(const BodyModel& model, const Motion& motion, const MotionGlbOptions& options = {});
void writeMotionGlb(const std::string& path, const BodyModel& model, const Motion& motion,
                    const MotionGlbOptions& options = {});

}  // namespace lm
