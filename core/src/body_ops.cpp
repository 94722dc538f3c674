// Differentiable body and scene ops (see body_ops.h).
#include "longmotion/body_ops.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>

#include "longmotion/nn/ops.h"
#include "longmotion/rotations.h"

namespace lm {

using nn::Shape;
using nn::Tensor;
using nn::Var;

BodyOpContext::BodyOpContext(const BodyModel& model, BodyOpConfig config)
    : model_(&model), config_(std::move(config)) {
  const int V = model.numVertices();
  if (config_.vertices.empty()) {
    subset_.resize(V);
    for (int v = 0; v < V; ++v) subset_[v] = v;
  } else {
    for (int v : config_.vertices)
      if (v < 0 || v >= V)
        throw Error("body op: vertex index " + std::to_string(v) + " out of range (body has " +
                    std::to_string(V) + " vertices)");
    subset_ = config_.vertices;
  }
  ws = makeWorkspace(model);
  rest.resize(static_cast<int>(subset_.size()), 3);
  dPosed.resize(static_cast<int>(subset_.size()), 3);
  inflBegin.assign(kJoints + 1, 0);
  for (int v : subset_)
    for (int k = 0; k < kMaxInfluences; ++k)
      if (model.skinWeights(v, k) != 0.0f) ++inflBegin[model.skinJoints(v, k) + 1];
  for (int j = 0; j < kJoints; ++j) inflBegin[j + 1] += inflBegin[j];
  inflVertex.resize(inflBegin[kJoints]);
  inflWeight.resize(inflBegin[kJoints]);
  std::vector<int> fill(inflBegin.begin(), inflBegin.end() - 1);
  for (int i = 0; i < int(subset_.size()); ++i)
    for (int k = 0; k < kMaxInfluences; ++k) {
      const float w = model.skinWeights(subset_[i], k);
      if (w == 0.0f) continue;
      const int e = fill[model.skinJoints(subset_[i], k)]++;
      inflVertex[e] = i, inflWeight[e] = w;
    }
}

namespace {

using JointMat = Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor>;

// 4 floats as one SIMD register with the compilers' vector extensions: SSE/AVX natively and
// simd128 in WebAssembly, where Eigen 3.4 has no vector backend and its Vector4f ran scalar.
typedef float f4 __attribute__((vector_size(16), aligned(4)));
inline f4 splat4(float x) { return f4{x, x, x, x}; }
inline f4 load4(const float* p) {
  f4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store4(float* p, f4 v) { std::memcpy(p, &v, sizeof v); }

void requireFinite(const Tensor& x, const char* what) {
  if (!x.data.allFinite()) throw Error(std::string("body op: ") + what + " contains NaN or infinity");
}

class BodyPointsOp : public nn::CustomOp {
 public:
  BodyPointsOp(std::shared_ptr<BodyOpContext> ctx, bool hasBeta) : ctx_(std::move(ctx)), hasBeta_(hasBeta) {}
  std::string name() const override { return "body_points"; }

  void forward(const std::vector<const Tensor*>& in, Tensor& out) override {
    BodyOpContext& c = *ctx_;
    const int B = in[0]->shape.rows();
    const int Vs = c.vertexCount();
    out.resize(Shape{B, c.pointCount(), 3});
    // Save each row's kinematics for backward when the rest vertices are the same for all rows
    // (no pose correctives, one β): backward then skips recomputing them.
    saved_ = !c.model().hasCorrectives() && (!hasBeta_ || in[4]->shape.rows() == 1);
    stamp_ = ++c.nextStamp;
    if (saved_) {
      c.rowGlobalR.resize(std::size_t(B) * kJoints);
      c.rowLocalR.resize(std::size_t(B) * kJoints);
      c.rowHandAxisAngle.resize(std::size_t(B) * 2 * kHandJoints);
      c.rowStamp = stamp_;
    }
    for (int b = 0; b < B; ++b) {
      rowForward(in, b, !saved_ || b == 0);
      if (saved_ && b == 0) fillInfluences();  // every row shares this rest pose
      if (saved_) {
        std::copy(c.ws.globalR.begin(), c.ws.globalR.end(), c.rowGlobalR.begin() + std::size_t(b) * kJoints);
        std::copy(c.ws.localR.begin(), c.ws.localR.end(), c.rowLocalR.begin() + std::size_t(b) * kJoints);
        std::copy(c.ws.handAxisAngle.begin(), c.ws.handAxisAngle.end(),
                  c.rowHandAxisAngle.begin() + std::size_t(b) * 2 * kHandJoints);
      }
      const Vec3& t = c.params.t;
      float* o = out.ptr() + std::size_t(b) * c.pointCount() * 3;
      const int* jj = c.model().skinJoints.data();
      const float* ww = c.model().skinWeights.data();
      // Transforms as 4×4 column-major with a zero last row: each column is one 4-float SIMD
      // register, so y = Σ w (A p) stays in registers (a blended 3×4 went through the stack).
      for (int j = 0; j < kJoints; ++j)
        for (int col = 0; col < 4; ++col) {
          const Affine34& M = c.ws.skin[j];
          A_[j][col] = f4{M(0, col), M(1, col), M(2, col), 0.0f};
        }
      const f4 t4{t[0], t[1], t[2], 0.0f};
      // One 4-float store per vertex (its 4th lane lands on the next point's x, written after):
      // extracting three scalars went through the stack. The last point is stored by lanes.
      const int wide = c.config().joints ? Vs : Vs - 1;
      for (int i = 0; i < Vs; ++i) {
        const int v = c.subset()[i];
        const float p0 = c.rest(i, 0), p1 = c.rest(i, 1), p2 = c.rest(i, 2);
        f4 y = t4;
        for (int k = 0; k < kMaxInfluences; ++k) {
          const float w = ww[4 * v + k];
          if (w == 0.0f) continue;
          const std::array<f4, 4>& A = A_[jj[4 * v + k]];
          y += splat4(w) * (A[0] * splat4(p0) + A[1] * splat4(p1) + A[2] * splat4(p2) + A[3]);
        }
        if (i < wide)
          store4(o + 3 * i, y);
        else
          o[3 * i] = y[0], o[3 * i + 1] = y[1], o[3 * i + 2] = y[2];
      }
      if (c.config().joints)
        for (int j = 0; j < kJoints; ++j)
          for (int a = 0; a < 3; ++a) o[3 * (Vs + j) + a] = c.ws.joints(j, a);
    }
  }

  void backward(const std::vector<const Tensor*>& in, const Tensor&, const Tensor& dOut,
                const std::vector<Tensor*>& dIn) override {
    if (!dIn[0] && !dIn[1] && !dIn[2] && !dIn[3]) return;
    BodyOpContext& c = *ctx_;
    const BodyModel& model = c.model();
    BodyWorkspace& ws = c.ws;
    const int B = in[0]->shape.rows();
    const int Vs = c.vertexCount();
    const bool correctives = model.hasCorrectives();
    // the forward's saved kinematics, unless another forward on this context has run since
    const bool saved = saved_ && c.rowStamp == stamp_;
    if (saved) {  // ws may hold another β's shape: restore this op's J(β) and rest subset
      rowForward(in, 0, true);
    }
    const int* jj = model.skinJoints.data();
    const float* ww = model.skinWeights.data();
    for (int b = 0; b < B; ++b) {
      if (!saved) {  // recompute the kinematics (and, without correctives, w·[p; 1]) of this row
        rowForward(in, b, true);
        if (!correctives) fillInfluences();
      }
      const Mat3* globalR = saved ? &c.rowGlobalR[std::size_t(b) * kJoints] : ws.globalR.data();
      const Mat3* localR = saved ? &c.rowLocalR[std::size_t(b) * kJoints] : ws.localR.data();
      const Vec3* handAA = saved ? &c.rowHandAxisAngle[std::size_t(b) * 2 * kHandJoints] : ws.handAxisAngle.data();
      const float* g = dOut.ptr() + std::size_t(b) * c.pointCount() * 3;
      Vec3 dt = Vec3::Zero();
      for (int i = 0; i < Vs; ++i) dt += Eigen::Map<const Vec3>(g + 3 * i);
      // skinning, reversed (same algebra as bodyBackward's sparse path, on the subset only):
      // d(A_j) = Σ_v w_vj g_v [p_v; 1]ᵀ
      if (!correctives) {
        // joint-major: each joint's 3×4 gradient stays in three 4-wide registers
        for (int j = 0; j < kJoints; ++j) {
          f4 r0 = splat4(0.0f), r1 = r0, r2 = r0;
          for (int e = c.inflBegin[j]; e < c.inflBegin[j + 1]; ++e) {
            const int i = c.inflVertex[e];
            const f4 u = load4(&c.inflU[4 * e]);
            r0 += splat4(g[3 * i]) * u;
            r1 += splat4(g[3 * i + 1]) * u;
            r2 += splat4(g[3 * i + 2]) * u;
          }
          for (int col = 0; col < 4; ++col) dA_[j](0, col) = r0[col], dA_[j](1, col) = r1[col], dA_[j](2, col) = r2[col];
        }
      } else {
        for (int k = 0; k < kJoints; ++k) dA_[k].setZero();
        for (int i = 0; i < Vs; ++i) {
          const int v = c.subset()[i];
          const Vec3 gv(g[3 * i], g[3 * i + 1], g[3 * i + 2]);
          const float p0 = c.rest(i, 0), p1 = c.rest(i, 1), p2 = c.rest(i, 2);
          const Eigen::Vector4f g4(gv[0], gv[1], gv[2], 0.0f);
          Mat3 MR = Mat3::Zero();
          for (int k = 0; k < kMaxInfluences; ++k) {
            const float w = ww[4 * v + k];
            if (w == 0.0f) continue;
            const int j = jj[4 * v + k];
            const Eigen::Vector4f wg = w * g4;  // d(A_j) += w g [p; 1]ᵀ, one column register at a time
            Eigen::Matrix4f& D = dA_[j];
            D.col(0) += wg * p0;
            D.col(1) += wg * p1;
            D.col(2) += wg * p2;
            D.col(3) += wg;
            MR += w * ws.skin[j].leftCols<3>();
          }
          c.dPosed.row(i) = (MR.transpose() * gv).transpose();
        }
      }
      const JointMat* dJ = nullptr;
      JointMat dJoints;
      if (c.config().joints) {
        for (int j = 0; j < kJoints; ++j)
          for (int a = 0; a < 3; ++a) dJoints(j, a) = g[3 * (Vs + j) + a];
        dt += dJoints.colwise().sum().transpose();
        dJ = &dJoints;
      }
      // skinning transforms → global transforms (A.R = Rg, A.t = Tg − Rg·J), then kinematics
      // reversed: parents precede children in the SMPL-X order. Mirrors bodyBackward, which
      // cannot take a vertex subset (its reverse skinning walks all V vertices).
      const JointMat& J = ws.restJoints;
      for (int k = 0; k < kJoints; ++k) {
        const Vec3 dT = dA_[k].col(3).head<3>();
        ws.dGlobalR[k] = dA_[k].topLeftCorner<3, 3>() - dT * J.row(k);
        ws.dGlobalT[k] = dT;
        if (dJ) ws.dGlobalT[k] += dJ->row(k).transpose();
      }
      std::array<Mat3, kJoints> dLocalR;
      for (int i = kJoints - 1; i >= 1; --i) {
        const int pa = kJointParents[i];
        const Vec3 rel = (J.row(i) - J.row(pa)).transpose();
        dLocalR[i].noalias() = globalR[pa].transpose() * ws.dGlobalR[i];
        ws.dGlobalR[pa].noalias() += ws.dGlobalR[i] * localR[i].transpose();
        ws.dGlobalR[pa].noalias() += ws.dGlobalT[i] * rel.transpose();
        ws.dGlobalT[pa] += ws.dGlobalT[i];
      }
      dLocalR[0] = ws.dGlobalR[0];
      if (correctives) {
        // v_posed = v_shaped + P · f(R), P restricted to the subset's rows
        Eigen::Matrix<float, kPoseFeatures, 1> df = Eigen::Matrix<float, kPoseFeatures, 1>::Zero();
        for (int i = 0; i < Vs; ++i) {
          const int v = c.subset()[i];
          df.noalias() += model.poseDirs.middleRows(3 * v, 3).transpose() * c.dPosed.row(i).transpose();
        }
        for (int j = 1; j < kJoints; ++j)
          for (int r = 0; r < 3; ++r)
            for (int cc = 0; cc < 3; ++cc) dLocalR[j](r, cc) += df[9 * (j - 1) + 3 * r + cc];
      }
      if (dIn[0])
        for (int a = 0; a < 3; ++a) dIn[0]->ptr()[3 * b + a] += dt[a];
      if (dIn[1]) rot6dToMatrixBackward(in[1]->ptr() + 6 * b, dLocalR[0], dIn[1]->ptr() + 6 * b);
      if (dIn[2]) {
        const float* pose = in[2]->ptr() + std::size_t(b) * 6 * kBodyJoints;
        float* dPose = dIn[2]->ptr() + std::size_t(b) * 6 * kBodyJoints;
        for (int j = 1; j <= kBodyJoints; ++j)
          rot6dToMatrixBackward(pose + 6 * (j - 1), dLocalR[j], dPose + 6 * (j - 1));
      }
      if (dIn[3]) {
        HandPose dl, dr;
        for (int k = 0; k < kHandJoints; ++k) {
          dl.segment<3>(3 * k) = axisAngleToMatrixBackward<float>(handAA[k], dLocalR[kLeftHandFirst + k]);
          dr.segment<3>(3 * k) = axisAngleToMatrixBackward<float>(handAA[kHandJoints + k], dLocalR[kRightHandFirst + k]);
        }
        float* dh = dIn[3]->ptr() + std::size_t(b) * 2 * kHandPca;
        Eigen::Map<Eigen::Matrix<float, kHandPca, 1>>(dh) += model.handBasisLeft * dl;
        Eigen::Map<Eigen::Matrix<float, kHandPca, 1>>(dh + kHandPca) += model.handBasisRight * dr;
      }
    }
  }

 private:
  // Parameters of row b into ctx.params, kinematics into ctx.ws, rest subset into ctx.rest.
  // ctx.inflU = w·[p; 1] of every influence of the subset, p from ctx.rest.
  void fillInfluences() {
    BodyOpContext& c = *ctx_;
    c.inflU.resize(4 * c.inflVertex.size());
    for (std::size_t e = 0; e < c.inflVertex.size(); ++e) {
      const int i = c.inflVertex[e];
      const float w = c.inflWeight[e];
      float* u = &c.inflU[4 * e];
      u[0] = w * c.rest(i, 0), u[1] = w * c.rest(i, 1), u[2] = w * c.rest(i, 2), u[3] = w;
    }
  }

  // rest = false leaves ctx.rest as it is (the caller knows it is this row's already).
  void rowForward(const std::vector<const Tensor*>& in, int b, bool rest) {
    BodyOpContext& c = *ctx_;
    BodyParams& p = c.params;
    p.t = Eigen::Map<const Vec3>(in[0]->ptr() + 3 * b);
    p.r = Eigen::Map<const Vec6>(in[1]->ptr() + 6 * b);
    p.pose = Eigen::Map<const Eigen::Matrix<float, 6 * kBodyJoints, 1>>(
        in[2]->ptr() + std::size_t(b) * 6 * kBodyJoints);
    p.hands = Eigen::Map<const Eigen::Matrix<float, 2 * kHandPca, 1>>(in[3]->ptr() + std::size_t(b) * 2 * kHandPca);
    if (hasBeta_) {
      const int rb = in[4]->shape.rows() == 1 ? 0 : b;
      p.beta = Eigen::Map<const Eigen::Matrix<float, kBetas, 1>>(in[4]->ptr() + std::size_t(rb) * kBetas);
    } else {
      p.beta.setZero();
    }
    ForwardOptions fo;
    fo.vertices = false;  // kinematics only; the subset is skinned by the op
    bodyForward(c.model(), p, c.ws, fo);
    if (!rest) return;
    const int Vs = c.vertexCount();
    const BodyModel& model = c.model();
    for (int i = 0; i < Vs; ++i) c.rest.row(i) = c.ws.vShaped.row(c.subset()[i]);
    if (model.hasCorrectives()) {
      auto& f = c.ws.poseFeature;
      for (int j = 1; j < kJoints; ++j) {
        const Mat3 d = c.ws.localR[j] - Mat3::Identity();
        for (int r = 0; r < 3; ++r)
          for (int cc = 0; cc < 3; ++cc) f[9 * (j - 1) + 3 * r + cc] = d(r, cc);
      }
      for (int i = 0; i < Vs; ++i)
        c.rest.row(i) += (model.poseDirs.middleRows(3 * c.subset()[i], 3) * f).transpose();
    }
  }

  std::shared_ptr<BodyOpContext> ctx_;
  bool hasBeta_;
  bool saved_ = false;                // forward saved the rows' kinematics in ctx (stamp_)
  unsigned long long stamp_ = 0;
  std::array<std::array<f4, 4>, kJoints> A_;  // skinning transforms of the current row, by column (last row 0)
  std::array<Eigen::Matrix4f, kJoints> dA_;  // their gradients (last row unused)
};

void requireRows(const Tensor& x, int B, int cols, const char* what) {
  if (x.shape.rank != 2 || x.shape[0] != B || x.shape[1] != cols)
    throw Error(std::string("body op: ") + what + " must be [" + std::to_string(B) + ", " + std::to_string(cols) +
                "], got " + x.shape.str());
}

// Points [..., 3] → [...]: output shape of the scene ops.
Shape dropLast(const Shape& s, const char* what) {
  if (s.rank < 1 || s.cols() != 3) throw Error(std::string(what) + ": points must be [..., 3], got " + s.str());
  Shape o;
  o.rank = s.rank - 1;
  for (int i = 0; i < o.rank; ++i) o.d[i] = s.d[i];
  return o;
}

class SdfOp : public nn::CustomOp {
 public:
  explicit SdfOp(const SceneSDF& sdf) : sdf_(&sdf) {}
  std::string name() const override { return "sdf_distance"; }
  void forward(const std::vector<const Tensor*>& in, Tensor& out) override {
    const Tensor& x = *in[0];
    if (!x.data.allFinite()) throw Error("sdf_distance: points contain NaN or infinity");
    out.resize(dropLast(x.shape, "sdf_distance"));
    const int n = x.shape.rows();
    grad_.resize(n, 3);
    for (int i = 0; i < n; ++i) {
      Vec3 g;
      out.ptr()[i] = sdf_->distance(Eigen::Map<const Vec3>(x.ptr() + 3 * i), g);
      grad_.row(i) = g.transpose();
    }
  }
  void backward(const std::vector<const Tensor*>&, const Tensor&, const Tensor& dOut,
                const std::vector<Tensor*>& dIn) override {
    if (!dIn[0]) return;
    float* d = dIn[0]->ptr();
    for (int i = 0; i < grad_.rows(); ++i)
      for (int a = 0; a < 3; ++a) d[3 * i + a] += dOut.ptr()[i] * grad_(i, a);
  }

 private:
  const SceneSDF* sdf_;
  Points grad_;  // d distance / d point, saved by forward
};

class ContactOp : public nn::CustomOp {
 public:
  explicit ContactOp(const ContactIndex& index) : index_(&index) {}
  std::string name() const override { return "contact_distance"; }
  void forward(const std::vector<const Tensor*>& in, Tensor& out) override {
    const Tensor& x = *in[0];
    if (!x.data.allFinite()) throw Error("contact_distance: points contain NaN or infinity");
    if (index_->samples() == 0) throw Error("contact_distance: the contact index has no samples");
    out.resize(dropLast(x.shape, "contact_distance"));
    const int n = x.shape.rows();
    unit_.resize(n, 3);
    for (int i = 0; i < n; ++i) {
      const Vec3 p = Eigen::Map<const Vec3>(x.ptr() + 3 * i);
      const ContactHit h = index_->nearest(p);
      out.ptr()[i] = h.distance;
      if (h.distance > 0)
        unit_.row(i) = ((p - h.point) / h.distance).transpose();
      else
        unit_.row(i).setZero();
    }
  }
  void backward(const std::vector<const Tensor*>&, const Tensor&, const Tensor& dOut,
                const std::vector<Tensor*>& dIn) override {
    if (!dIn[0]) return;
    float* d = dIn[0]->ptr();
    for (int i = 0; i < unit_.rows(); ++i)
      for (int a = 0; a < 3; ++a) d[3 * i + a] += dOut.ptr()[i] * unit_(i, a);
  }

 private:
  const ContactIndex* index_;
  Points unit_;  // (p − q)/|p − q|, saved by forward
};

}  // namespace

BodyOutput bodyPoints(nn::Tape& tape, const std::shared_ptr<BodyOpContext>& ctx, Var t, Var r6, Var pose6,
                      Var hands, Var beta) {
  if (!ctx) throw Error("body op: no context");
  tape.check(t, "body op t");
  tape.check(r6, "body op r6");
  tape.check(pose6, "body op pose6");
  tape.check(hands, "body op hands");
  const int B = t.shape().rank == 2 ? t.shape()[0] : -1;
  if (B < 0 || t.shape()[1] != 3) throw Error("body op: t must be [B, 3], got " + t.shape().str());
  requireRows(r6.value(), B, 6, "r6");
  requireRows(pose6.value(), B, 6 * kBodyJoints, "pose6");
  requireRows(hands.value(), B, 2 * kHandPca, "hands");
  requireFinite(t.value(), "t");
  requireFinite(r6.value(), "r6");
  requireFinite(pose6.value(), "pose6");
  requireFinite(hands.value(), "hands");
  std::vector<Var> inputs = {t, r6, pose6, hands};
  if (beta.valid()) {
    tape.check(beta, "body op beta");
    const Shape& s = beta.shape();
    if (s.rank != 2 || s[1] != kBetas || (s[0] != B && s[0] != 1))
      throw Error("body op: beta must be [B, 10] or [1, 10], got " + s.str());
    requireFinite(beta.value(), "beta");
    inputs.push_back(beta);
  }
  BodyOutput o;
  o.points = tape.custom(std::make_shared<BodyPointsOp>(ctx, beta.valid()), inputs);
  const int Vs = ctx->vertexCount();
  if (ctx->config().joints) {
    o.vertices = nn::slice(o.points, 1, 0, Vs);
    o.joints = nn::slice(o.points, 1, Vs, kJoints);
  } else {
    o.vertices = o.points;
  }
  return o;
}

Var sdfDistance(nn::Tape& tape, const SceneSDF& sdf, Var points) {
  tape.check(points, "sdf_distance points");
  if (sdf.size() == 0) throw Error("sdf_distance: the SDF is empty (not built)");
  dropLast(points.shape(), "sdf_distance");
  return tape.custom(std::make_shared<SdfOp>(sdf), {points});
}

Var contactDistance(nn::Tape& tape, const ContactIndex& index, Var points) {
  tape.check(points, "contact_distance points");
  dropLast(points.shape(), "contact_distance");
  return tape.custom(std::make_shared<ContactOp>(index), {points});
}

}  // namespace lm
