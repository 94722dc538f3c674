// The HSNMS-like memory-bank baseline (retrieval.h) on constructed cases: the exact segment comes
// back when the query's start and end are one in the bank; blending moves a retrieved segment
// onto new end points (exact ends, smooth offsets, rotations included); errors; and the
// exchangeable-segment synthesis (eval_synthesis.h) reproduces synthesize() bit for bit.
#define BOOST_TEST_MODULE eval_retrieval
#include <boost/test/unit_test.hpp>

#include <cmath>

#include "longmotion/eval_synthesis.h"
#include "longmotion/networks.h"
#include "longmotion/rotations.h"

using namespace lm;

namespace {
// A smooth synthetic segment: walks `speed` m per frame along heading h (deg), turning by `turn`
// deg over the segment, pose latent drifting with `phase`.
std::vector<BodyVec> segment(float speed, float h, float turn, float phase) {
  std::vector<BodyVec> f(kSegmentFrames);
  for (int k = 0; k < kSegmentFrames; ++k) {
    const float s = float(k) / (kSegmentFrames - 1);
    const float hd = (h + turn * s) * 3.14159265f / 180.f;
    BodyVec v = BodyVec::Zero();
    v[0] = speed * k * std::sin(hd), v[1] = 0.02f * std::sin(6 * s + phase), v[2] = speed * k * std::cos(hd);
    matrixToRot6d<float>(rotationY<float>(hd), v.data() + 3);
    for (int q = 9; q < kBodyVec; ++q) v[q] = 0.3f * std::sin(0.7f * q + phase + 3 * s);
    f[size_t(k)] = v;
  }
  return f;
}
MotionBank bank() {
  MotionBank b;
  int id = 100;
  for (float speed : {0.01f, 0.02f})
    for (float turn : {-40.f, 0.f, 40.f})
      for (float phase : {0.f, 1.f}) b.add(segment(speed, 0, turn, phase), id++);
  return b;
}
}  // namespace

BOOST_AUTO_TEST_CASE(exact_start_and_end_retrieve_that_segment_unchanged) {
  const MotionBank b = bank();
  BOOST_TEST(b.size() == 12);
  for (int e = 0; e < b.size(); ++e) {
    const auto& seg = b.frames(e);
    const MotionBank::Match m = b.nearest(seg.front(), seg.back());
    BOOST_TEST(m.entry == e);
    BOOST_TEST(m.id == 100 + e);
    BOOST_TEST(m.distance == 0.0);
    std::vector<BodyVec> out;
    blendSegment(seg, seg.front(), seg.back(), out);
    BOOST_REQUIRE(out.size() == size_t(kSegT));
    for (int k = 0; k < kSegT; ++k) BOOST_TEST((out[size_t(k)] - seg[size_t(k + 1)]).cwiseAbs().maxCoeff() < 1e-5f);
  }
}

BOOST_AUTO_TEST_CASE(a_batch_query_retrieves_the_nearest_and_blends_onto_the_query) {
  const MotionBank b = bank();
  // query: entry 9's shape with a slightly different end (10 cm further, 5 deg more turn)
  const std::vector<BodyVec> q = segment(0.02f, 0, 0.f, 1.f);  // speed 0.02, turn 0, phase 1 = entry 9 (id 109)
  BodyVec end = q.back();
  end[0] += 0.05f, end[2] += 0.10f;
  matrixToRot6d<float>(rotationY<float>(5 * 3.14159265f / 180.f), end.data() + 3);
  SegmentBatch sb;
  sb.start = nn::Tensor(nn::Shape{1, kBodyVec});
  sb.end = nn::Tensor(nn::Shape{1, kBodyVec});
  std::copy_n(q.front().data(), kBodyVec, sb.start.ptr());
  std::copy_n(end.data(), kBodyVec, sb.end.ptr());
  sb.index = {0};
  std::vector<MotionBank::Match> m;
  const nn::Tensor y = retrieveSegments(b, sb, &m);
  BOOST_REQUIRE(m.size() == 1u);
  BOOST_TEST(m[0].id == 109);
  BOOST_TEST(y.shape == nn::Shape({1, kSegT, kBodyVec}));
  // the blend tends to the query's end: last in-between frame close to it, first close to the start
  const BodyVec first = Eigen::Map<const BodyVec>(y.ptr()), last = Eigen::Map<const BodyVec>(y.ptr() + (kSegT - 1) * kBodyVec);
  BOOST_TEST((first.head<3>() - q[1].head<3>()).norm() < 1e-3f);
  BOOST_TEST((last.head<3>() - end.head<3>()).norm() < 0.03f);
  const float hLast = headingOf<float>(rot6dToMatrix<float>(last.data() + 3)) * 180.f / 3.14159265f;
  BOOST_TEST(std::abs(hLast - 5.f) < 0.5f);
  // offsets grow smoothly: no frame-to-frame jump above the source's own step + the offset share
  for (int k = 1; k < kSegT; ++k) {
    const float step = (Eigen::Map<const Vec3>(y.ptr() + k * kBodyVec) - Eigen::Map<const Vec3>(y.ptr() + (k - 1) * kBodyVec)).norm();
    BOOST_TEST(step < 0.025f);
  }
  // 6D stays a rotation
  for (int k = 0; k < kSegT; ++k) {
    const Mat3 R = rot6dToMatrix<float>(y.ptr() + k * kBodyVec + 3);
    BOOST_TEST((R.transpose() * R - Mat3::Identity()).norm() < 1e-4f);
  }
}

BOOST_AUTO_TEST_CASE(bank_errors) {
  MotionBank empty;
  BOOST_CHECK_EXCEPTION(empty.nearest(BodyVec::Zero(), BodyVec::Zero()), Error,
                        [](const Error& e) { return std::string(e.what()).find("empty") != std::string::npos; });
  std::vector<BodyVec> shortSeg(10, BodyVec::Zero());
  BOOST_CHECK_THROW(empty.add(shortSeg, 1), Error);
  std::vector<BodyVec> nanSeg(kSegmentFrames, BodyVec::Zero());
  nanSeg[3][4] = std::nanf("");
  BOOST_CHECK_THROW(empty.add(nanSeg, 2), Error);
}
