// Shared pieces of the learned stages: variants, configs, scene encoder, temporal decoder,
// weight files. Contract in networks.h.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <nlohmann/json.hpp>

#include "longmotion/networks.h"
#include "longmotion/portable_math.h"
#include "longmotion/nn/ops.h"
#include "longmotion/nn/safetensors.h"

namespace lm {

using nn::Var;

const char* netVariantName(NetVariant v) { return v == NetVariant::Paper ? "paper" : "ours"; }

NetVariant parseNetVariant(const std::string& s, const std::string& what) {
  if (s == "paper") return NetVariant::Paper;
  if (s == "ours") return NetVariant::Ours;
  throw Error(what + ": unknown model variant '" + s + "' (expected paper or ours)");
}

std::string NetConfig::toJson() const {
  nlohmann::json j;
  j["variant"] = netVariantName(variant);
  j["use_scene"] = useScene;
  j["route_t_only"] = routeTOnly;
  if (probes) j["scene_probes"] = true;  // absent in files written before the probes
  j["points"] = points;
  j["channels"] = channels;
  j["blocks"] = blocks;
  return j.dump();
}

NetConfig NetConfig::fromJson(const std::string& json, const std::string& what) {
  NetConfig c;
  try {
    const auto j = nlohmann::json::parse(json);
    c.variant = parseNetVariant(j.at("variant").get<std::string>(), what);
    c.useScene = j.at("use_scene").get<bool>();
    c.routeTOnly = j.value("route_t_only", false);
    c.probes = j.value("scene_probes", false);
    c.points = j.at("points").get<int>();
    c.channels = j.at("channels").get<int>();
    c.blocks = j.at("blocks").get<int>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": bad network config: " + e.what());
  }
  if (c.points < 16 || c.points > 8192 || c.channels < 8 || c.channels > 2048 || c.blocks < 1 || c.blocks > 8)
    throw Error(what + ": network config out of range: " + json);
  return c;
}

SceneEncoder::SceneEncoder(nn::ParamStore& ps, const std::string& name, bool on, int outDim, nn::Rng& rng)
    : enabled(on), dim(on ? outDim : 0) {
  if (!on) return;
  pointnet = nn::PointNetEncoder(ps, name + ".pointnet", rng);
  proj = nn::Linear(ps, name + ".proj", 256, outDim, rng);
}

Var SceneEncoder::operator()(nn::Tape& t, Var points) const {
  if (!enabled) return Var();
  return nn::leakyRelu(proj(t, pointnet(t, points)));
}

TemporalDecoder::TemporalDecoder(nn::ParamStore& ps, const std::string& name, int frameDim, int condDim, int out,
                                 int ch, int blocks, nn::Rng& rng)
    : channels(ch) {
  inFrame = nn::Linear(ps, name + ".in_frame", frameDim, ch, rng);
  inCond = nn::Linear(ps, name + ".in_cond", condDim, ch, rng);
  for (int i = 0; i < blocks; ++i) convs.emplace_back(ps, name + ".conv" + std::to_string(i), 5 * ch, ch, rng);
  head = nn::Linear(ps, name + ".head", ch, out, rng);
  // Start near the linear interpolation: the head's residual is small at initialization.
  head.weight->value.data *= 0.1f;
  head.bias->value.data.setZero();
}

namespace {
// y[:, k] = x[:, k + o], zero outside [0, T).
Var shiftTime(nn::Tape& t, Var x, int o) {
  const nn::Shape s = x.shape();
  const int B = s[0], T = s[1], C = s[2];
  if (o == 0) return x;
  const int a = std::min(std::abs(o), T);
  Var z = t.constant(nn::Tensor::zeros(nn::Shape{B, a, C}));
  if (a == T) return z;
  if (o > 0) return nn::concat({nn::slice(x, 1, a, T - a), z}, 1);
  return nn::concat({z, nn::slice(x, 1, 0, T - a)}, 1);
}
}  // namespace

