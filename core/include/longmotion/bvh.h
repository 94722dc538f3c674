// longmotion — BVH motion capture files: parsing and forward kinematics.
//
// Any hierarchy; per-joint channel lists in any order (positions and rotations, any Euler
// order, applied in the order listed: CHANNELS Zrotation Yrotation Xrotation → R = Rz·Ry·Rx);
// End Sites kept as tips. Units are the file's: callers pass a scale to metres.
#pragma once
#include <string>
#include <vector>

#include "longmotion/common.h"

namespace lm {

enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

struct BvhJoint {
  std::string name;
  int parent = -1;                  ///< index into BvhClip::joints, −1 for the root
  Vec3d offset = Vec3d::Zero();     ///< from the parent, file units
  std::vector<BvhChannel> channels;
  int firstChannel = 0;             ///< column of its first channel in a frame row
  bool hasEndSite = false;
  Vec3d endSite = Vec3d::Zero();    ///< End Site offset (file units), if any
};

struct BvhClip {
  std::vector<BvhJoint> joints;     ///< parents precede children
  int numChannels = 0;
  double frameTime = 0;             ///< seconds
  Eigen::MatrixXd frames;           ///< frames × numChannels, degrees / file units
  int numFrames() const { return static_cast<int>(frames.rows()); }
  int find(const std::string& name) const;  ///< joint index or −1
};

/// Parses BVH text. Throws lm::Error("<what>: line N: reason") for malformed input (unknown
/// keywords, bad channel names, wrong value counts, non-finite numbers, missing MOTION...).
/// Limits: ≤ 1024 joints, ≤ 10^6 frames.
BvhClip parseBvh(const std::string& text, const std::string& what);
BvhClip loadBvh(const std::string& path);

/// Global joint positions (metres, = file units × scale) and rotations at one frame.
/// Rest pose (all channels zero) when frame < 0. Tips (End Sites) in tips[j] when present.
struct BvhPose {
  std::vector<Vec3d> position, tip;
  std::vector<Mat3d> rotation;
};
void bvhPose(const BvhClip& clip, int frame, double scale, BvhPose& out);

/// Writes a clip as BVH text (used by tests and for round trips).
std::string writeBvh(const BvhClip& clip);

}  // namespace lm
