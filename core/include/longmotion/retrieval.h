// longmotion — the HSNMS-like memory-bank baseline of the evaluation (paper §4.3,
// after Xu et al. 2020): for a segment's start and end bodies, retrieve the stored training
// segment whose own start and end bodies are nearest, then blend it bidirectionally so it starts
// exactly at the given start and ends exactly at the given end. No network, no scene.
//
// Everything is in the canonical segment frame of training_data.h (start body's floor point at
// the origin, heading +Z), so the bank and the queries must be canonical (the `ours` batches of
// makeSegmentBatch and of the synthesizer). Definitions in docs/eval.md.
#pragma once
#include <string>
#include <vector>

#include "longmotion/training_data.h"

namespace lm {

struct MotionBankOptions {
  /// Weight of the pose-prior latent p (32-d, per element) against t (m) and 6D r in the
  /// squared distance; hands are ignored.
  float poseWeight = 0.1f;
};

/// Squared distance of two (start, end) pairs:
///   |Δt_s|² + |Δr_s|² + |Δt_e|² + |Δr_e|² + w (|Δp_s|² + |Δp_e|²)   (t 0–2, 6D r 3–8, p 9–40).
double bankDistance(const BodyVec& s0, const BodyVec& e0, const BodyVec& s1, const BodyVec& e1, float poseWeight);

class MotionBank {
 public:
  explicit MotionBank(const MotionBankOptions& o = {}) : opt_(o) {}
  /// Every segment of `split` (default train) of a dataset, mirrored copies included.
  static MotionBank fromTrainingData(const TrainingData& d, Split split = Split::Train, const MotionBankOptions& o = {});
  /// Adds one canonical segment of kSegmentFrames (62) body vectors; `id` is returned by nearest.
  /// Throws lm::Error when the frame count is wrong or a value is not finite.
  void add(const std::vector<BodyVec>& frames, int id);
  int size() const { return int(entries_.size()); }

  struct Match {
    int entry = -1;      ///< index in the bank
    int id = -1;         ///< the id given to add (dataset segment index for fromTrainingData)
    double distance = 0; ///< bankDistance of the match
  };
  /// Nearest entry (ties: the first added). Throws lm::Error when the bank is empty.
  Match nearest(const BodyVec& start, const BodyVec& end) const;
  const std::vector<BodyVec>& frames(int entry) const { return entries_.at(size_t(entry)); }

 private:
  MotionBankOptions opt_;
  std::vector<std::vector<BodyVec>> entries_;
  std::vector<int> ids_;
};

/// Bidirectional blending of a segment of n ≥ 3 frames (62 for a retrieved segment) into new end
/// points: with w(k) = smoothstep(k / (n − 1)), frame k gets the start offset (start − seg[0])
/// with weight 1 − w and the end offset (end − seg[n−1]) with weight w — added for t, p, h; for r
/// the offset rotations (R_start R_seg0ᵀ and R_end R_seg(n−1)ᵀ) are scaled by slerp from the
/// identity and composed on the left. out = the n − 2 in-between frames (k = 1..n−2). When
/// start = seg[0] and end = seg[n−1] the output is the segment itself.
void blendSegment(const std::vector<BodyVec>& seg, const BodyVec& start, const BodyVec& end, std::vector<BodyVec>& out);

/// Retrieval + blending for every segment of a canonical batch: → [B, 60, 65]. `matches`, when
/// given, receives the match of each segment.
nn::Tensor retrieveSegments(const MotionBank& bank, const SegmentBatch& b, std::vector<MotionBank::Match>* matches = nullptr);

}  // namespace lm