Var TemporalDecoder::operator()(nn::Tape& t, Var frameFeat, Var cond) const {
  const int B = frameFeat.shape()[0];
  Var h = inFrame(t, frameFeat);                                   // [B, T, C]
  Var c = nn::reshape(inCond(t, cond), nn::Shape{B, 1, channels});  // broadcast over time
  h = nn::leakyRelu(nn::add(h, c));
  for (size_t i = 0; i < convs.size(); ++i) {
    const int d = 1 << int(i);
    Var taps = nn::concat({shiftTime(t, h, -2 * d), shiftTime(t, h, -d), h, shiftTime(t, h, d), shiftTime(t, h, 2 * d)}, 2);
    h = nn::add(h, nn::leakyRelu(convs[i](t, taps)));
  }
  return head(t, h);
}

nn::Tensor timeFeatures(int batch) {
  nn::Tensor f(nn::Shape{batch, kSegT, 3});
  for (int b = 0; b < batch; ++b)
    for (int k = 0; k < kSegT; ++k) {
      const float s = float(k + 1) / float(kSegT + 1);
      float* p = f.ptr() + (size_t(b) * kSegT + k) * 3;
      p[0] = s, p[1] = pm::sin(3.14159265f * s), p[2] = pm::cos(3.14159265f * s);
    }
  return f;
}

void saveNet(const nn::ParamStore& ps, const NetConfig& c, const std::string& kind, const std::string& path,
             nn::Dtype dtype, const std::map<std::string, std::string>& extra) {
  std::map<std::string, std::string> meta = extra;
  meta["format"] = "longmotion-net-1";
  meta["kind"] = kind;
  meta["config"] = c.toJson();
  nn::saveParams(ps, path, dtype, meta);
}

bool netFileExists(const std::string& path) { return std::ifstream(path, std::ios::binary).good(); }

std::string readNetFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

NetConfig loadNetConfig(const std::string& bytes, const std::string& kind, const std::string& source) {
  return loadNetMemberConfigs(bytes, kind, source).front();
}

}  // namespace lm

