// MotionOptimizer (see motion_optimizer.h).
#include "longmotion/motion_optimizer.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>

#include "longmotion/body_ops.h"
#include "longmotion/nn/ops.h"
#include "longmotion/nn/optim.h"
#include "longmotion/rotations.h"

namespace lm {

namespace {

using nn::Shape;
using nn::Tensor;
using nn::Var;

constexpr int kVars = 3 + 6 + kPoseLatent + 2 * kHandPca;  // 65
constexpr int kLeftAnkle = 7, kRightAnkle = 8;
constexpr float kColScale = 100.f;  // E_col: summed depth per 100 sample vertices
constexpr float kColSoft = 0.005f;  // m: quadratic zone of the penetration penalty
constexpr float kL1Delta = 1e-3f;    // Charbonnier width of E_input
constexpr const char* kPartNames[kContactPartCount] = {"left_foot_sole", "right_foot_sole", "gluteus", "back",
                                                       "thighs", "left_hand", "right_hand"};

// Strided subset of a vertex list, at most `limit` entries (0 = all).
std::vector<int> strided(const std::vector<int>& all, int limit) {
  if (limit <= 0 || int(all.size()) <= limit) return all;
  std::vector<int> out;
  out.reserve(limit);
  for (int i = 0; i < limit; ++i) out.push_back(all[std::size_t(i) * all.size() / limit]);
  return out;
}

// Pivot runs of one stage: labels per frame (0 left, 1 right, −1 none), runs and their fixed targets.
struct Run {
  int begin = 0, end = 0;  // [begin, end)
  int foot = 0;
  Points target;           // mean sole vertex positions over the run (part vertex order)
  float lowAnkle = 0;      // lowest ankle height (either foot) over the run
};

class Engine {
 public:
  Engine(const MotionProblem& pb, const MotionOptimizerOptions& opt) : pb_(pb), opt_(opt) {
    validate();
    handGradient_ = opt.hands;
    F_ = int(pb.frames.size());
    buildLayout();
    beta_ = Tensor(Shape{1, kBetas});
    for (int k = 0; k < kBetas; ++k) beta_.ptr()[k] = pb.beta[k];
    T_.value = Tensor(Shape{F_, 3});
    R_.value = Tensor(Shape{F_, 6});
    Z_.value = Tensor(Shape{F_, kPoseLatent});
    H_.value = Tensor(Shape{F_, 2 * kHandPca});
    for (nn::Parameter* p : params()) p->grad = Tensor::zeros(p->value.shape);
    input_ = pb.frames;
    anchored_.assign(F_, 0);
    for (int a : pb.anchors) anchored_[a] = 1;
    setFrames(pb.frames);
    if (!opt.hardAnchors && !pb.anchors.empty()) {  // input vertices for the soft anchors
      forward();
      inputX_ = X_.value();
    }
  }

  std::vector<nn::Parameter*> params() { return {&T_, &R_, &Z_, &H_}; }
  /// The variables Adam moves: the hand PCA only on request (see MotionOptimizerOptions::hands).
  std::vector<nn::Parameter*> optimized() {
    if (opt_.hands) return params();
    return {&T_, &R_, &Z_};
  }
  int frames() const { return F_; }
  /// Differentiate through the hand PCA too (evaluateMotion's gradient; optimizeMotion only with options.hands).
  void setHandGradient(bool on) { handGradient_ = on; }
  bool anchored(int f) const { return anchored_[f] != 0; }

  void setFrames(const std::vector<MotionFrame>& fr) {
    for (int f = 0; f < F_; ++f) {
      for (int a = 0; a < 3; ++a) T_.value.ptr()[3 * f + a] = fr[f].t[a];
      for (int a = 0; a < 6; ++a) R_.value.ptr()[6 * f + a] = fr[f].r[a];
      for (int a = 0; a < kPoseLatent; ++a) Z_.value.ptr()[kPoseLatent * f + a] = fr[f].p[a];
      for (int a = 0; a < 2 * kHandPca; ++a) H_.value.ptr()[2 * kHandPca * f + a] = fr[f].h[a];
    }
  }
  std::vector<MotionFrame> framesOf(const Tensor& T, const Tensor& R, const Tensor& Z, const Tensor& H) const {
    std::vector<MotionFrame> fr(F_);
    for (int f = 0; f < F_; ++f) {
      for (int a = 0; a < 3; ++a) fr[f].t[a] = T.ptr()[3 * f + a];
      for (int a = 0; a < 6; ++a) fr[f].r[a] = R.ptr()[6 * f + a];
      for (int a = 0; a < kPoseLatent; ++a) fr[f].p[a] = Z.ptr()[kPoseLatent * f + a];
      for (int a = 0; a < 2 * kHandPca; ++a) fr[f].h[a] = H.ptr()[2 * kHandPca * f + a];
    }
    return fr;
  }
  std::vector<MotionFrame> current() const { return framesOf(T_.value, R_.value, Z_.value, H_.value); }
  std::vector<MotionFrame> gradients() const { return framesOf(T_.grad, R_.grad, Z_.grad, H_.grad); }

