// BodyModel forward and backward. See body_model.h.
#include "longmotion/body_model.h"

#include <cmath>

#include "longmotion/rotations.h"

namespace lm {

using JointMat = Eigen::Matrix<float, kJoints, 3, Eigen::RowMajor>;

const std::array<const char*, kJoints> kJointNames = {
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "jaw", "left_eye_smplhf", "right_eye_smplhf",
    "left_index1", "left_index2", "left_index3", "left_middle1", "left_middle2", "left_middle3",
    "left_pinky1", "left_pinky2", "left_pinky3", "left_ring1", "left_ring2", "left_ring3",
    "left_thumb1", "left_thumb2", "left_thumb3",
    "right_index1", "right_index2", "right_index3", "right_middle1", "right_middle2",
    "right_middle3", "right_pinky1", "right_pinky2", "right_pinky3", "right_ring1",
    "right_ring2", "right_ring3", "right_thumb1", "right_thumb2", "right_thumb3"};

const std::array<int, kJoints> kJointParents = {
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15, 15,
    20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38,
    21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53};

BodyWorkspace makeWorkspace(const BodyModel& model) {
  BodyWorkspace ws;
  const int V = model.numVertices();
  ws.vShaped.resize(V, 3);
  ws.vPosed.resize(V, 3);
  ws.vertices.resize(V, 3);
  ws.dPosed.resize(V, 3);
  ws.dShaped.resize(V, 3);
  ws.restJoints.setZero();
  ws.joints.setZero();
  ws.shapedBeta.setZero();
  ws.shapeValid = false;
  return ws;
}

void shapeBody(const BodyModel& model, const Eigen::Matrix<float, kBetas, 1>& beta, BodyWorkspace& ws) {
  if (ws.shapeValid && ws.shapedBeta == beta) return;
  const int V = model.numVertices();
  if (ws.vShaped.rows() != V) throw Error("body workspace: sized for another model");
  Eigen::Map<Eigen::VectorXf> vs(ws.vShaped.data(), 3 * V);
  Eigen::Map<const Eigen::VectorXf> vt(model.vTemplate.data(), 3 * V);
  vs.noalias() = model.shapeDirs * beta;
  vs += vt;
  ws.restJoints.noalias() = model.jointRegressor * ws.vShaped;
  ws.shapedBeta = beta;
  ws.shapeValid = true;
}

void localRotations(const BodyModel& model, const BodyParams& p, BodyWorkspace& ws) {
  ws.localR[0] = rot6dToMatrix(p.r.data());
  for (int j = 1; j <= kBodyJoints; ++j) ws.localR[j] = rot6dToMatrix(p.pose.data() + 6 * (j - 1));
  for (int j = kBodyJoints + 1; j < kLeftHandFirst; ++j) ws.localR[j].setIdentity();
  HandPose left = model.handMeanLeft, right = model.handMeanRight;
  left.noalias() += model.handBasisLeft.transpose() * p.hands.head<kHandPca>();
  right.noalias() += model.handBasisRight.transpose() * p.hands.tail<kHandPca>();
  for (int k = 0; k < kHandJoints; ++k) {
    ws.handAxisAngle[k] = left.segment<3>(3 * k);
    ws.handAxisAngle[kHandJoints + k] = right.segment<3>(3 * k);
    ws.localR[kLeftHandFirst + k] = axisAngleToMatrix<float>(ws.handAxisAngle[k]);
    ws.localR[kRightHandFirst + k] = axisAngleToMatrix<float>(ws.handAxisAngle[kHandJoints + k]);
  }
}

namespace {

void forwardKinematics(BodyWorkspace& ws) {
  const auto& J = ws.restJoints;
  ws.globalR[0] = ws.localR[0];
  ws.globalT[0] = J.row(0).transpose();
  for (int i = 1; i < kJoints; ++i) {
    const int pa = kJointParents[i];
    ws.globalR[i].noalias() = ws.globalR[pa] * ws.localR[i];
    ws.globalT[i].noalias() = ws.globalR[pa] * (J.row(i) - J.row(pa)).transpose();
    ws.globalT[i] += ws.globalT[pa];
  }
  for (int i = 0; i < kJoints; ++i) {
    ws.skin[i].leftCols<3>() = ws.globalR[i];
    ws.skin[i].col(3) = ws.globalT[i] - ws.globalR[i] * J.row(i).transpose();
  }
}

void applyCorrectives(const BodyModel& model, BodyWorkspace& ws) {
  for (int j = 1; j < kJoints; ++j) {
    Mat3 d = ws.localR[j] - Mat3::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) ws.poseFeature[9 * (j - 1) + 3 * r + c] = d(r, c);
  }
  const int V = model.numVertices();
  Eigen::Map<Eigen::VectorXf> vp(ws.vPosed.data(), 3 * V);
  Eigen::Map<const Eigen::VectorXf> vs(ws.vShaped.data(), 3 * V);
  vp.noalias() = model.poseDirs * ws.poseFeature;
  vp += vs;
}

// Sparse LBS: each vertex blends at most 4 affine transforms — the hot loop of the body.
void skinSparse(const BodyModel& model, const Points& rest, const Vec3& t, BodyWorkspace& ws) {
  const int V = model.numVertices();
  const int* jj = model.skinJoints.data();
  const float* ww = model.skinWeights.data();
  for (int v = 0; v < V; ++v) {
    Affine34 M = ww[4 * v] * ws.skin[jj[4 * v]];
    for (int k = 1; k < kMaxInfluences; ++k) {
      const float w = ww[4 * v + k];
      if (w != 0.0f) M += w * ws.skin[jj[4 * v + k]];
    }
    const Vec3 p = rest.row(v).transpose();
    ws.vertices.row(v) = (M.leftCols<3>() * p + M.col(3) + t).transpose();
  }
}

void skinDenseImpl(const Eigen::MatrixXf& W, const Points& rest, const Vec3& t, BodyWorkspace& ws) {
  // Stack the 55 transforms as a 55×12 matrix and blend all of them per vertex (V×55 · 55×12),
  // the way dense-weight implementations (smplx lbs) do it.
  Eigen::Matrix<float, kJoints, 12, Eigen::RowMajor> A;
  for (int j = 0; j < kJoints; ++j)
    A.row(j) = Eigen::Map<const Eigen::Matrix<float, 1, 12>>(ws.skin[j].data());
  Eigen::Matrix<float, Eigen::Dynamic, 12, Eigen::RowMajor> T = W * A;
  const int V = static_cast<int>(rest.rows());
  for (int v = 0; v < V; ++v) {
    Eigen::Map<const Affine34> M(T.row(v).data());
    ws.vertices.row(v) = (M.leftCols<3>() * rest.row(v).transpose() + M.col(3) + t).transpose();
  }
}

}  // namespace