namespace lm {

std::string netMemberPrefix(int k, int members) { return members > 1 ? "m" + std::to_string(k) + "/" : std::string(); }

namespace {
int memberCountOf(const std::map<std::string, std::string>& meta, const std::string& source) {
  auto it = meta.find("members");
  if (it == meta.end()) return 1;
  char* end = nullptr;
  const long k = std::strtol(it->second.c_str(), &end, 10);
  if (end == it->second.c_str() || *end != '\0' || k < 1 || k > 64)
    throw Error(source + ": metadata 'members' must be an integer 1..64, got '" + it->second + "'");
  return int(k);
}
std::string memberConfigOf(const std::map<std::string, std::string>& meta, int k) {
  auto it = meta.find("member" + std::to_string(k) + "_config");
  return it != meta.end() ? it->second : meta.at("config");
}
}  // namespace

int netMemberCount(const std::string& bytes, const std::string& source) {
  std::map<std::string, std::string> meta;
  nn::decodeSafetensors(bytes, source, &meta);
  return memberCountOf(meta, source);
}

NetFile decodeNetFile(const std::string& bytes, const std::string& kind, const std::string& source) {
  std::map<std::string, std::string> meta;
  NetFile f;
  f.tensors = nn::decodeSafetensors(bytes, source, &meta);
  if (meta["format"] != "longmotion-net-1") throw Error(source + ": not a longmotion network file");
  if (meta["kind"] != kind) throw Error(source + ": holds a '" + meta["kind"] + "' network, expected '" + kind + "'");
  const int K = memberCountOf(meta, source);
  for (int k = 0; k < K; ++k) f.configs.push_back(NetConfig::fromJson(memberConfigOf(meta, k), source));
  return f;
}

std::vector<NetConfig> loadNetMemberConfigs(const std::string& bytes, const std::string& kind, const std::string& source) {
  return decodeNetFile(bytes, kind, source).configs;
}

int packNetMembers(const std::vector<std::string>& memberPaths, const std::string& path, nn::Dtype dtype) {
  if (memberPaths.empty()) throw Error(path + ": no members to pack");
  struct Member {
    std::map<std::string, nn::Tensor> tensors;
    std::string config, source;
  };
  std::vector<Member> members;
  std::map<std::string, std::string> meta0;
  NetConfig c0;
  for (size_t f = 0; f < memberPaths.size(); ++f) {
    const std::string& src = memberPaths[f];
    std::map<std::string, std::string> meta;
    std::map<std::string, nn::Tensor> all = nn::decodeSafetensors(readNetFile(src), src, &meta);
    if (meta["format"] != "longmotion-net-1") throw Error(src + ": not a longmotion network file");
    if (f == 0) {
      meta0 = meta;
      c0 = NetConfig::fromJson(meta["config"], src);
    } else if (meta["kind"] != meta0["kind"]) {
      throw Error(src + ": holds a '" + meta["kind"] + "' network, " + memberPaths[0] + " a '" + meta0["kind"] + "' one");
    }
    const int K = memberCountOf(meta, src);
    const std::string name = src.substr(src.find_last_of('/') + 1);
    for (int k = 0; k < K; ++k) {
      Member m;
      m.config = memberConfigOf(meta, k);
      m.source = K > 1 ? name + "#" + std::to_string(k) : name;
      const NetConfig c = NetConfig::fromJson(m.config, src);
      if (c.variant != c0.variant || c.points != c0.points)
        throw Error(src + ": member " + std::to_string(k) + " is another variant or crop size than " + memberPaths[0] + " (" + m.config + ")");
      const std::string prefix = netMemberPrefix(k, K);
      for (auto& kv : all)
        if (kv.first.compare(0, prefix.size(), prefix) == 0) m.tensors[kv.first.substr(prefix.size())] = kv.second;
      if (m.tensors.empty()) throw Error(src + ": member " + std::to_string(k) + " has no tensors");
      members.push_back(std::move(m));
    }
  }
  const int K = int(members.size());
  if (K > 64) throw Error(path + ": " + std::to_string(K) + " members, at most 64");
  // metadata: member 0's (its training record), one ensemble record, the other members' configs
  // where they differ and their sources
  for (auto it = meta0.begin(); it != meta0.end();)
    it = it->first.rfind("member", 0) == 0 ? meta0.erase(it) : std::next(it);  // "members", "member<k>_…"
  meta0["config"] = members[0].config;
  std::vector<std::string> names;
  std::vector<nn::NamedTensor> list;
  for (int k = 0; k < K; ++k)
    for (auto& kv : members[size_t(k)].tensors) names.push_back(netMemberPrefix(k, K) + kv.first);
  size_t q = 0;
  for (int k = 0; k < K; ++k)
    for (auto& kv : members[size_t(k)].tensors) list.push_back({names[q++], &kv.second});
  if (K > 1) {
    meta0["members"] = std::to_string(K);
    for (int k = 1; k < K; ++k) {
      meta0["member" + std::to_string(k) + "_source"] = members[size_t(k)].source;
      if (members[size_t(k)].config != members[0].config) meta0["member" + std::to_string(k) + "_config"] = members[size_t(k)].config;
    }
  }
  nn::saveSafetensors(path, list, dtype, meta0);
  return K;
}

void checkSegmentPairs(const std::vector<const RouteNet*>& routes, const std::vector<const PoseNet*>& poses, const std::string& source) {
  if (routes.size() != poses.size())
    throw Error(source + ": " + std::to_string(routes.size()) + " RouteNet members but " + std::to_string(poses.size()) +
                " PoseNet members (member k of PoseNet is trained on member k of RouteNet)");
  for (size_t k = 0; k < routes.size(); ++k) {
    if (routes[k]->config().variant != poses[k]->config().variant)
      throw Error(source + ": RouteNet and PoseNet member " + std::to_string(k + 1) + " are different variants");
    if (routes[k]->config().useScene != poses[k]->config().useScene)
      throw Error(source + ": RouteNet and PoseNet member " + std::to_string(k + 1) + " differ in scene input (not a trained pair)");
  }
}

}  // namespace lm