  MotionOptimizerProfile prof;
  using Clock = std::chrono::steady_clock;
  static double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

  /// PosePrior's decoder (pose_prior.h, constant weights: no weight gradients) on all frames at
  /// once, on its own tape: one GEMM per layer with M = all frames (per-chunk GEMMs re-pack the
  /// weights each time and ran 12 % slower per frame at 60 s). Its output feeds the chunks.
  void forwardDecoder() {
    auto t0 = Clock::now();
    decTape_.clear();
    pose6_ = pb_.prior->decodeFrozen(decTape_, decTape_.param(Z_));
    prof.decoder += since(t0);
  }
  /// Poses frames [a, a + n) (decoded poses from forwardDecoder) onto a fresh tape (values in
  /// X_, row 0 = frame a). Gradients flow back into the rows of T, R, H and into poseRows_.
  void forwardRows(int a, int n) {
    auto t1 = Clock::now();
    tape_.clear();
    auto rows = [&](nn::Parameter& p) {
      Var v = tape_.param(p);
      return n == F_ ? v : nn::slice(v, 0, a, n);
    };
    // rows [a, a + n) of a tensor, through a reused scratch when that is not all of it
    auto rowsOf = [&](const Tensor& t, Tensor& scratch) -> const Tensor& {
      if (n == F_) return t;
      scratch.resize(Shape{n, t.shape[1]});
      scratch.data = t.data.middleRows(a, n);
      return scratch;
    };
    poseRows_ = tape_.input(rowsOf(pose6_.value(), poseScratch_), true);
    // The hand PCA is constant unless Adam moves it or a caller asks for its gradient: its
    // backward (30 axis-angle Jacobians per frame) would be thrown away.
    Var h = handGradient_ ? rows(H_) : tape_.constant(rowsOf(H_.value, handScratch_));
    BodyOutput o = bodyPoints(tape_, ctx_, rows(T_), rows(R_), poseRows_, h, tape_.constant(beta_));
    X_ = o.points;
    xPtr_ = X_.value().ptr();
    xBase_ = a;
    xRows_ = n;
    prof.body += since(t1);
    prof.bodyPoints = P_;
  }
  /// All frames at once (the soft anchors' input vertices).
  void forward() {
    forwardDecoder();
    forwardRows(0, F_);
  }

  /// Pivot runs and their targets from pivotPts_ (call after poseForPivots()). With
  /// pivotLabelsOnce, the labels of the first call are kept and only the runs' targets are
  /// re-averaged from the current X_.
  void findPivots() {
    if (!pb_.footContacts.empty()) {
      contactRuns();
      return;
    }
    const bool keepLabels = opt_.pivotLabelsOnce && labelsFixed_;
    runs_.clear();
    if (!keepLabels) pivot_.assign(F_, -1);
    if (F_ < 3) return;
    auto ankle = [&](int f, int foot) { return pivotPts_[std::size_t(f) * pivotWidth() + (foot ? 1 : 0)]; };
    if (keepLabels) {
      buildRuns(pivot_, ankle);
      return;
    }
    std::vector<int> lab(F_, -1);
    const float k = opt_.pivotRatio;
    for (int i = 1; i + 1 < F_; ++i) {
      const float l1 = (ankle(i + 1, 0) - ankle(i, 0)).squaredNorm(), r1 = (ankle(i + 1, 1) - ankle(i, 1)).squaredNorm();
      const float l2 = (ankle(i + 1, 0) - ankle(i - 1, 0)).squaredNorm(),
                  r2 = (ankle(i + 1, 1) - ankle(i - 1, 1)).squaredNorm();
      if (k * r1 < l1 && k * r2 < l2)
        lab[i] = 1;  // the left ankle moves more: right is the pivot
      else if (r1 > k * l1 && r2 > k * l2)
        lab[i] = 0;
    }
    std::vector<int> known;
    for (int i = 1; i + 1 < F_; ++i)
      if (lab[i] >= 0) known.push_back(i);
    if (known.empty()) return;
    for (int i = 1; i < known.front(); ++i) lab[i] = lab[known.front()];
    for (int i = known.back() + 1; i + 1 < F_; ++i) lab[i] = lab[known.back()];
    for (std::size_t q = 0; q + 1 < known.size(); ++q) {
      const int a = known[q], b = known[q + 1], mid = (a + b) / 2;
      for (int i = a + 1; i < b; ++i) lab[i] = lab[a] == lab[b] || i < mid ? lab[a] : lab[b];
    }
    lab[0] = lab[1];
    lab[F_ - 1] = lab[F_ - 2];
    pivot_ = lab;
    labelsFixed_ = true;
    buildRuns(lab, ankle);
  }

