// SMPL-X loader: .npz files in SMPL-X layout written by the test from a BodyModel (synthetic and
// the mannequin), loaded back and compared member by member, forward-pass identity; malformed
// files give one clear lm::Error line naming the file.
#define BOOST_TEST_MODULE smplx
#include <boost/test/unit_test.hpp>

#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>

#include "longmotion/mannequin.h"
#include "longmotion/smplx_loader.h"
#include "npz_writer.h"
#include "synthetic_body.h"

using npzw::Bytes;

namespace {

struct WriteOptions {
  bool f64 = false;            ///< float64 instead of float32
  bool fortran = false;        ///< Fortran-ordered float members
  int method = 0;              ///< 0 stored, 8 deflate
  npzw::Zip64 zip64 = npzw::Zip64::kNone;
  int shapeComponents = 20;    ///< > 10: extra columns the loader must drop
  int handRows = 45;           ///< rows of hands_components (the loader keeps 12)
  bool uint32Kintree = false;  ///< SMPL-X stores kintree as uint32 (root 2^32-1) in some releases
  bool posedirs = true;
};

// A C-order array of doubles written as <f4/<f8, optionally Fortran-ordered.
Bytes floatMember(const std::vector<long long>& shape, const std::vector<double>& c, const WriteOptions& o) {
  std::vector<double> src = c;
  if (o.fortran && shape.size() >= 2) {
    // C order → column-major: element with multi-index i goes to Σ i_k · Π_{m<k} d_m
    const size_t nd = shape.size();
    std::vector<size_t> idx(nd, 0);
    for (size_t lin = 0; lin < c.size(); ++lin) {
      size_t rem = lin, f = 0, stride = 1;
      for (size_t k = nd; k-- > 0;) { idx[k] = rem % size_t(shape[k]); rem /= size_t(shape[k]); }
      for (size_t k = 0; k < nd; ++k) { f += idx[k] * stride; stride *= size_t(shape[k]); }
      src[f] = c[lin];
    }
  }
  if (o.f64) return npzw::npyOf("<f8", shape, src, o.fortran);
  std::vector<float> f(src.begin(), src.end());
  return npzw::npyOf("<f4", shape, f, o.fortran);
}

std::map<std::string, Bytes> smplxMembers(const lm::BodyModel& m, const WriteOptions& o, uint32_t seed = 3) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  const int V = m.numVertices();
  std::map<std::string, Bytes> out;
  std::vector<double> vt(m.vTemplate.data(), m.vTemplate.data() + 3 * V);
  out["v_template"] = floatMember({V, 3}, vt, o);
  std::vector<uint32_t> f(m.faces.data(), m.faces.data() + m.faces.size());
  out["f"] = npzw::npyOf("<u4", {(long long)m.faces.rows(), 3}, f);
  const int B = o.shapeComponents;
  std::vector<double> sd(size_t(3 * V) * size_t(B));
  for (int row = 0; row < 3 * V; ++row)
    for (int b = 0; b < B; ++b) sd[size_t(row) * size_t(B) + size_t(b)] = b < lm::kBetas ? m.shapeDirs(row, b) : 0.01 * u(g);
  out["shapedirs"] = floatMember({V, 3, B}, sd, o);
  if (o.posedirs && m.hasCorrectives()) {
    std::vector<double> pd(size_t(3 * V) * lm::kPoseFeatures);
    for (int row = 0; row < 3 * V; ++row)
      for (int k = 0; k < lm::kPoseFeatures; ++k) pd[size_t(row) * lm::kPoseFeatures + size_t(k)] = m.poseDirs(row, k);
    out["posedirs"] = floatMember({V, 3, lm::kPoseFeatures}, pd, o);
  }
  Eigen::MatrixXf jr = Eigen::MatrixXf(m.jointRegressor);
  std::vector<double> jrd(size_t(lm::kJoints) * size_t(V));
  for (int j = 0; j < lm::kJoints; ++j)
    for (int v = 0; v < V; ++v) jrd[size_t(j) * size_t(V) + size_t(v)] = jr(j, v);
  out["J_regressor"] = floatMember({lm::kJoints, V}, jrd, o);
  Eigen::MatrixXf w = lm::denseSkinWeights(m);
  std::vector<double> wd(size_t(V) * lm::kJoints);
  for (int v = 0; v < V; ++v)
    for (int j = 0; j < lm::kJoints; ++j) wd[size_t(v) * lm::kJoints + size_t(j)] = w(v, j);
  out["weights"] = floatMember({V, lm::kJoints}, wd, o);
  if (o.uint32Kintree) {
    std::vector<uint32_t> kt(2 * lm::kJoints);
    for (int j = 0; j < lm::kJoints; ++j) { kt[size_t(j)] = uint32_t(lm::kJointParents[size_t(j)]); kt[size_t(lm::kJoints + j)] = uint32_t(j); }
    out["kintree_table"] = npzw::npyOf("<u4", {2, lm::kJoints}, kt);
  } else {
    std::vector<int64_t> kt(2 * lm::kJoints);
    for (int j = 0; j < lm::kJoints; ++j) { kt[size_t(j)] = lm::kJointParents[size_t(j)]; kt[size_t(lm::kJoints + j)] = j; }
    out["kintree_table"] = npzw::npyOf("<i8", {2, lm::kJoints}, kt);
  }
  for (int side = 0; side < 2; ++side) {
    const lm::HandBasis& hb = side == 0 ? m.handBasisLeft : m.handBasisRight;
    const lm::HandPose& hm = side == 0 ? m.handMeanLeft : m.handMeanRight;
    std::vector<double> c(size_t(o.handRows) * 45);
    for (int i = 0; i < o.handRows; ++i)
      for (int k = 0; k < 45; ++k) c[size_t(i) * 45 + size_t(k)] = i < lm::kHandPca ? hb(i, k) : u(g);
    out[side == 0 ? "hands_componentsl" : "hands_componentsr"] = floatMember({o.handRows, 45}, c, o);
    std::vector<double> mean(hm.data(), hm.data() + 45);
    out[side == 0 ? "hands_meanl" : "hands_meanr"] = floatMember({45}, mean, o);
  }
  // pickled members as in SMPL-X files (skipped by the loader)
  std::vector<uint8_t> pickle = {0x80, 0x02, '}', 'q', 0x00, '(', 'X', 0x06, 0, 0, 0, 'p', 'e', 'l', 'v', 'i', 's', 'K', 0, 'u', '.'};
  out["joint2num"] = npzw::npy("|O", {}, pickle.data(), pickle.size());
  out["part2num"] = npzw::npy("|O", {}, pickle.data(), pickle.size() - 3);
  // an expression-only member the body model does not use
  std::vector<float> lmk(51 * 3, 0.5f);
  out["lmk_bary_coords"] = npzw::npyOf("<f4", {51, 3}, lmk);
  return out;
}

