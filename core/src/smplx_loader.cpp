// SMPL-X .npz → BodyModel. See smplx_loader.h.
//
// Member layout of an SMPL-X model file (numpy arrays; dtype float32/float64 or integer):
//   v_template (V,3); f (F,3); shapedirs (V,3,B) with B ≥ 10 (300 shape + 100 expression in
//   SMPL-X 1.1; we keep columns 0..9); posedirs (V,3,486) (optional; (3V,486) accepted);
//   J_regressor (55,V) dense; weights (V,55); kintree_table (2,55) (row 0 parents, root
//   -1 / 2^32−1; row 1 joint ids); hands_components{l,r} (≥12,45); hands_mean{l,r} (45).
// shapedirs[v][c][b] → shapeDirs(3v+c, b); posedirs[v][c][k] → poseDirs(3v+c, k), so that
// offset[v][c] = Σ_k posedirs[v][c][k]·feature[k] (smplx reshapes to (3V,486) and multiplies).
#include "longmotion/smplx_loader.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace lm {
namespace {

std::string shapeStr(const std::vector<int64_t>& s) {
  std::string r = "(";
  for (size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
  return r + (s.size() == 1 ? ",)" : ")");
}

std::string baseName(const std::string& p) {
  size_t k = p.find_last_of("/\\");
  return k == std::string::npos ? p : p.substr(k + 1);
}

class Reader {
 public:
  Reader(const std::map<std::string, NpyArray>& a, const std::string& what) : a_(a), what_(what) {}

  [[noreturn]] void fail(const std::string& reason) const { throw Error(what_ + ": " + reason); }

  bool has(const std::string& key) const { return a_.count(key) > 0; }

  const NpyArray& get(const std::string& key) const {
    auto it = a_.find(key);
    if (it == a_.end()) fail("missing member '" + key + "' (not an SMPL-X model file?)");
    const NpyArray& x = it->second;
    for (double v : x.data)
      if (!std::isfinite(v)) fail(key + " contains NaN or infinity");
    return x;
  }

  // Checks that the array's shape is `want` (-1 = any, filled into `got`).
  const NpyArray& shaped(const std::string& key, std::vector<int64_t> want, const std::string& meaning) const {
    const NpyArray& x = get(key);
    bool ok = x.shape.size() == want.size();
    for (size_t i = 0; ok && i < want.size(); ++i) ok = want[i] < 0 || want[i] == x.shape[i];
    if (!ok) {
      std::string w = "(";
      for (size_t i = 0; i < want.size(); ++i)
        w += (i ? ", " : "") + (want[i] < 0 ? std::string("*") : std::to_string(want[i]));
      w += want.size() == 1 ? ",)" : ")";
      fail(key + " must have shape " + w + " (" + meaning + "), got " + shapeStr(x.shape));
    }
    return x;
  }

 private:
  const std::map<std::string, NpyArray>& a_;
  const std::string& what_;
};

void loadHands(const Reader& r, const std::string& side, HandBasis& basis, HandPose& mean) {
  const std::string ck = "hands_components" + side, mk = "hands_mean" + side;
  const NpyArray& c = r.get(ck);
  if (c.shape.size() != 2 || c.shape[1] != 3 * kHandJoints || c.shape[0] < kHandPca)
    r.fail(ck + " must have shape (n, 45) with n >= 12 (PCA components x 15 finger joints x 3), got " +
           shapeStr(c.shape));
  for (int i = 0; i < kHandPca; ++i)
    for (int k = 0; k < 3 * kHandJoints; ++k)
      basis(i, k) = float(c.data[size_t(i) * size_t(3 * kHandJoints) + size_t(k)]);
  const NpyArray& m = r.get(mk);
  if (m.size() != 3 * kHandJoints || m.shape.size() > 2 || (m.shape.size() == 2 && m.shape[0] != 1))
    r.fail(mk + " must have shape (45,) (15 finger joints x 3), got " + shapeStr(m.shape));
  for (int k = 0; k < 3 * kHandJoints; ++k) mean[k] = float(m.data[size_t(k)]);
}

}  // namespace

BodyModel loadSmplxFromArrays(const std::map<std::string, NpyArray>& arrays, const std::string& what) {
  Reader r(arrays, what);
  BodyModel m;
  m.name = "smplx:" + baseName(what);

  // ---- template and faces
  const NpyArray& vt = r.shaped("v_template", {-1, 3}, "vertices x 3");
  const int64_t V64 = vt.shape[0];
  if (V64 < 4 || V64 > 10000000) r.fail("v_template has an implausible vertex count " + std::to_string(V64));
  const int V = int(V64);
  m.vTemplate.resize(V, 3);
  for (int i = 0; i < 3 * V; ++i) m.vTemplate.data()[i] = float(vt.data[size_t(i)]);

  const NpyArray& f = r.shaped("f", {-1, 3}, "faces x 3 vertex indices");
  if (f.shape[0] < 1) r.fail("f has no faces");
  m.faces.resize(Eigen::Index(f.shape[0]), 3);
  for (size_t i = 0; i < f.data.size(); ++i) {
    double x = f.data[i];
    if (x != std::floor(x) || x < 0 || x >= double(V))
      r.fail("f: face " + std::to_string(i / 3) + " has vertex index " + std::to_string(int64_t(x)) +
             " outside [0, " + std::to_string(V) + ")");
    m.faces.data()[i] = int(x);
  }

  // ---- shape blend shapes: keep the first kBetas components
  const NpyArray& sd = r.shaped("shapedirs", {V, 3, -1}, "vertices x 3 x components");
  const int64_t B = sd.shape[2];
  if (B < kBetas) r.fail("shapedirs has " + std::to_string(B) + " shape components, need at least 10");
  m.shapeDirs.resize(3 * V, kBetas);
  for (int row = 0; row < 3 * V; ++row)
    for (int b = 0; b < kBetas; ++b) m.shapeDirs(row, b) = float(sd.data[size_t(row) * size_t(B) + size_t(b)]);

  // ---- pose correctives (optional): (V,3,486) or (3V,486), row 3v + c either way
  if (r.has("posedirs")) {
    const NpyArray& pd = r.get("posedirs");
    bool ok = (pd.shape.size() == 3 && pd.shape[0] == V && pd.shape[1] == 3 && pd.shape[2] == kPoseFeatures) ||
              (pd.shape.size() == 2 && pd.shape[0] == 3 * V64 && pd.shape[1] == kPoseFeatures);
    if (!ok)
      r.fail("posedirs must have shape (" + std::to_string(V) + ", 3, 486) (vertices x 3 x 9*54 pose features), got " +
             shapeStr(pd.shape));
    m.poseDirs.resize(3 * V, kPoseFeatures);
    for (int row = 0; row < 3 * V; ++row)
      for (int k = 0; k < kPoseFeatures; ++k)
        m.poseDirs(row, k) = float(pd.data[size_t(row) * size_t(kPoseFeatures) + size_t(k)]);
  }

  // ---- joint regressor: dense in the file → sparse, exact zeros dropped
  const NpyArray& jr = r.shaped("J_regressor", {kJoints, V}, "55 joints x vertices");
  {
    std::vector<Eigen::Triplet<float>> t;
    for (int j = 0; j < kJoints; ++j)
      for (int v = 0; v < V; ++v) {
        double x = jr.data[size_t(j) * size_t(V) + size_t(v)];
        if (x != 0.0) t.emplace_back(j, v, float(x));
      }
    m.jointRegressor.resize(kJoints, V);
    m.jointRegressor.setFromTriplets(t.begin(), t.end());
    for (int j = 0; j < kJoints; ++j)
      if (m.jointRegressor.row(j).nonZeros() == 0) r.fail("J_regressor row " + std::to_string(j) + " (" + kJointNames[size_t(j)] + ") is all zero");
  }

  // ---- skinning weights: the 4 largest per vertex, renormalized
  const NpyArray& w = r.shaped("weights", {V, kJoints}, "vertices x 55 joints");
  m.skinJoints.resize(V, kMaxInfluences);
  m.skinWeights.resize(V, kMaxInfluences);
  {
    std::array<int, kJoints> order;
    for (int v = 0; v < V; ++v) {
      const double* row = w.data.data() + size_t(v) * kJoints;
      for (int j = 0; j < kJoints; ++j)
        if (row[j] < -1e-6) r.fail("weights: vertex " + std::to_string(v) + " has a negative weight");
      std::iota(order.begin(), order.end(), 0);
      std::partial_sort(order.begin(), order.begin() + kMaxInfluences, order.end(),
                        [&](int a, int b) { return row[a] > row[b] || (row[a] == row[b] && a < b); });
      double s = 0;
      for (int k = 0; k < kMaxInfluences; ++k) s += std::max(0.0, row[order[size_t(k)]]);
      if (!(s > 0)) r.fail("weights: vertex " + std::to_string(v) + " has no skinning weight");
      for (int k = 0; k < kMaxInfluences; ++k) {
        const int j = order[size_t(k)];
        const double x = std::max(0.0, row[j]) / s;
        m.skinJoints(v, k) = x > 0 ? j : order[0];
        m.skinWeights(v, k) = float(x);
      }
    }
  }

  // ---- kinematic tree must be SMPL-X's
  const NpyArray& kt = r.shaped("kintree_table", {2, kJoints}, "parents and joint ids of the 55 joints");
  for (int j = 0; j < kJoints; ++j) {
    const double parent = kt.data[size_t(j)], id = kt.data[size_t(kJoints + j)];
    if (id != double(j))
      r.fail("kintree_table: joint id at column " + std::to_string(j) + " is " + std::to_string(int64_t(id)) +
             ", expected " + std::to_string(j));
    const bool isRoot = parent < 0 || parent >= double(kJoints);  // -1 or 2^32-1 (uint32)
    if (j == 0 ? !isRoot : parent != double(kJointParents[size_t(j)]))
      r.fail("kintree_table: parent of joint " + std::to_string(j) + " (" + kJointNames[size_t(j)] + ") is " +
             std::to_string(int64_t(parent)) + ", the SMPL-X tree has " + std::to_string(kJointParents[size_t(j)]) +
             " (not an SMPL-X model?)");
  }

  // ---- hands
  loadHands(r, "l", m.handBasisLeft, m.handMeanLeft);
  loadHands(r, "r", m.handBasisRight, m.handMeanRight);

  m.contactParts = deriveContactParts(m);
  validateBodyModel(m, what);
  return m;
}

BodyModel loadSmplx(const std::string& path) { return loadSmplxFromArrays(readNpz(path), path); }

}  // namespace lm