  /// Contact mode (MotionProblem::footContacts): per foot, the runs of frames in which it is
  /// labelled in contact, each with its target (mean sole position over the run, from the
  /// current motion).
  void contactRuns() {
    for (int k = 0; k < 2; ++k) {
      footRuns_[k].clear();
      const std::size_t off = 2 + (k ? part_[0].size() : 0);
      const std::vector<int>& sole = part_[k];
      for (int b = 0; b < F_;) {
        if (!((pb_.footContacts[std::size_t(b)] >> k) & 1u)) { ++b; continue; }
        int e = b + 1;
        while (e < F_ && ((pb_.footContacts[std::size_t(e)] >> k) & 1u)) ++e;
        Run run;
        run.begin = b, run.end = e, run.foot = k;
        run.target = Points::Zero(int(sole.size()), 3);
        for (int f = b; f < e; ++f) {
          const Vec3* pp = &pivotPts_[std::size_t(f) * pivotWidth()];
          for (std::size_t v = 0; v < sole.size(); ++v) run.target.row(int(v)) += pp[off + v].transpose();
        }
        run.target /= float(e - b);
        footRuns_[k].push_back(std::move(run));
        b = e;
      }
    }
  }

  /// Points per frame that findPivots reads: both ankles, then each sole's vertices.
  int pivotWidth() const { return 2 + int(part_[0].size() + part_[1].size()); }
  /// Copies those points of X_'s frames into pivotPts_.
  void gatherPivotPoints() {
    const int W = pivotWidth(), n0 = int(part_[0].size()), n1 = int(part_[1].size());
    pivotPts_.resize(std::size_t(F_) * W);
    for (int f = xBase_; f < xBase_ + xRows_; ++f) {
      Vec3* d = &pivotPts_[std::size_t(f) * W];
      d[0] = point(f, V_ + kLeftAnkle);
      d[1] = point(f, V_ + kRightAnkle);
      for (int v = 0; v < n0; ++v) d[2 + v] = point(f, part_[0][v]);
      for (int v = 0; v < n1; ++v) d[2 + n0 + v] = point(f, part_[1][v]);
    }
  }
  /// Frames per chunk (see MotionOptimizerOptions::chunkFrames): equal chunks of chunkFrames to
  /// 2·chunkFrames − 1 frames, as few as that allows.
  void chunking(int& count, int& size) const {
    count = opt_.chunkFrames > 0 ? std::max(1, F_ / opt_.chunkFrames) : 1;
    size = (F_ + count - 1) / count;
  }
  /// Poses every frame — chunk by chunk for a long motion, never all frames' points at once —
  /// and keeps the points findPivots needs. One chunk: X_ then holds all frames.
  void poseForPivots() {
    forwardDecoder();
    int count, size;
    chunking(count, size);
    for (int a = 0; a < F_; a += size) {
      forwardRows(a, count == 1 ? F_ : std::min(size, F_ - a));
      gatherPivotPoints();
    }
  }

  /// Runs of equal labels and each run's target (mean sole position over the run).
  template <class Ankle> void buildRuns(const std::vector<int>& lab, const Ankle& ankle) {
    for (int b = 0; b < F_;) {
      int e = b + 1;
      while (e < F_ && lab[e] == lab[b]) ++e;
      Run run;
      run.begin = b, run.end = e, run.foot = lab[b];
      const std::vector<int>& sole = part_[run.foot];
      run.target = Points::Zero(int(sole.size()), 3);
      run.lowAnkle = 1e30f;
      const std::size_t off = 2 + (run.foot ? part_[0].size() : 0);
      for (int f = b; f < e; ++f) {
        const Vec3* pp = &pivotPts_[std::size_t(f) * pivotWidth()];
        for (std::size_t v = 0; v < sole.size(); ++v) run.target.row(int(v)) += pp[off + v].transpose();
        run.lowAnkle = std::min({run.lowAnkle, ankle(f, 0)[1], ankle(f, 1)[1]});
      }
      run.target /= float(e - b);
      runs_.push_back(std::move(run));
      b = e;
    }
  }