Bytes toZip(const std::map<std::string, Bytes>& members, const WriteOptions& o) {
  std::vector<npzw::Member> ms;
  for (const auto& [k, v] : members) ms.push_back({k + ".npy", v, o.method});
  return npzw::zip(ms, o.zip64);
}

std::string tmpPath(const std::string& name) { return std::string(LM_BINARY_DIR) + "/test_smplx_" + name; }

void compareModels(const lm::BodyModel& a, const lm::BodyModel& b, bool f64) {
  const float tol = f64 ? 0.f : 0.f;  // float32 → double → float and float → double → float are exact
  BOOST_REQUIRE_EQUAL(a.numVertices(), b.numVertices());
  BOOST_CHECK_SMALL((a.vTemplate - b.vTemplate).cwiseAbs().maxCoeff(), tol + 1e-30f);
  BOOST_CHECK(a.faces == b.faces);
  BOOST_REQUIRE_EQUAL(b.shapeDirs.cols(), lm::kBetas);
  BOOST_CHECK_SMALL((a.shapeDirs - b.shapeDirs).cwiseAbs().maxCoeff(), tol + 1e-30f);
  BOOST_REQUIRE_EQUAL(a.hasCorrectives(), b.hasCorrectives());
  if (a.hasCorrectives()) BOOST_CHECK_SMALL((a.poseDirs - b.poseDirs).cwiseAbs().maxCoeff(), tol + 1e-30f);
  Eigen::MatrixXf ja(a.jointRegressor), jb(b.jointRegressor);
  BOOST_CHECK_SMALL((ja - jb).cwiseAbs().maxCoeff(), 1e-30f);
  BOOST_CHECK_LE(b.jointRegressor.nonZeros(), a.jointRegressor.nonZeros());  // zeros dropped
  BOOST_CHECK_SMALL((lm::denseSkinWeights(a) - lm::denseSkinWeights(b)).cwiseAbs().maxCoeff(), 1e-6f);
  BOOST_CHECK((a.handBasisLeft - b.handBasisLeft).cwiseAbs().maxCoeff() == 0.f);
  BOOST_CHECK((a.handBasisRight - b.handBasisRight).cwiseAbs().maxCoeff() == 0.f);
  BOOST_CHECK((a.handMeanLeft - b.handMeanLeft).cwiseAbs().maxCoeff() == 0.f);
  BOOST_CHECK((a.handMeanRight - b.handMeanRight).cwiseAbs().maxCoeff() == 0.f);
  for (int v = 0; v < b.numVertices(); ++v) BOOST_REQUIRE_SMALL(b.skinWeights.row(v).sum() - 1.f, 1e-6f);
}