void bodyForward(const BodyModel& model, const BodyParams& p, BodyWorkspace& ws, const ForwardOptions& opts) {
  shapeBody(model, p.beta, ws);
  localRotations(model, p, ws);
  forwardKinematics(ws);
  for (int i = 0; i < kJoints; ++i) ws.joints.row(i) = (ws.globalT[i] + p.t).transpose();
  ws.verticesComputed = opts.vertices;
  ws.correctivesApplied = opts.vertices && opts.correctives && model.hasCorrectives();
  if (!opts.vertices) return;
  if (ws.correctivesApplied) applyCorrectives(model, ws);
  const Points& rest = ws.correctivesApplied ? ws.vPosed : ws.vShaped;
  if (opts.denseWeights)
    skinDenseImpl(*opts.denseWeights, rest, p.t, ws);
  else
    skinSparse(model, rest, p.t, ws);
}

void bodyBackward(const BodyModel& model, const BodyParams& p, BodyWorkspace& ws, const Points* dVertices,
                  const JointMat* dJoints, BodyGrad& grad, bool wantBeta, const Eigen::MatrixXf* denseWeights) {
  grad = BodyGrad();
  const int V = model.numVertices();
  const JointMat& J = ws.restJoints;
  for (int k = 0; k < kJoints; ++k) {
    ws.dSkinR[k].setZero();
    ws.dSkinT[k].setZero();
  }
  const bool needPosed = dVertices && (ws.correctivesApplied || wantBeta);
  if (dVertices) {
    if (!ws.verticesComputed) throw Error("bodyBackward: vertex gradient given but the forward pass skipped vertices");
    if (dVertices->rows() != V) throw Error("bodyBackward: vertex gradient has the wrong row count");
    const Points& rest = ws.correctivesApplied ? ws.vPosed : ws.vShaped;
    if (needPosed) ws.dPosed.setZero();
    if (denseWeights) {
      // dA (55×12) = Wᵀ · (per-vertex g ⊗ [p; 1]); the dense counterpart of the loop below.
      Eigen::Matrix<float, Eigen::Dynamic, 12, Eigen::RowMajor> outer(V, 12);
      for (int v = 0; v < V; ++v) {
        Eigen::Map<Affine34> O(outer.row(v).data());
        const Vec3 g = dVertices->row(v).transpose();
        O.leftCols<3>().noalias() = g * rest.row(v);
        O.col(3) = g;
      }
      Eigen::Matrix<float, kJoints, 12, Eigen::RowMajor> dA = denseWeights->transpose() * outer;
      for (int k = 0; k < kJoints; ++k) {
        Eigen::Map<const Affine34> D(dA.row(k).data());
        ws.dSkinR[k] = D.leftCols<3>();
        ws.dSkinT[k] = D.col(3);
      }
      if (needPosed) {
        Eigen::Matrix<float, kJoints, 12, Eigen::RowMajor> A;
        for (int j = 0; j < kJoints; ++j) A.row(j) = Eigen::Map<const Eigen::Matrix<float, 1, 12>>(ws.skin[j].data());
        Eigen::Matrix<float, Eigen::Dynamic, 12, Eigen::RowMajor> T = (*denseWeights) * A;
        for (int v = 0; v < V; ++v) {
          Eigen::Map<const Affine34> M(T.row(v).data());
          ws.dPosed.row(v) = (M.leftCols<3>().transpose() * dVertices->row(v).transpose()).transpose();
        }
      }
    } else {
      const int* jj = model.skinJoints.data();
      const float* ww = model.skinWeights.data();
      for (int v = 0; v < V; ++v) {
        const Vec3 g = dVertices->row(v).transpose();
        const Eigen::RowVector3f pr = rest.row(v);
        Mat3 MR = Mat3::Zero();
        for (int k = 0; k < kMaxInfluences; ++k) {
          const float w = ww[4 * v + k];
          if (w == 0.0f) continue;
          const int j = jj[4 * v + k];
          const Vec3 wg = w * g;
          ws.dSkinR[j].noalias() += wg * pr;
          ws.dSkinT[j] += wg;
          if (needPosed) MR += w * ws.skin[j].leftCols<3>();
        }
        if (needPosed) ws.dPosed.row(v) = (MR.transpose() * g).transpose();
      }
    }
    for (int k = 0; k < kJoints; ++k) grad.t += ws.dSkinT[k];
  }
  if (dJoints) grad.t += dJoints->colwise().sum().transpose();

  // skinning transforms → global transforms:  A.R = Rg,  A.t = Tg − Rg·J
  JointMat dJ = JointMat::Zero();
  for (int k = 0; k < kJoints; ++k) {
    const Vec3 Jk = J.row(k).transpose();
    ws.dGlobalR[k] = ws.dSkinR[k] - ws.dSkinT[k] * Jk.transpose();
    ws.dGlobalT[k] = ws.dSkinT[k];
    if (dJoints) ws.dGlobalT[k] += dJoints->row(k).transpose();
    if (wantBeta) dJ.row(k) -= (ws.globalR[k].transpose() * ws.dSkinT[k]).transpose();
  }
  // forward kinematics, reversed (parents precede children in the SMPL-X order)
  std::array<Mat3, kJoints> dLocalR;
  for (int i = kJoints - 1; i >= 1; --i) {
    const int pa = kJointParents[i];
    const Vec3 rel = (J.row(i) - J.row(pa)).transpose();
    dLocalR[i].noalias() = ws.globalR[pa].transpose() * ws.dGlobalR[i];
    ws.dGlobalR[pa].noalias() += ws.dGlobalR[i] * ws.localR[i].transpose();
    ws.dGlobalR[pa].noalias() += ws.dGlobalT[i] * rel.transpose();
    ws.dGlobalT[pa] += ws.dGlobalT[i];
    if (wantBeta) {
      const Eigen::RowVector3f dRel = (ws.globalR[pa].transpose() * ws.dGlobalT[i]).transpose();
      dJ.row(i) += dRel;
      dJ.row(pa) -= dRel;
    }
  }
  dLocalR[0] = ws.dGlobalR[0];
  if (wantBeta) dJ.row(0) += ws.dGlobalT[0].transpose();

  // pose correctives: v_posed = v_shaped + P · f(R)
  if (dVertices && ws.correctivesApplied) {
    Eigen::Map<const Eigen::VectorXf> dp(ws.dPosed.data(), 3 * V);
    Eigen::Matrix<float, kPoseFeatures, 1> df = model.poseDirs.transpose() * dp;
    for (int j = 1; j < kJoints; ++j)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) dLocalR[j](r, c) += df[9 * (j - 1) + 3 * r + c];
  }

  // rotations → parameters
  rot6dToMatrixBackward(p.r.data(), dLocalR[0], grad.r.data());
  for (int j = 1; j <= kBodyJoints; ++j)
    rot6dToMatrixBackward(p.pose.data() + 6 * (j - 1), dLocalR[j], grad.pose.data() + 6 * (j - 1));
  HandPose dl, dr;
  for (int k = 0; k < kHandJoints; ++k) {
    dl.segment<3>(3 * k) = axisAngleToMatrixBackward<float>(ws.handAxisAngle[k], dLocalR[kLeftHandFirst + k]);
    dr.segment<3>(3 * k) =
        axisAngleToMatrixBackward<float>(ws.handAxisAngle[kHandJoints + k], dLocalR[kRightHandFirst + k]);
  }
  grad.hands.head<kHandPca>().noalias() = model.handBasisLeft * dl;
  grad.hands.tail<kHandPca>().noalias() = model.handBasisRight * dr;

  // shape: v_shaped = T + S β,  J = J_reg · v_shaped
  if (wantBeta) {
    Points& dShaped = ws.dShaped;  // workspace buffer: the backward pass allocates nothing
    if (dVertices)
      dShaped = ws.dPosed;
    else
      dShaped.setZero();
    dShaped.noalias() += model.jointRegressor.transpose() * dJ;
    Eigen::Map<const Eigen::VectorXf> ds(dShaped.data(), 3 * V);
    grad.beta.noalias() = model.shapeDirs.transpose() * ds;
  }
}