  /// Energies at the current variables with `st`'s weights; if wantGrad, the weighted gradient is
  /// left in the parameters' grad (zeroed first).
  MotionEnergies evaluate(const MotionStage& st, bool wantGrad, bool newPivots, int iteration = 0) {
    if (newPivots) {  // a new stage (or a one-off evaluation): new runs, fresh contact queries
      poseForPivots();
      findPivots();
      nearestValid_ = false;
    }
    ++prof.evaluations;
    MotionEnergies e;
    Tensor& dX = dX_;
    float* G = nullptr;
    auto grad = [&](int f, int i) { return Eigen::Map<Vec3>(G + (std::size_t(f - xBase_) * P_ + i) * 3); };
    if (!newPivots) forwardDecoder();  // (newPivots: poseForPivots decoded them)
    if (wantGrad) {
      for (nn::Parameter* p : params()) p->grad.data.setZero();
      dPose6_.resize(pose6_.shape());
      dPose6_.data.setZero();
    }

    // Frames in chunks of opt.chunkFrames (+ one halo frame for the smoothness pair that
    // crosses into the next chunk): pose a chunk, take every term of each of its frames
    // (collision, contact, the smoothness pairs (f−1, f), the pivot pulls) and backpropagate it,
    // so a long motion's tape, points and gradients stay chunk-sized and in cache (at 60 s they
    // were 25 MB each per pass). Each term keeps its own accumulators in frame order.
    const double S = double(sample_.size());
    double colSum = 0, colFrac = 0;
    auto maskOf = [&](int f) {
      return pb_.contactParts.empty() ? std::uint32_t(kContactFeet) : pb_.contactParts[f];
    };
    auto countOf = [&](std::uint32_t mask) {
      int n = 0;
      for (int k = 0; k < kContactPartCount; ++k)
        if (mask & (1u << k)) n += int(part_[k].size());
      return n;
    };
    int active = 0;
    double contSum = 0;
    const float sig = opt_.contactSigma;
    bool requery = false;
    if (pb_.contacts) {
      for (int f = 0; f < F_; ++f) active += countOf(maskOf(f)) > 0;
      // contactRefresh > 1 reuses the previous nearest samples between re-queries (ICP-style)
      requery = !nearestValid_ || iteration % std::max(1, opt_.contactRefresh) == 0;
      nearestValid_ = true;
      if (nearest_.size() != std::size_t(F_) * V_) {
        nearest_.assign(std::size_t(F_) * V_, Vec3::Zero());
        nearestSample_.assign(std::size_t(F_) * V_, -1);
      }
    }
    const float wSmooth = F_ > 1 ? st.smooth / float(F_ - 1) : 0.f;
    const std::vector<int>* smoothLists[3] = {&sample_, &part_[0], &part_[1]};
    double smoothS[3] = {0, 0, 0};
    double footS = 0, lift = 0;
    const float wf = st.foot / float(F_);
    auto pull = [&](int f, int foot, const Points& target) {
      const std::vector<int>& sole = part_[foot];
      if (sole.empty()) return;
      double a = 0;
      const float w = 2.f * wf / float(sole.size());
      for (std::size_t v = 0; v < sole.size(); ++v) {
        const Vec3 d = point(f, sole[v]) - target.row(int(v)).transpose();
        a += d.squaredNorm();
        if (wantGrad && st.foot != 0) grad(f, sole[v]) += w * d;
      }
      footS += a / sole.size();
    };
    std::size_t run = 0;  // the pivot run holding frame f
    std::size_t footRun[2] = {0, 0};  // contact mode: each foot's next run
    int nChunks, chunk;  // 1831 frames at chunkFrames 96: 19 chunks of ≤ 97; 184: one
    chunking(nChunks, chunk);
    double anchorS = 0;
    for (int ca = 0; ca < F_; ca += chunk) {
      const int cb = std::min(F_, ca + chunk), ce = std::min(F_, cb + 1);  // frames [ca, cb), rows to ce
      // Every chunk poses the same number of rows (the last starts early; its extra leading rows
      // take no terms): tape buffers, points and gradients keep their sizes, so nothing is
      // reallocated (and page-faulted in) between chunks.
      const int ra = nChunks > 1 ? std::max(0, ce - (chunk + 1)) : 0;
      if (!(newPivots && nChunks == 1)) forwardRows(ra, ce - ra);  // (newPivots posed them all)
      auto tE = Clock::now();
      if (wantGrad) {
        dX.resize(X_.shape());
        dX.data.setZero();
        G = dX.ptr();
      }
      for (int f = ca; f < ce; ++f) {
        const bool own = f < cb;  // the halo frame only closes the smoothness pair (cb − 1, cb)
        // ---- collision
        if (pb_.sdf && own) {
          double s = 0;
          hits_.clear();
          for (std::size_t k = 0; k < sample_.size(); ++k) {
            const int i = sample_[k];
            const Vec3 x = point(f, i);
            // Skip the lookup while the vertex provably stays outside: the trilinear field of a
            // distance grid changes by at most √3 per metre, so a vertex that was d_last away and
            // moved less than (d_last − 2 voxels)/2 since cannot have reached the surface (factor
            // and margin cover the far field's one-voxel approximation). Exact: the skipped
            // vertices contribute nothing either way.
            SdfCache& c = sdfCache_[std::size_t(f) * sample_.size() + k];
            if (opt_.sdfSkip) {  // d_last − 2|Δx| > margin, squared (no square root per vertex)
              const float room = c.d - sdfSkipMargin_;
              if (room > 0 && 4.f * (x - c.x).squaredNorm() < room * room) continue;
            }
            Vec3 g;
            const float d = pb_.sdf->distance(x, g);
            c.x = x, c.d = d;
            if (d < 0) {
              // |d|, rounded to d²/2h within kColSoft of the surface: no kink where a vertex enters
              const float a = -d;
              if (a < kColSoft)
                s += a * a / (2 * kColSoft), hits_.push_back({i, (a / kColSoft) * g});
              else
                s += a - kColSoft / 2, hits_.push_back({i, g});
            }
          }
          const int n = int(hits_.size());
          if (n > 0) {
            // penetration depth summed per 100 sample vertices: continuous in the vertices (a mean
            // over the penetrating ones only jumps whenever a vertex crosses the surface)
            colSum += kColScale * s / S;
            colFrac += double(n) / S;
            if (wantGrad && st.collision != 0) {
              const float w = st.collision * kColScale / float(S * F_);
              for (const Hit& h : hits_) grad(f, h.i) -= w * h.g;
            }
          }
        }

        // ---- contact
        if (pb_.contacts && active > 0 && own) {
          const std::uint32_t mask = maskOf(f);
          const int n = countOf(mask);
          if (n > 0) {
            const float w = st.contact / float(active * n);
            double s = 0;
            for (int k = 0; k < kContactPartCount; ++k) {
              if (!(mask & (1u << k))) continue;
              for (int i : part_[k]) {
                const Vec3 x = point(f, i);
                Vec3& near = nearest_[std::size_t(f) * V_ + i];
                int& hint = nearestSample_[std::size_t(f) * V_ + i];
                if (requery) {  // the last answer bounds the search: the vertex moved little since
                  const ContactHit h = pb_.contacts->nearestSurface(x, hint);
                  near = h.point, hint = h.sample;
                }
                const Vec3 dv = x - near;  // the sample is held constant
                const float q = std::sqrt(dv.squaredNorm() + 1e-4f);
                s += q / (q + sig);
                if (wantGrad && st.contact != 0) grad(f, i) += (w * sig / ((q + sig) * (q + sig) * q)) * dv;
              }
            }
            contSum += s / n;
          }
        }

        // ---- smoothness (sample vertices + each sole): the pair (f − 1, f), within the chunk's rows
        if (f > ca)
          for (int l = 0; l < 3; ++l) {
            const std::vector<int>& idx = *smoothLists[l];
            if (idx.empty()) continue;
            const float w = 2.f * wSmooth / float(idx.size());
            if (contiguous_[l]) {  // consecutive points (the vertex sample): one vectorized pass
              const int n = 3 * int(idx.size());
              Eigen::Map<const Eigen::VectorXf> x1(xPtr_ + (std::size_t(f - xBase_) * P_ + idx[0]) * 3, n);
              Eigen::Map<const Eigen::VectorXf> x0(xPtr_ + (std::size_t(f - 1 - xBase_) * P_ + idx[0]) * 3, n);
              smoothS[l] += double((x1 - x0).squaredNorm());
              if (wantGrad && st.smooth != 0) {
                Eigen::Map<Eigen::VectorXf>(G + (std::size_t(f - xBase_) * P_ + idx[0]) * 3, n) += w * (x1 - x0);
                Eigen::Map<Eigen::VectorXf>(G + (std::size_t(f - 1 - xBase_) * P_ + idx[0]) * 3, n) -= w * (x1 - x0);
              }
              continue;
            }
            double s = 0;
            for (int i : idx) {
              const Vec3 d = point(f, i) - point(f - 1, i);
              s += d.squaredNorm();
              if (wantGrad && st.smooth != 0) {
                grad(f, i) += w * d;
                grad(f - 1, i) -= w * d;
              }
            }
            smoothS[l] += s;
          }

        // ---- foot (pivot runs): frame f's pull, at a run's last frame the pull to the next run's
        // target, and at its middle frame the swing ankle's lift
        if (!pb_.footContacts.empty() && own)
          for (int k = 0; k < 2; ++k) {
            const std::vector<Run>& rs = footRuns_[k];
            while (footRun[k] < rs.size() && f >= rs[footRun[k]].end) ++footRun[k];
            if (footRun[k] < rs.size() && f >= rs[footRun[k]].begin) pull(f, k, rs[footRun[k]].target);
          }
        if (!runs_.empty() && own) {
          while (run + 1 < runs_.size() && f >= runs_[run].end) ++run;
          const Run& r = runs_[run];
          pull(f, r.foot, r.target);
          if (f == r.end - 1 && run + 1 < runs_.size()) pull(f, runs_[run + 1].foot, runs_[run + 1].target);
          if (f == (r.begin + r.end - 1) / 2) {
            const int ja = V_ + (r.foot ? kLeftAnkle : kRightAnkle);  // the swing foot's ankle
            const float d = point(f, ja)[1] - r.lowAnkle;
            lift += double(d) * d;
            if (wantGrad && st.foot != 0) grad(f, ja)[1] += st.foot * opt_.footLift * 2.f * d / float(runs_.size());
          }
        }
      }

      // ---- soft anchors of this chunk
      if (!opt_.hardAnchors && !pb_.anchors.empty() && !sample_.empty()) {
        const float w = 2.f * opt_.anchor / float(pb_.anchors.size() * sample_.size());
        for (int f : pb_.anchors) {
          if (f < ca || f >= cb) continue;
          for (int i : sample_) {
            const Vec3 d = point(f, i) - Eigen::Map<const Vec3>(inputX_.ptr() + (std::size_t(f) * P_ + i) * 3);
            anchorS += d.squaredNorm();
            if (wantGrad) grad(f, i) += w * d;
          }
        }
      }
      prof.energies += since(tE);
      if (wantGrad) {
        auto tB = Clock::now();
        tape_.backwardSwap(X_, dX);  // accumulates into the variables' rows; dX is re-zeroed next chunk
        // the chunk's pose gradient into the decoder's (+=: a halo row is the next chunk's first)
        dPose6_.data.middleRows(ra, ce - ra) += tape_.grad(poseRows_).data;
        prof.backward += since(tB);
      }
    }
    if (wantGrad) {  // the decoder's backward, all frames at once, into Z's gradient
      auto tB = Clock::now();
      decTape_.backwardSwap(pose6_, dPose6_);
      prof.backward += since(tB);
    }
    if (pb_.sdf) {
      e.collision = colSum / F_;
      e.penetratingFraction = colFrac / F_;
    }
    if (pb_.contacts && active > 0) e.contact = contSum / active;
    if (F_ > 1) {
      double sum = 0;
      for (int l = 0; l < 3; ++l)
        if (!smoothLists[l]->empty()) sum += smoothS[l] / smoothLists[l]->size();
      e.smooth = sum / (F_ - 1);
    }
    if (!runs_.empty()) e.foot = footS / F_ + opt_.footLift * lift / runs_.size();
    if (!pb_.footContacts.empty()) e.foot = footS / F_;

    if (!opt_.hardAnchors && !pb_.anchors.empty() && !sample_.empty())
      e.anchor = anchorS / (pb_.anchors.size() * sample_.size());
    auto tE = Clock::now();

    // ---- prior and input terms act on the variables directly
    {
      double sp = 0, si = 0;
      const float wp = 2.f * opt_.prior / float(F_ * kPoseLatent), wi = opt_.input / float(F_ * kVars);
      for (int f = 0; f < F_; ++f) {
        const MotionFrame& in = input_[f];
        auto l1 = [&](nn::Parameter& P, int width, int j, float x0) {
          // Charbonnier instead of |d|: the same pull away from 0, but a continuous gradient, so
          // a variable resting at its input does not flip ±λ each step on rounding noise
          // (which Adam amplified into cm-scale run-to-run differences).
          const float d = P.value.ptr()[width * f + j] - x0, q = std::sqrt(d * d + kL1Delta * kL1Delta);
          si += q - kL1Delta;
          if (wantGrad) P.grad.ptr()[width * f + j] += wi * d / q;
        };
        for (int j = 0; j < 3; ++j) l1(T_, 3, j, in.t[j]);
        for (int j = 0; j < 6; ++j) l1(R_, 6, j, in.r[j]);
        for (int j = 0; j < 2 * kHandPca; ++j) l1(H_, 2 * kHandPca, j, in.h[j]);
        for (int j = 0; j < kPoseLatent; ++j) {
          l1(Z_, kPoseLatent, j, in.p[j]);
          const float z = Z_.value.ptr()[kPoseLatent * f + j];
          sp += double(z) * z;
          if (wantGrad) Z_.grad.ptr()[kPoseLatent * f + j] += wp * z;
        }
      }
      e.prior = sp / (F_ * kPoseLatent);
      e.input = si / (F_ * kVars);
    }
    prof.energies += since(tE);
    e.total = st.foot * e.foot + st.collision * e.collision + st.contact * e.contact + st.smooth * e.smooth +
              opt_.prior * e.prior + opt_.input * e.input + (opt_.hardAnchors ? 0.0 : opt_.anchor * e.anchor);
    return e;
  }

