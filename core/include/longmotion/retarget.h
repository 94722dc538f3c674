// longmotion — retargeting BVH motion capture onto the body skeleton.
//
// Joint map (documented per convention in retarget.cpp, `kConventions`): the 22 SMPL-X body
// joints are matched to source joints by name; the three SMPL-X spine joints are placed along
// the source spine polyline at the arc-length fractions of our rest spine, so skeletons with
// 2–4 spine joints all map. Per frame, each joint's global rotation is the source joint's
// rotation times a rest-alignment rotation (ours → the source's rest bone direction), then
// corrected by the minimal rotation that makes our bone direction equal the source's; joints
// with several children (pelvis, spine3) take their bone up the spine exactly and turn about it
// to match the side axis (hip–hip, collar–collar).
// β is fitted to the subject's bone lengths (least squares over the shape components), the
// root path is scaled by the leg-length ratio, glitch frames at the clip ends are dropped, the clip is shifted so the feet stand on y = 0,
// and everything is resampled to 30 fps (slerp / lerp).
#pragma once
#include <string>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/bvh.h"

namespace lm {

/// A motion on our body: per-frame parameters at a fixed rate, one β per sequence
/// (frames[i].beta == beta for every frame).
struct Motion {
  float fps = 30.0f;
  Eigen::Matrix<float, kBetas, 1> beta = Eigen::Matrix<float, kBetas, 1>::Zero();
  std::vector<BodyParams> frames;
  int numFrames() const { return static_cast<int>(frames.size()); }
  double seconds() const { return frames.empty() ? 0.0 : (frames.size() - 1) / double(fps); }
};

enum class BvhConvention { CmuAsf, CmuMotionBuilder, DazFriendly, IcloneCC };

/// Detects the skeleton convention by joint names; throws lm::Error("<what>: ...") if unknown.
BvhConvention detectConvention(const BvhClip& clip, const std::string& what);
const char* conventionName(BvhConvention c);

struct RetargetOptions {
  float fps = 30.0f;        ///< output rate
  bool fitBeta = true;      ///< fit β to the source bone lengths (else β = 0)
  int skipFrames = -1;      ///< leading frames to drop; −1 = the convention's T-pose frame(s)
  bool trimGlitches = true; ///< drop clip-end frames from which a point jumps faster than 15 m/s
};

struct RetargetReport {
  BvhConvention convention = BvhConvention::CmuAsf;
  double unitToMetre = 0;
  int sourceFrames = 0;
  double sourceFps = 0;
  int trimmedFrames = 0;            ///< capture glitches dropped at the clip ends (source frames)
  double boneDirectionCosP05 = 0;   ///< 5th percentile of cos(our bone, source bone), mapped bones × frames
  double boneDirectionCosMin = 0;
  double offsetDirectionCosP05 = 0; ///< same for the rigid offsets pelvis→hips, spine3→collars
  double footFloorErrM = 0;         ///< median lowest-foot height over stance frames
  double legScale = 1;              ///< our leg length / source leg length (applied to the root path)
  double boneLengthRmsM = 0;        ///< RMS of our − source bone lengths after the β fit
};

/// Retargets a clip onto `model`. Throws lm::Error on clips without the needed joints or with
/// too few frames.
Motion retargetBvh(const BvhClip& clip, const BodyModel& model, const RetargetOptions& opts,
                   RetargetReport* report, const std::string& what);

/// Left–right mirror image (x → −x): swaps left/right joints and hands, mirrors rotations
/// ((x, y, z) axis-angle → (x, −y, −z)). mirror(mirror(m)) == m up to float rounding.
Motion mirrorMotion(const Motion& m);

}  // namespace lm
