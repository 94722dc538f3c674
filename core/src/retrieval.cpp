// HSNMS-like memory-bank retrieval with bidirectional blending. Contract in retrieval.h.
#include "longmotion/retrieval.h"

#include <cmath>

#include "longmotion/networks.h"
#include "longmotion/rotations.h"

namespace lm {

double bankDistance(const BodyVec& s0, const BodyVec& e0, const BodyVec& s1, const BodyVec& e1, float poseWeight) {
  const double tr = (s0.head<9>() - s1.head<9>()).squaredNorm() + (e0.head<9>() - e1.head<9>()).squaredNorm();
  const double p = (s0.segment<kPoseLatent>(9) - s1.segment<kPoseLatent>(9)).squaredNorm() +
                   (e0.segment<kPoseLatent>(9) - e1.segment<kPoseLatent>(9)).squaredNorm();
  return tr + double(poseWeight) * p;
}

MotionBank MotionBank::fromTrainingData(const TrainingData& d, Split split, const MotionBankOptions& o) {
  MotionBank b(o);
  for (int i : d.segmentIndices(split)) b.add(d.segments[size_t(i)].frames, i);
  return b;
}

void MotionBank::add(const std::vector<BodyVec>& frames, int id) {
  if (int(frames.size()) != kSegmentFrames)
    throw Error("motion bank: a segment needs " + std::to_string(kSegmentFrames) + " frames, got " + std::to_string(frames.size()));
  for (const BodyVec& f : frames)
    if (!f.allFinite()) throw Error("motion bank: segment " + std::to_string(id) + " has non-finite values");
  entries_.push_back(frames);
  ids_.push_back(id);
}

MotionBank::Match MotionBank::nearest(const BodyVec& start, const BodyVec& end) const {
  if (entries_.empty()) throw Error("motion bank: empty (no training segments to retrieve from)");
  Match m;
  m.distance = 1e300;
  for (size_t i = 0; i < entries_.size(); ++i) {
    const double d = bankDistance(start, end, entries_[i].front(), entries_[i].back(), opt_.poseWeight);
    if (d < m.distance) m.distance = d, m.entry = int(i), m.id = ids_[i];
  }
  return m;
}

void blendSegment(const std::vector<BodyVec>& seg, const BodyVec& start, const BodyVec& end, std::vector<BodyVec>& out) {
  if (seg.size() < 3) throw Error("blendSegment: the segment needs at least 3 frames");
  using Q = Eigen::Quaternionf;
  const M3<float> Rs = rot6dToMatrix<float>(start.data() + 3), Re = rot6dToMatrix<float>(end.data() + 3);
  const M3<float> R0 = rot6dToMatrix<float>(seg.front().data() + 3), R1 = rot6dToMatrix<float>(seg.back().data() + 3);
  const Q qs = matrixToQuaternion<float>(Rs * R0.transpose()), qe = matrixToQuaternion<float>(Re * R1.transpose());
  const Q id = Q::Identity();
  const BodyVec ds = start - seg.front(), de = end - seg.back();
  const int last = int(seg.size()) - 1;
  out.resize(seg.size() - 2);
  for (int k = 1; k < last; ++k) {
    const float s = float(k) / float(last), w = s * s * (3.f - 2.f * s);
    BodyVec v = seg[size_t(k)] + (1.f - w) * ds + w * de;
    const Q q = slerp<float>(id, qs, 1.f - w) * slerp<float>(id, qe, w);
    const M3<float> R = q.normalized().toRotationMatrix() * rot6dToMatrix<float>(seg[size_t(k)].data() + 3);
    matrixToRot6d<float>(R, v.data() + 3);
    out[size_t(k - 1)] = v;
  }
}

nn::Tensor retrieveSegments(const MotionBank& bank, const SegmentBatch& b, std::vector<MotionBank::Match>* matches) {
  const int B = b.size();
  nn::Tensor y(nn::Shape{B, kSegT, kBodyVec});
  if (matches) matches->assign(size_t(B), {});
  std::vector<BodyVec> mid;
  for (int i = 0; i < B; ++i) {
    const BodyVec s = Eigen::Map<const BodyVec>(b.start.ptr() + size_t(i) * kBodyVec);
    const BodyVec e = Eigen::Map<const BodyVec>(b.end.ptr() + size_t(i) * kBodyVec);
    const MotionBank::Match m = bank.nearest(s, e);
    if (matches) (*matches)[size_t(i)] = m;
    blendSegment(bank.frames(m.entry), s, e, mid);
    for (int k = 0; k < kSegT; ++k) std::copy_n(mid[size_t(k)].data(), kBodyVec, y.ptr() + (size_t(i) * kSegT + k) * kBodyVec);
  }
  return y;
}

}  // namespace lm