  const std::vector<int>& pivot() const { return pivot_; }
  /// The next findPivots labels from the current motion even with pivotLabelsOnce.
  void relabelPivots() { labelsFixed_ = false; }
  nn::Tensor& paramValue(int k) { return params()[k]->value; }

 private:
  struct Hit {
    int i;
    Vec3 g;
  };
  struct SdfCache {
    Vec3 x = Vec3::Zero();
    float d = -1;  // < 0: no lookup yet
  };

  void validate() const {
    if (!pb_.model) throw Error("optimizeMotion: no body model");
    if (!pb_.prior) throw Error("optimizeMotion: no pose prior");
    if (pb_.frames.empty()) throw Error("optimizeMotion: no frames");
    if (!pb_.beta.allFinite()) throw Error("optimizeMotion: beta contains NaN or infinity");
    for (std::size_t f = 0; f < pb_.frames.size(); ++f) {
      const MotionFrame& m = pb_.frames[f];
      if (!m.t.allFinite() || !m.r.allFinite() || !m.p.allFinite() || !m.h.allFinite())
        throw Error("optimizeMotion: frame " + std::to_string(f) + " contains NaN or infinity");
    }
    for (int a : pb_.anchors)
      if (a < 0 || a >= int(pb_.frames.size()))
        throw Error("optimizeMotion: anchor frame " + std::to_string(a) + " out of range (" +
                    std::to_string(pb_.frames.size()) + " frames)");
    if (!pb_.footContacts.empty() && pb_.footContacts.size() != pb_.frames.size())
      throw Error("optimizeMotion: footContacts has " + std::to_string(pb_.footContacts.size()) + " frames, the motion " +
                  std::to_string(pb_.frames.size()));
    if (!pb_.contactParts.empty() && pb_.contactParts.size() != pb_.frames.size())
      throw Error("optimizeMotion: contactParts has " + std::to_string(pb_.contactParts.size()) +
                  " entries for " + std::to_string(pb_.frames.size()) + " frames");
    for (const MotionStage& s : opt_.stages)
      if (s.iterations < 0 || !(s.lr > 0)) throw Error("optimizeMotion: a stage needs iterations >= 0 and lr > 0");
    if (opt_.sampleVertices < 1) throw Error("optimizeMotion: sampleVertices must be >= 1");
    if (opt_.chunkFrames < 0) throw Error("optimizeMotion: chunkFrames must be >= 0");
    if (!(opt_.contactSigma > 0)) throw Error("optimizeMotion: contactSigma must be > 0");
  }