void compareForward(const lm::BodyModel& a, const lm::BodyModel& b) {
  lm::BodyWorkspace wa = lm::makeWorkspace(a), wb = lm::makeWorkspace(b);
  auto frames = synth::sampleFrames(3, 17);
  frames[1].beta << 1, -1, 0.5f, 2, 0, 0, -0.3f, 0, 0, 1;
  for (const auto& p : frames) {
    lm::bodyForward(a, p, wa);
    lm::bodyForward(b, p, wb);
    BOOST_CHECK_SMALL((wa.joints - wb.joints).cwiseAbs().maxCoeff(), 1e-5f);
    BOOST_CHECK_SMALL((wa.vertices - wb.vertices).cwiseAbs().maxCoeff(), 1e-5f);
  }
}

std::string loadError(const Bytes& zip, const std::string& name) {
  std::string path = tmpPath(name);
  npzw::writeFile(path, zip);
  std::string e;
  try {
    lm::loadSmplx(path);
  } catch (const lm::Error& x) {
    e = x.what();
  }
  std::remove(path.c_str());
  BOOST_CHECK_MESSAGE(e.rfind(path + ": ", 0) == 0, "error should start with the path: '" << e << "'");
  BOOST_CHECK_MESSAGE(e.find('\n') == std::string::npos, "error should be one line: '" << e << "'");
  return e;
}

}  // namespace

BOOST_AUTO_TEST_CASE(synthetic_round_trip_variants) {
  lm::BodyModel src = synth::syntheticBody(true);
  lm::validateBodyModel(src, "synthetic");
  std::vector<std::pair<std::string, WriteOptions>> variants;
  variants.push_back({"stored_f32.npz", WriteOptions{}});
  WriteOptions d;
  d.method = 8;
  d.f64 = true;
  variants.push_back({"deflate_f64.npz", d});
  WriteOptions z;
  z.zip64 = npzw::Zip64::kNumpy;  // numpy.savez style forced ZIP64
  z.uint32Kintree = true;
  variants.push_back({"zip64_numpy.npz", z});
  WriteOptions zf;
  zf.zip64 = npzw::Zip64::kFull;
  zf.method = 8;
  zf.fortran = true;
  zf.handRows = 12;
  zf.shapeComponents = 10;
  variants.push_back({"zip64_full_deflate_fortran.npz", zf});
  for (const auto& [name, o] : variants) {
    BOOST_TEST_CONTEXT(name) {
      std::string path = tmpPath(name);
      npzw::writeFile(path, toZip(smplxMembers(src, o), o));
      lm::BodyModel b = lm::loadSmplx(path);
      BOOST_CHECK_EQUAL(b.name, "smplx:test_smplx_" + name);
      compareModels(src, b, o.f64);
      compareForward(src, b);
      BOOST_CHECK(!b.contactParts.empty());
      std::remove(path.c_str());
    }
  }
}

