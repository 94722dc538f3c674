// longmotion — the learned stages: SubgoalCVAE, RouteNet, PoseNet, BaseNet,
// each in two variants:
//
//   paper  the reference implementation: world-frame inputs (nothing canonicalized), the
//          "bi-LSTM" over the two steps [start, end] and one MLP head emitting all 60 frames;
//          CVAE conditioned on (scene, t + 6D r, β). Sizes of the reference implementation.
//   ours   inputs canonicalized to the segment start and a scene crop around the
//          segment; a decoder that is temporal per frame: per-frame features
//          (the linear interpolation of the frame, its time, for PoseNet the route) plus a
//          conditioning vector (start, end, scene feature) → residual dilated 1-D convolutions
//          over the 60 frames → a per-frame residual added to the linear interpolation. The CVAE
//          is conditioned on the scene crop, β and only the floor position and heading of the
//          body (x, z, sin h, cos h) — height, tilt and pose are generated, so a sub-goal on a
//          seat can be decoded sitting without being told so.
//
// Body vectors are 65 = t 3 + 6D r 6 + p 32 (PosePrior latent) + h 24. Segment
// outputs are the 60 in-between frames. Route = (t, r) per frame [B, 60, 9]; pose = (p, h)
// [B, 60, 56]. Parameter names are prefixed "route.", "pose.", "base.", "cvae.". The config is
// stored in the safetensors metadata ("config": JSON) so a weight file rebuilds its network.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "longmotion/nn/layers.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/training_data.h"