  void buildLayout() {
    const BodyModel& m = *pb_.model;
    const int V = m.numVertices();
    std::vector<int> slot(V, -1);
    std::vector<int> verts;
    auto use = [&](int v) {
      if (slot[v] < 0) slot[v] = int(verts.size()), verts.push_back(v);
      return slot[v];
    };
    const int stride = std::max(1, V / std::max(1, opt_.sampleVertices));
    for (int v = 0; v < V; v += stride) sample_.push_back(use(v));
    std::uint32_t wanted = kContactFeet;  // the soles serve E_foot and E_smooth too
    for (std::uint32_t mask : pb_.contactParts) wanted |= mask;
    for (int k = 0; k < kContactPartCount; ++k) {
      if (!(wanted & (1u << k))) continue;
      auto it = m.contactParts.find(kPartNames[k]);
      if (it == m.contactParts.end() || it->second.empty()) {
        if (k < 2) continue;  // a body without soles: no E_foot; contact on feet then has no vertices
        throw Error(std::string("optimizeMotion: the body has no contact part '") + kPartNames[k] + "'");
      }
      for (int v : strided(it->second, opt_.partVertices)) part_[k].push_back(use(v));
    }
    if (pb_.sdf) {
      sdfCache_.assign(pb_.frames.size() * sample_.size(), SdfCache());
      sdfSkipMargin_ = 2.f * pb_.sdf->voxel();
    }
    V_ = int(verts.size());
    P_ = V_ + kJoints;
    const std::vector<int>* lists[3] = {&sample_, &part_[0], &part_[1]};
    for (int l = 0; l < 3; ++l) {
      contiguous_[l] = !lists[l]->empty();
      for (std::size_t k = 0; k < lists[l]->size(); ++k)
        if ((*lists[l])[k] != (*lists[l])[0] + int(k)) contiguous_[l] = false;
    }
    ctx_ = std::make_shared<BodyOpContext>(m, BodyOpConfig{verts, true});
  }