BOOST_AUTO_TEST_CASE(without_posedirs_and_pruning) {
  lm::BodyModel src = synth::syntheticBody(false);
  WriteOptions o;
  o.posedirs = false;
  auto members = smplxMembers(src, o);
  // more than 4 influences in the file: the 4 largest are kept and renormalized
  const int V = src.numVertices();
  Eigen::MatrixXf w = lm::denseSkinWeights(src);
  std::vector<double> wd(size_t(V) * lm::kJoints);
  for (int v = 0; v < V; ++v) {
    for (int j = 0; j < lm::kJoints; ++j) wd[size_t(v) * lm::kJoints + size_t(j)] = 0.98 * w(v, j);
    int extra = (v * 7 + 3) % lm::kJoints;
    if (w(v, extra) == 0) wd[size_t(v) * lm::kJoints + size_t(extra)] = 0.02;  // a 5th, smallest influence
    else wd[size_t(v) * lm::kJoints + size_t(extra)] += 0.02;
  }
  members["weights"] = npzw::npyOf("<f8", {V, lm::kJoints}, wd);
  lm::BodyModel b = lm::loadSmplxFromArrays(lm::readNpzBytes(toZip(members, o), "mem.npz"), "mem.npz");
  BOOST_CHECK(!b.hasCorrectives());
  BOOST_CHECK_EQUAL(b.name, "smplx:mem.npz");
  for (int v = 0; v < V; ++v) {
    // expected: top 4 of the file row, renormalized
    std::vector<std::pair<double, int>> row;
    for (int j = 0; j < lm::kJoints; ++j) row.push_back({wd[size_t(v) * lm::kJoints + size_t(j)], j});
    std::sort(row.begin(), row.end(), [](auto& x, auto& y) { return x.first > y.first; });
    double s = row[0].first + row[1].first + row[2].first + row[3].first;
    for (int k = 0; k < 4; ++k) {
      if (row[size_t(k)].first == 0) continue;
      float got = 0;
      for (int q = 0; q < 4; ++q)
        if (b.skinJoints(v, q) == row[size_t(k)].second) got += b.skinWeights(v, q);
      BOOST_REQUIRE_SMALL(double(got) - row[size_t(k)].first / s, 1e-6);
    }
  }
}

BOOST_AUTO_TEST_CASE(posedirs_layout_matches_smplx) {
  // body-reference §1.4 step 5: offset[v][c] = Σ_k posedirs[v][c][k] · feature[k], feature index
  // 9(j−1) + 3·row + col of (R_j − I). One non-zero entry posedirs[4][1][k] must move vertex 4
  // (weighted only to the unrotated pelvis) along y by (R_18 − I)[0][1].
  lm::BodyModel src = synth::syntheticBody(false);
  const int V = src.numVertices(), v = 4, c = 1, j = 18, row = 0, col = 1;
  const int k = 9 * (j - 1) + 3 * row + col;
  BOOST_REQUIRE_EQUAL(src.skinJoints(v, 0), 0);
  BOOST_REQUIRE_EQUAL(src.skinWeights(v, 0), 1.f);
  for (bool fortran : {false, true}) {
    WriteOptions o;
    o.fortran = fortran;
    auto members = smplxMembers(src, o);
    std::vector<double> pd(size_t(V) * 3 * lm::kPoseFeatures, 0.0);
    pd[(size_t(v) * 3 + size_t(c)) * lm::kPoseFeatures + size_t(k)] = 1.0;
    members["posedirs"] = floatMember({V, 3, lm::kPoseFeatures}, pd, o);
    lm::BodyModel b = lm::loadSmplxFromArrays(lm::readNpzBytes(toZip(members, o), "pd.npz"), "pd.npz");
    BOOST_REQUIRE(b.hasCorrectives());
    BOOST_CHECK_EQUAL(b.poseDirs(3 * v + c, k), 1.f);
    BOOST_CHECK_EQUAL(b.poseDirs.cwiseAbs().sum(), 1.f);
    lm::BodyParams p;
    lm::Mat3 R = Eigen::AngleAxisf(0.7f, lm::Vec3(0.2f, 0.3f, 1.f).normalized()).toRotationMatrix();
    p.pose.segment<6>(6 * (j - 1)) << R(0, 0), R(0, 1), R(1, 0), R(1, 1), R(2, 0), R(2, 1);
    lm::BodyWorkspace ws = lm::makeWorkspace(b);
    lm::ForwardOptions off;
    off.correctives = false;
    lm::bodyForward(b, p, ws, off);
    lm::Points plain = ws.vertices;
    lm::bodyForward(b, p, ws);
    Eigen::RowVector3f d = ws.vertices.row(v) - plain.row(v);
    BOOST_CHECK_SMALL(d[0], 1e-6f);
    BOOST_CHECK_CLOSE(d[1], R(row, col), 1e-3f);
    BOOST_CHECK_SMALL(d[2], 1e-6f);
    BOOST_CHECK_SMALL((ws.vertices - plain).cwiseAbs().sum() - std::abs(d[1]), 1e-5f);  // nothing else moved
  }
}