Eigen::MatrixXf denseSkinWeights(const BodyModel& model) {
  const int V = model.numVertices();
  Eigen::MatrixXf W = Eigen::MatrixXf::Zero(V, kJoints);
  for (int v = 0; v < V; ++v)
    for (int k = 0; k < kMaxInfluences; ++k) W(v, model.skinJoints(v, k)) += model.skinWeights(v, k);
  return W;
}

Points vertexNormals(const Points& vertices, const Faces& faces) {
  Points n = Points::Zero(vertices.rows(), 3);
  for (int f = 0; f < faces.rows(); ++f) {
    const Vec3 a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)), c = vertices.row(faces(f, 2));
    const Eigen::RowVector3f fn = (b - a).cross(c - a).transpose();  // length = 2·area: area weighting
    for (int k = 0; k < 3; ++k) n.row(faces(f, k)) += fn;
  }
  for (int v = 0; v < n.rows(); ++v) {
    float l = n.row(v).norm();
    if (l > 0) n.row(v) /= l;
  }
  return n;
}

void validateBodyModel(const BodyModel& m, const std::string& what) {
  const int V = m.numVertices();
  auto fail = [&](const std::string& s) { throw Error(what + ": " + s); };
  if (V < 4) fail("body has fewer than 4 vertices");
  if (!m.vTemplate.allFinite()) fail("template vertices contain NaN or infinity");
  if (m.shapeDirs.rows() != 3 * V || m.shapeDirs.cols() != kBetas)
    fail("shape basis must be " + std::to_string(3 * V) + "x" + std::to_string(kBetas) + ", got " +
         std::to_string(m.shapeDirs.rows()) + "x" + std::to_string(m.shapeDirs.cols()));
  if (!m.shapeDirs.allFinite()) fail("shape basis contains NaN or infinity");
  if (m.hasCorrectives() && (m.poseDirs.rows() != 3 * V || m.poseDirs.cols() != kPoseFeatures))
    fail("pose correctives must be " + std::to_string(3 * V) + "x486");
  if (m.jointRegressor.rows() != kJoints || m.jointRegressor.cols() != V)
    fail("joint regressor must be 55x" + std::to_string(V));
  if (m.skinJoints.rows() != V || m.skinWeights.rows() != V) fail("skinning weights must have one row per vertex");
  for (int v = 0; v < V; ++v) {
    float s = 0;
    for (int k = 0; k < kMaxInfluences; ++k) {
      if (m.skinJoints(v, k) < 0 || m.skinJoints(v, k) >= kJoints)
        fail("vertex " + std::to_string(v) + " references joint " + std::to_string(m.skinJoints(v, k)));
      if (!(m.skinWeights(v, k) >= 0)) fail("vertex " + std::to_string(v) + " has a negative or NaN weight");
      s += m.skinWeights(v, k);
    }
    if (std::abs(s - 1.0f) > 1e-4f) fail("weights of vertex " + std::to_string(v) + " sum to " + std::to_string(s));
  }
  if (m.faces.rows() < 1) fail("body has no faces");
  if (m.faces.minCoeff() < 0 || m.faces.maxCoeff() >= V) fail("a face index is out of range");
  if (!m.handBasisLeft.allFinite() || !m.handBasisRight.allFinite() || !m.handMeanLeft.allFinite() ||
      !m.handMeanRight.allFinite())
    fail("hand basis contains NaN or infinity");
}

float stature(const BodyModel& model, const Eigen::Matrix<float, kBetas, 1>& beta) {
  const int V = model.numVertices();
  Eigen::VectorXf v = Eigen::Map<const Eigen::VectorXf>(model.vTemplate.data(), 3 * V) + model.shapeDirs * beta;
  float lo = 1e30f, hi = -1e30f;
  for (int i = 0; i < V; ++i) {
    lo = std::min(lo, v[3 * i + 1]);
    hi = std::max(hi, v[3 * i + 1]);
  }
  return hi - lo;
}

}  // namespace lm