  Vec3 point(int f, int i) const { return Eigen::Map<const Vec3>(xPtr_ + (std::size_t(f - xBase_) * P_ + i) * 3); }

  const MotionProblem& pb_;
  const MotionOptimizerOptions& opt_;
  int F_ = 0, V_ = 0, P_ = 0;
  std::vector<int> sample_;
  std::array<std::vector<int>, kContactPartCount> part_;
  std::shared_ptr<BodyOpContext> ctx_;
  Tensor beta_;
  nn::Parameter T_, R_, Z_, H_;
  std::vector<MotionFrame> input_;
  std::vector<char> anchored_;
  nn::Tape tape_, decTape_;  // a chunk's body and energies; the decoder over all frames
  Var X_, pose6_, poseRows_;  // chunk points; decoded poses (decTape_); the chunk's rows of them (tape_)
  Tensor dPose6_;             // gradient of the decoded poses, all frames
  Tensor poseScratch_, handScratch_;  // a chunk's rows of the decoded poses / of the hand PCA
  const float* xPtr_ = nullptr;  // X_'s values (valid until the next forward)
  int xBase_ = 0, xRows_ = 0;    // X_ holds frames [xBase_, xBase_ + xRows_)
  bool contiguous_[3] = {false, false, false};  // smoothness lists that are consecutive point slots
  Tensor inputX_, dX_;
  std::vector<Run> runs_;
  std::vector<Vec3> pivotPts_;  // per frame: both ankles and the soles' vertices (gatherPivotPoints)
  std::vector<int> pivot_;
  std::vector<Run> footRuns_[2];  // contact mode
  bool labelsFixed_ = false;  // findPivots has labelled the frames
  bool handGradient_ = false;
  std::vector<Vec3> nearest_;  // per frame × body point: nearest contact sample of the last query
  std::vector<int> nearestSample_;  // its sample index (the next query's hint)
  bool nearestValid_ = false;
  std::vector<Hit> hits_;  // penetrating vertices of one frame (reused)
  std::vector<SdfCache> sdfCache_;  // per frame × sample vertex: position and distance at the last lookup
  float sdfSkipMargin_ = 0;
};

}  // namespace

const char* contactPartName(int k) {
  if (k < 0 || k >= kContactPartCount) throw Error("contactPartName: part " + std::to_string(k) + " out of range");
  return kPartNames[k];
}

MotionOptimizerResult optimizeMotion(const MotionProblem& problem, const MotionOptimizerOptions& options,
                                     const std::function<void(const MotionEnergies&)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (options.stages.empty()) throw Error("optimizeMotion: no stages");
  Engine eng(problem, options);
  MotionOptimizerResult res;
  {
    eng.setFrames(problem.frames);
    res.before = eng.evaluate(options.stages.front(), false, true);
  }
  // One Adam across the stages (only lr changes): a fresh one would take a sign step, ±lr on
  // every variable however small its gradient, at each stage start.
  nn::AdamOptions ao;
  nn::Adam adam(eng.optimized(), ao);
  for (std::size_t s = 0; s < options.stages.size(); ++s) {
    const MotionStage& st = options.stages[s];
    const auto ts = std::chrono::steady_clock::now();
    adam.setLr(st.lr);
    for (int it = 0; it < st.iterations; ++it) {
      MotionEnergies e = eng.evaluate(st, true, it == 0, it);
      e.stage = int(s), e.iteration = it;
      res.history.push_back(e);
      if (progress) progress(e);
      if (options.hardAnchors)
        for (int f = 0; f < eng.frames(); ++f)
          if (eng.anchored(f))
            for (nn::Parameter* p : eng.optimized()) p->grad.data.row(f).setZero();
      const auto ta = std::chrono::steady_clock::now();
      adam.step();
      eng.prof.adam += std::chrono::duration<double>(std::chrono::steady_clock::now() - ta).count();
    }
    eng.prof.stageSeconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count());
    if (!res.history.empty() && int(s) == int(options.stages.size()) - 1) res.pivot = eng.pivot();
  }
  res.frames = eng.current();
  eng.relabelPivots();
  res.after = eng.evaluate(options.stages.back(), false, true);  // pivots of the result itself
  res.after.stage = int(options.stages.size()) - 1;
  res.after.iteration = options.stages.back().iterations;
  if (res.pivot.empty()) res.pivot = eng.pivot();
  res.profile = eng.prof;
  res.bodies = decodeMotionFrames(*problem.prior, res.frames, problem.beta);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

MotionEnergies evaluateMotion(const MotionProblem& problem, const std::vector<MotionFrame>& frames,
                              const MotionStage& stage, const MotionOptimizerOptions& options,
                              std::vector<MotionFrame>* gradient, bool pivotsFromProblem) {
  Engine eng(problem, options);
  eng.setHandGradient(gradient != nullptr);
  if (frames.size() != problem.frames.size())
    throw Error("evaluateMotion: " + std::to_string(frames.size()) + " frames for a problem of " +
                std::to_string(problem.frames.size()));
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const MotionFrame& m = frames[f];
    if (!m.t.allFinite() || !m.r.allFinite() || !m.p.allFinite() || !m.h.allFinite())
      throw Error("evaluateMotion: frame " + std::to_string(f) + " contains NaN or infinity");
  }
  if (pivotsFromProblem) {  // as at a stage start: pivot runs and targets from the problem's frames
    eng.poseForPivots();
    eng.findPivots();
  }
  eng.setFrames(frames);
  MotionEnergies e = eng.evaluate(stage, gradient != nullptr, !pivotsFromProblem);
  if (gradient) *gradient = eng.gradients();
  return e;
}