BOOST_AUTO_TEST_CASE(mannequin_round_trip) {
  lm::BodyModel src = lm::buildMannequin();
  WriteOptions o;
  o.method = 8;
  o.zip64 = npzw::Zip64::kNumpy;
  std::string path = tmpPath("mannequin.npz");
  npzw::writeFile(path, toZip(smplxMembers(src, o), o));
  lm::BodyModel b = lm::loadSmplx(path);
  compareModels(src, b, false);
  compareForward(src, b);
  // contact parts derived by region exist and are non-empty
  for (const char* part : {"left_foot_sole", "right_foot_sole", "gluteus", "back", "thighs", "left_hand", "right_hand"}) {
    BOOST_REQUIRE_MESSAGE(b.contactParts.count(part), part);
    BOOST_CHECK_MESSAGE(!b.contactParts.at(part).empty(), part);
  }
  std::remove(path.c_str());
}

BOOST_AUTO_TEST_CASE(malformed_models) {
  lm::BodyModel src = synth::syntheticBody(true);
  WriteOptions o;
  const auto good = smplxMembers(src, o);
  const int V = src.numVertices();
  auto with = [&](const std::string& key, Bytes value) {
    auto m = good;
    if (value.empty()) m.erase(key);
    else m[key] = value;
    return toZip(m, o);
  };
  auto contains = [](const std::string& e, const std::string& s) {
    BOOST_CHECK_MESSAGE(e.find(s) != std::string::npos, "'" << e << "' lacks '" << s << "'");
  };
  // not a zip
  std::string txt = "v_template = [[0, 0, 0]]\n";
  contains(loadError(Bytes(txt.begin(), txt.end()), "text.npz"), "not a zip file");
  // missing file
  std::string em;
  try { lm::loadSmplx(tmpPath("nope.npz")); } catch (const lm::Error& e) { em = e.what(); }
  contains(em, "cannot open file");
  // J_regressor of the wrong width
  std::vector<float> jr(size_t(lm::kJoints) * size_t(V - 1), 0.1f);
  contains(loadError(with("J_regressor", npzw::npyOf("<f4", {lm::kJoints, V - 1}, jr)), "jreg.npz"),
           "J_regressor must have shape (55, " + std::to_string(V) + ")");
  // a face index out of range
  {
    std::vector<uint32_t> f(src.faces.data(), src.faces.data() + src.faces.size());
    f[7] = uint32_t(V + 5);
    contains(loadError(with("f", npzw::npyOf("<u4", {(long long)src.faces.rows(), 3}, f)), "face.npz"),
             "face 2 has vertex index " + std::to_string(V + 5));
  }
  // kintree mismatch
  {
    std::vector<int64_t> kt(2 * lm::kJoints);
    for (int j = 0; j < lm::kJoints; ++j) { kt[size_t(j)] = lm::kJointParents[size_t(j)]; kt[size_t(lm::kJoints + j)] = j; }
    kt[18] = 13;  // left_elbow under left_collar
    contains(loadError(with("kintree_table", npzw::npyOf("<i8", {2, lm::kJoints}, kt)), "kintree.npz"),
             "kintree_table: parent of joint 18 (left_elbow) is 13");
    std::vector<int64_t> small(2 * 24, 0);
    contains(loadError(with("kintree_table", npzw::npyOf("<i8", {2, 24}, small)), "kintree24.npz"),
             "kintree_table must have shape (2, 55)");
  }
  // too few shape components
  {
    std::vector<float> sd(size_t(3 * V) * 5, 0.f);
    contains(loadError(with("shapedirs", npzw::npyOf("<f4", {V, 3, 5}, sd)), "shape5.npz"),
             "shapedirs has 5 shape components, need at least 10");
  }
  // posedirs of the wrong size, weights wrong shape, hands too few rows, missing member
  {
    std::vector<float> pd(size_t(3 * V) * 207, 0.f);
    contains(loadError(with("posedirs", npzw::npyOf("<f4", {V, 3, 207}, pd)), "pose.npz"), "posedirs must have shape");
    std::vector<float> w(size_t(V) * 24, 0.f);
    contains(loadError(with("weights", npzw::npyOf("<f4", {V, 24}, w)), "w24.npz"), "weights must have shape");
    std::vector<float> hc(6 * 45, 0.f);
    contains(loadError(with("hands_componentsl", npzw::npyOf("<f4", {6, 45}, hc)), "hands.npz"), "hands_componentsl must have shape");
    contains(loadError(with("v_template", Bytes{}), "novt.npz"), "missing member 'v_template'");
    std::vector<float> nan(size_t(3 * V), std::nanf(""));
    contains(loadError(with("v_template", npzw::npyOf("<f4", {V, 3}, nan)), "nan.npz"), "v_template contains NaN");
  }
  // a corrupt member inside an otherwise fine file
  {
    Bytes z = toZip(good, o);
    z[200] ^= 0xFF;
    std::string e = loadError(z, "corrupt.npz");
    BOOST_CHECK(!e.empty());
  }
}