namespace lm {

enum class NetVariant { Paper, Ours };
const char* netVariantName(NetVariant v);
/// "paper" / "ours"; throws lm::Error naming `what` otherwise.
NetVariant parseNetVariant(const std::string& s, const std::string& what);

struct NetConfig {
  NetVariant variant = NetVariant::Ours;
  bool useScene = true;        ///< false: the no-scene ablation (scene feature omitted)
  bool routeTOnly = false;     ///< RouteNet ablation: predicts t only, r is slerped
  bool probes = false;         ///< ours RouteNet / PoseNet with useScene: per-frame scene probes (SegmentBatch::probes) too
  int points = 512;            ///< crop points fed to the PointNet
  int channels = 128;          ///< ours: temporal channels
  int blocks = 4;              ///< ours: residual temporal blocks (dilations 1, 2, 4, 8, …)
  std::string toJson() const;
  static NetConfig fromJson(const std::string& json, const std::string& what);
};

constexpr int kSegT = kSegmentFrames - 2;  ///< 60 in-between frames
constexpr int kRouteDim = 9;
constexpr int kPoseDimNet = kPoseLatent + 2 * kHandPca;  ///< 56

/// Shared pieces: the scene feature of a batch's crop points (PointNet 3 → 64 → 128 → 256)
/// followed by a projection; zeros-free — when useScene is false nothing is created.
struct SceneEncoder {
  nn::PointNetEncoder pointnet;
  nn::Linear proj;
  bool enabled = false;
  int dim = 0;
  SceneEncoder() = default;
  SceneEncoder(nn::ParamStore& ps, const std::string& name, bool enabled, int outDim, nn::Rng& rng);
  /// points [B, N, 3] → [B, dim] (invalid Var when disabled).
  nn::Var operator()(nn::Tape& t, nn::Var points) const;
};

/// The temporal decoder of the `ours` variants: y[b, k] = interp-part + head(conv-stack(
/// Linear(frameFeat[b, k]) + Linear(cond[b]))). frameFeat [B, T, F], cond [B, C] → [B, T, out].
struct TemporalDecoder {
  nn::Linear inFrame, inCond, head;
  std::vector<nn::Linear> convs;  ///< kernel 5, dilation 2^i, "same" zero padding
  int channels = 0;
  TemporalDecoder() = default;
  TemporalDecoder(nn::ParamStore& ps, const std::string& name, int frameDim, int condDim, int out, int channels,
                  int blocks, nn::Rng& rng);
  nn::Var operator()(nn::Tape& t, nn::Var frameFeat, nn::Var cond) const;
};

/// Per-frame time features [B, 60, 3] = (s, sin πs, cos πs) with s = k / 61.
nn::Tensor timeFeatures(int batch);

class RouteNet {
 public:
  RouteNet(const NetConfig& c, uint64_t seed);
  /// → route [B, 60, 9] (t, raw 6D r) in the batch's frame (canonical or world).
  nn::Var forward(nn::Tape& t, const SegmentBatch& b) const;
  const NetConfig& config() const { return cfg_; }
  nn::ParamStore& params() { return ps_; }
  const nn::ParamStore& params() const { return ps_; }
 private:
  NetConfig cfg_;
  nn::ParamStore ps_;
  SceneEncoder scene_;
  nn::BiLSTM lstm_;
  nn::MLP head_;
  TemporalDecoder dec_;
};

class PoseNet {
 public:
  PoseNet(const NetConfig& c, uint64_t seed);
  /// route [B, 60, 9] (from RouteNet, frozen, or ground truth) → pose [B, 60, 56] (p, h).
  nn::Var forward(nn::Tape& t, const SegmentBatch& b, nn::Var route) const;
  const NetConfig& config() const { return cfg_; }
  nn::ParamStore& params() { return ps_; }
  const nn::ParamStore& params() const { return ps_; }
 private:
  NetConfig cfg_;
  nn::ParamStore ps_;
  SceneEncoder scene_;
  nn::BiLSTM lstm_;
  nn::Linear routeProj_;
  nn::MLP head_;
  TemporalDecoder dec_;
};

/// One network for route and pose: → [B, 60, 65].
class BaseNet {
 public:
  BaseNet(const NetConfig& c, uint64_t seed);
  nn::Var forward(nn::Tape& t, const SegmentBatch& b) const;
  const NetConfig& config() const { return cfg_; }
  nn::ParamStore& params() { return ps_; }
  const nn::ParamStore& params() const { return ps_; }
 private:
  NetConfig cfg_;
  nn::ParamStore ps_;
  SceneEncoder scene_;
  nn::BiLSTM lstm_;
  nn::MLP head_;
  TemporalDecoder dec_;
};

/// Sub-goal CVAE (the same sizes for both variants; they differ in the condition):
/// condition paper = [scene 256, t + 6D r of the body 9, β 10] → 512;
///           ours  = [scene 256, cvae condition 8 (above), β 10] → 512.
class SubgoalCVAE {
 public:
  SubgoalCVAE(const NetConfig& c, uint64_t seed);
  /// Condition vector [B, 512] of a batch.
  nn::Var condition(nn::Tape& t, const SubgoalBatch& b) const;
  /// body [B, 65] + condition → (μ, log σ²) [B, 32] each.
  void encode(nn::Tape& t, nn::Var body, nn::Var cond, nn::Var& mu, nn::Var& logvar) const;
  /// z [B, 32] + condition → body [B, 65].
  nn::Var decode(nn::Tape& t, nn::Var z, nn::Var cond) const;
  const NetConfig& config() const { return cfg_; }
  nn::ParamStore& params() { return ps_; }
  const nn::ParamStore& params() const { return ps_; }
 private:
  NetConfig cfg_;
  nn::ParamStore ps_;
  nn::PointNetEncoder pointnet_;
  nn::Linear condFc_, encIn_, encMu_, encLogvar_, decIn_, decOut_;
  nn::ResBlock enc1_, enc2_, dec1_, dec2_;
};

bool netFileExists(const std::string& path);

/// Weights with the config in the metadata ("config", "kind" = route|pose|base|cvae).
void saveNet(const nn::ParamStore& ps, const NetConfig& c, const std::string& kind, const std::string& path,
             nn::Dtype dtype, const std::map<std::string, std::string>& extra = {});
/// Reads the config of a weight file (throws lm::Error naming the file for a wrong kind).
NetConfig loadNetConfig(const std::string& bytes, const std::string& kind, const std::string& source);

/// Whole file as bytes; throws lm::Error "<path>: cannot open".
std::string readNetFile(const std::string& path);
/// A file of one network, or an ensemble of K independently trained members of one config
/// (metadata "members" = K, tensors "m<k>/<name>"): the number of members (1 for a plain file).
/// Throws lm::Error naming the source for a bad "members" value.
int netMemberCount(const std::string& bytes, const std::string& source);
/// Tensor-name prefix of member k of a file with `members` members ("" for a plain file).
std::string netMemberPrefix(int k, int members);
/// A network file decoded once: the config of every member (member k: metadata "member<k>_config"
/// when it differs from member 0's "config"; an ensemble may mix, e.g., RouteNets with and without
/// scene input) and all tensors. Throws lm::Error naming the source for a wrong kind or a bad config.
struct NetFile {
  std::vector<NetConfig> configs;
  std::map<std::string, nn::Tensor> tensors;
};
NetFile decodeNetFile(const std::string& bytes, const std::string& kind, const std::string& source);
/// decodeNetFile(...).configs.
std::vector<NetConfig> loadNetMemberConfigs(const std::string& bytes, const std::string& kind, const std::string& source);
/// Writes network files of one kind as one ensemble file at path: every member of each input in
/// order (an ensemble input contributes all its members), tensors under "m<k>/", the first
/// member's metadata plus "members" and "member<k>_config" where a member's config differs.
/// Members may differ in config (scene input, probes, sizes) but not in variant or crop points
/// (one batch feeds them all). One plain member is copied as it is. Throws lm::Error naming the
/// file that does not match. Stored as dtype (the committed files: Q8, nn/safetensors.h). Returns
/// the number of members written.
int packNetMembers(const std::vector<std::string>& memberPaths, const std::string& path, nn::Dtype dtype = nn::Dtype::Q8);

/// Every member of a network file, rebuilt from its config (a plain file gives one). Throws
/// lm::Error naming the source for a wrong kind or mismatching tensors.
template <class Net>
std::vector<std::unique_ptr<Net>> netMembersFromBytes(const std::string& bytes, const std::string& kind, const std::string& source) {
  const NetFile f = decodeNetFile(bytes, kind, source);  // once: an 8-member file decoded per member was 9 decodes
  const int K = int(f.configs.size());
  std::vector<std::unique_ptr<Net>> out;
  for (int k = 0; k < K; ++k) {
    out.push_back(std::make_unique<Net>(f.configs[size_t(k)], 1));
    nn::assignParams(out.back()->params(), f.tensors, source, false, netMemberPrefix(k, K));
  }
  return out;
}

/// Checks that member k of a RouteNet and of a PoseNet ensemble can be a trained pair: as many
/// members, the same variant, and the same scene input per member. Throws lm::Error naming source.
void checkSegmentPairs(const std::vector<const RouteNet*>& routes, const std::vector<const PoseNet*>& poses, const std::string& source);

/// A network rebuilt from its weight file (config from the metadata), or nullptr when the file
/// does not exist; of an ensemble file, its first member. Throws lm::Error naming the file for a
/// wrong kind or mismatching tensors.
template <class Net>
std::unique_ptr<Net> loadNetIfExists(const std::string& path, const std::string& kind) {
  if (!netFileExists(path)) return nullptr;
  auto members = netMembersFromBytes<Net>(readNetFile(path), kind, path);
  return std::move(members.front());
}
/// All members of a weight file, or none when it does not exist.
template <class Net>
std::vector<std::unique_ptr<Net>> loadNetMembersIfExists(const std::string& path, const std::string& kind) {
  if (!netFileExists(path)) return {};
  return netMembersFromBytes<Net>(readNetFile(path), kind, path);
}

}  // namespace lm