std::vector<MotionFrame> encodeMotionFrames(const PosePrior& prior, const std::vector<BodyParams>& bodies) {
  std::vector<MotionFrame> out(bodies.size());
  for (std::size_t f = 0; f < bodies.size(); ++f) {
    out[f].t = bodies[f].t;
    out[f].r = bodies[f].r;
    out[f].p = prior.encodeMean(bodies[f].pose);
    out[f].h = bodies[f].hands;
  }
  return out;
}

std::vector<BodyParams> decodeMotionFrames(const PosePrior& prior, const std::vector<MotionFrame>& frames,
                                           const Eigen::Matrix<float, kBetas, 1>& beta) {
  std::vector<BodyParams> out(frames.size());
  if (frames.empty()) return out;
  // one batched decode instead of one tape per frame
  nn::Tape tape;
  Tensor z(Shape{int(frames.size()), kPoseLatent});
  for (std::size_t f = 0; f < frames.size(); ++f)
    for (int k = 0; k < kPoseLatent; ++k) z.ptr()[f * kPoseLatent + k] = frames[f].p[k];
  Var y = prior.decode(tape, tape.constant(z));
  for (std::size_t f = 0; f < frames.size(); ++f) {
    BodyParams& b = out[f];
    b.t = frames[f].t;
    b.r = frames[f].r;
    b.hands = frames[f].h;
    b.beta = beta;
    for (int j = 0; j < kBodyJoints; ++j) {
      const Mat3 R = rot6dToMatrix(y.value().ptr() + f * kPoseDim + 6 * j);
      matrixToRot6d<float>(R, b.pose.data() + 6 * j);
    }
  }
  return out;
}

}  // namespace lm