// `longmotion inspect body --smplx FILE` on a good file, a non-zip and a wrong shape: exit status
// and one clear error line (the CLI prints lm::Error::what()). Skipped if the CLI is not built.
BOOST_AUTO_TEST_CASE(cli_inspect_smplx) {
  const char* cli = std::getenv("LONGMOTION_CLI");
  struct stat st;
  if (!cli || stat(cli, &st) != 0) {
    BOOST_TEST_MESSAGE("SKIPPED: LONGMOTION_CLI not set or not built (run through ctest)");
    return;
  }
  auto run = [&](const std::string& file, std::string& out, std::string& err) {
    std::string o = tmpPath("cli.out"), e = tmpPath("cli.err");
    std::string cmd = std::string("'") + cli + "' inspect body --smplx '" + file + "' --json > '" + o + "' 2> '" + e + "'";
    int rc = std::system(cmd.c_str());
    auto slurp = [](const std::string& p) { std::ifstream f(p); std::stringstream ss; ss << f.rdbuf(); return ss.str(); };
    out = slurp(o);
    err = slurp(e);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  };
  lm::BodyModel src = synth::syntheticBody(true);
  WriteOptions o;
  o.method = 8;
  o.zip64 = npzw::Zip64::kNumpy;
  std::string good = tmpPath("cli_good.npz");
  npzw::writeFile(good, toZip(smplxMembers(src, o), o));
  std::string out, err;
  int rc = run(good, out, err);
  BOOST_CHECK_MESSAGE(rc == 0, "inspect body --smplx exited " << rc << ": " << err);
  BOOST_CHECK_MESSAGE(out.find("\"joints\"") != std::string::npos && out.find("55") != std::string::npos, out);

  std::string bad = tmpPath("cli_notzip.npz");
  npzw::writeFile(bad, Bytes{'n', 'o', 't', ' ', 'a', ' ', 'z', 'i', 'p', '\n'});
  rc = run(bad, out, err);
  BOOST_CHECK(rc != 0);
  BOOST_CHECK_MESSAGE(err.find(bad + ": not a zip file") != std::string::npos, err);
  BOOST_CHECK_MESSAGE(std::count(err.begin(), err.end(), '\n') == 1, "one error line expected: " << err);

  auto members = smplxMembers(src, o);
  std::vector<float> jr(size_t(lm::kJoints) * 7, 0.1f);
  members["J_regressor"] = npzw::npyOf("<f4", {lm::kJoints, 7}, jr);
  std::string wrong = tmpPath("cli_wrongshape.npz");
  npzw::writeFile(wrong, toZip(members, o));
  rc = run(wrong, out, err);
  BOOST_CHECK(rc != 0);
  BOOST_CHECK_MESSAGE(err.find(wrong + ": J_regressor must have shape") != std::string::npos, err);
  BOOST_CHECK_MESSAGE(std::count(err.begin(), err.end(), '\n') == 1, "one error line expected: " << err);
  for (const std::string& p : {good, bad, wrong}) std::remove(p.c_str());
}
