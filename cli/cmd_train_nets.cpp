// `longmotion train route|pose|base|cvae|all`: trains the learned stages on a dataset file
// (`longmotion dataset build`), data-parallel over --threads replicas, with a progress line,
// per-epoch checkpoints (resume with --resume), a CSV log and an SVG plot of the curves.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/dataset.h"
#include "longmotion/mannequin.h"
#include "longmotion/nn/ops.h"
#include "longmotion/nn/safetensors.h"
#include "longmotion/training.h"
#include "plot.h"

namespace lm::cli {

int evalRecon(const std::vector<std::string>& argv);

namespace {

namespace fs = std::filesystem;

std::uint64_t mixSeed(std::uint64_t a, std::uint64_t b) {
  std::uint64_t z = a ^ (b + 0x9E3779B97F4A7C15ull + (a << 6) + (a >> 2));
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

struct Common {
  std::string data, out;
  NetVariant variant = NetVariant::Ours;
  bool noScene = false, routeTOnly = false, resume = false, keepBest = false, probes = true;
  int epochs = 0, batch = 0, threads = 2, seed = 1, limit = 0;
  int averageLast = -1;  // --average-last N: the result is the mean of the last N epochs' weights (-1: default)
  int members = 0;       // --members K (route): an ensemble of K networks, seeds S..S+K-1 (0: default)
  int member = -1;       // which member this run trains (set by trainSegmentMembers)
  float lr = 0;
  float jointLoss = 0;  // weight of the joint term of route / pose training (ours)
  std::string prior;
};

/// File stem of a trained network: <kind>_<variant>[_noscene][_tonly].
std::string netName(const std::string& kind, const NetConfig& c) {
  std::string n = kind + "_" + netVariantName(c.variant);
  if (!c.useScene) n += "_noscene";
  if (c.routeTOnly) n += "_tonly";
  return n;
}

NetConfig configOf(const Common& o) {
  NetConfig c;
  c.variant = o.variant;
  c.useScene = !o.noScene;
  c.routeTOnly = o.routeTOnly;
  c.probes = o.probes && c.useScene && c.variant == NetVariant::Ours;
  return c;
}

// The generic loop: shuffled epochs of batches, each batch split over the replicas.
struct Loop {
  std::string name, title;
  std::vector<nn::ParamStore*> replicas;
  std::vector<int> train, val;
  int epochs = 1, batch = 16, seed = 1;
  float lr = 1e-3f;
  // loss of a part of a batch on replica r (gradients accumulated into that replica); epoch is
  // fractional (for annealing)
  std::function<double(int r, const std::vector<int>& idx, nn::Rng& rng, double epoch)> step;
  // validation loss over the given indices (no gradients)
  std::function<double(const std::vector<int>& idx)> validate;
  bool keepBest = false;    // result = weights of the best validation epoch (--keep-best)
  // result = the mean of the weights at the ends of the last averageLast epochs (stochastic weight
  // averaging, Izmailov et al. 2018: a flatter point of the same basin, which generalizes better)
  int averageLast = 0;
  std::string extraColumn;  // optional second validation metric name
  std::function<double()> extra;
};

void saveCheckpoint(const std::string& path, nn::ParamStore& ps, nn::Adam& adam, int epoch, const std::string& csv) {
  std::vector<nn::Tensor> tensors;
  tensors.reserve(2 * adam.params().size());
  std::vector<nn::NamedTensor> named;
  for (const nn::Parameter* p : ps.all()) named.push_back({p->name, &p->value});
  const auto& ap = adam.params();
  auto& m1 = adam.firstMoments();
  auto& m2 = adam.secondMoments();
  for (size_t i = 0; i < ap.size() && i < m1.size(); ++i) {
    tensors.push_back(nn::Tensor::fromMat(m1[i]));
    tensors.push_back(nn::Tensor::fromMat(m2[i]));
  }
  for (size_t i = 0; i < ap.size() && i < m1.size(); ++i) {
    named.push_back({"adam.m." + ap[i]->name, &tensors[2 * i]});
    named.push_back({"adam.v." + ap[i]->name, &tensors[2 * i + 1]});
  }
  nn::saveSafetensors(path, named, nn::Dtype::F32,
                      {{"epoch", std::to_string(epoch)}, {"step", std::to_string(adam.stepCount())}, {"csv", csv}});
}

// Returns the last finished epoch (0 when there is no checkpoint).
int loadCheckpoint(const std::string& path, nn::ParamStore& ps, nn::Adam& adam, std::string& csv) {
  if (!fs::exists(path)) return 0;
  std::map<std::string, std::string> meta;
  auto t = nn::loadSafetensors(path, &meta);
  for (nn::Parameter* p : ps.all()) {
    auto it = t.find(p->name);
    if (it == t.end() || it->second.shape != p->value.shape) throw Error(path + ": checkpoint does not match the network (" + p->name + ")");
    p->value = it->second;
  }
  const auto& ap = adam.params();
  auto& m1 = adam.firstMoments();
  auto& m2 = adam.secondMoments();
  for (size_t i = 0; i < ap.size() && i < m1.size(); ++i) {
    auto a = t.find("adam.m." + ap[i]->name), b = t.find("adam.v." + ap[i]->name);
    if (a == t.end() || b == t.end()) throw Error(path + ": checkpoint lacks optimizer state for " + ap[i]->name);
    m1[i] = a->second.data;
    m2[i] = b->second.data;
  }
  adam.setStepCount(std::stoi(meta["step"]));
  csv = meta["csv"];
  return std::stoi(meta["epoch"]);
}

nlohmann::json runLoop(Loop& L, const std::string& outDir, bool resume) {
  nn::ParamStore& master = *L.replicas[0];
  nn::Adam adam(master, nn::AdamOptions{L.lr});
  const int steps = std::max<int>(1, int(L.train.size()) / L.batch);
  adam.schedule = nn::cosineDecay(L.epochs * steps, L.lr * 0.05f);
  fs::create_directories(outDir + "/checkpoints");
  fs::create_directories(outDir + "/logs");
  const std::string ckpt = outDir + "/checkpoints/" + L.name + ".safetensors";
  std::string csv = "epoch,train_loss,val_loss" + (L.extraColumn.empty() ? "" : "," + L.extraColumn) + ",seconds\n";
  int startEpoch = 1;
  if (resume) {
    const int done = loadCheckpoint(ckpt, master, adam, csv);
    if (done > 0) std::fprintf(stderr, "train %s: resuming after epoch %d (%s)\n", L.name.c_str(), done, ckpt.c_str());
    startEpoch = done + 1;
  }
  const auto t0 = std::chrono::steady_clock::now();
  double lastVal = std::nan(""), lastExtra = std::nan(""), lastTrain = std::nan("");
  double bestVal = std::nan("");
  int bestEpoch = 0;
  std::vector<nn::Mat> best, avgSum;
  int averaged = 0;
  for (int ep = startEpoch; ep <= L.epochs; ++ep) {
    nn::Rng shuffle(mixSeed(std::uint64_t(L.seed), std::uint64_t(ep)));
    std::vector<int> order = L.train;
    for (size_t i = order.size() - 1; i > 0; --i) std::swap(order[i], order[size_t(shuffle.next() % (i + 1))]);
    double sum = 0;
    int nb = 0;
    for (int b = 0; b < steps; ++b) {
      std::vector<int> idx(order.begin() + b * L.batch, order.begin() + std::min<size_t>(order.size(), size_t(b + 1) * L.batch));
      const double epochF = ep - 1 + double(b) / steps;
      const double loss = parallelStep(L.replicas, int(idx.size()), [&](int r, int first, int count) {
        std::vector<int> part(idx.begin() + first, idx.begin() + first + count);
        nn::Rng rng(mixSeed(mixSeed(std::uint64_t(L.seed), std::uint64_t(ep * 100000 + b)), std::uint64_t(r)));
        return L.step(r, part, rng, epochF);
      });
      if (!std::isfinite(loss)) throw Error("train " + L.name + ": loss became non-finite at epoch " + std::to_string(ep));
      nn::clipGradNorm(adam.params(), 10.0f);
      adam.step();
      sum += loss, ++nb;
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "\r%s  epoch %d/%d  batch %d/%d  loss %.4f  val %.4f  (%.0f s)   ", L.title.c_str(), ep, L.epochs,
                   b + 1, steps, sum / nb, lastVal, el);
    }
    lastTrain = sum / nb;
    lastVal = L.validate ? L.validate(L.val) : std::nan("");
    // early stopping: the weights of the best validation epoch are the result
    if (std::isfinite(lastVal) && (!(lastVal >= bestVal) || best.empty())) {
      bestVal = lastVal, bestEpoch = ep;
      best.clear();
      for (const nn::Parameter* p : master.all()) best.push_back(p->value.data);
    }
    if (L.averageLast > 0 && ep > L.epochs - L.averageLast) {
      const auto& ps = master.all();
      if (avgSum.empty())
        for (const nn::Parameter* p : ps) avgSum.push_back(p->value.data);
      else
        for (size_t i = 0; i < ps.size(); ++i) avgSum[i] += ps[i]->value.data;
      ++averaged;
    }
    if (L.extra && (ep % 5 == 0 || ep == L.epochs)) lastExtra = L.extra();
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    char line[256];
    if (L.extraColumn.empty())
      std::snprintf(line, sizeof line, "%d,%.6f,%.6f,%.1f\n", ep, lastTrain, lastVal, el);
    else
      std::snprintf(line, sizeof line, "%d,%.6f,%.6f,%.4f,%.1f\n", ep, lastTrain, lastVal, (ep % 5 == 0 || ep == L.epochs) ? lastExtra : std::nan(""), el);
    csv += line;
    saveCheckpoint(ckpt, master, adam, ep, csv);
    writeFileAtomic(outDir + "/logs/" + L.name + ".csv", csv);
    // curves from the CSV (so a resumed run plots its whole history)
    Series tr{"train loss", {}, {}}, va{"validation loss", {}, {}};
    size_t pos = csv.find('\n') + 1;
    while (pos < csv.size()) {
      const size_t e = csv.find('\n', pos);
      double a = 0, x = 0, y = 0;
      if (std::sscanf(csv.c_str() + pos, "%lf,%lf,%lf", &a, &x, &y) == 3) {
        tr.x.push_back(a), tr.y.push_back(x);
        if (std::isfinite(y)) va.x.push_back(a), va.y.push_back(y);
      }
      pos = e == std::string::npos ? csv.size() : e + 1;
    }
    writeFileAtomic(outDir + "/logs/" + L.name + ".svg", svgLinePlot(L.title, "epoch", {tr, va}, true));
  }
  std::fprintf(stderr, "\n");
  if (!best.empty() && L.keepBest) {
    for (size_t i = 0; i < master.all().size(); ++i) master.all()[i]->value.data = best[i];
    std::fprintf(stderr, "%s: keeping epoch %d (best validation loss %.5f)\n", L.name.c_str(), bestEpoch, bestVal);
  } else if (averaged > 0) {
    for (size_t i = 0; i < master.all().size(); ++i) master.all()[i]->value.data = avgSum[i] * (1.f / float(averaged));
    if (L.validate) lastVal = L.validate(L.val);
    std::fprintf(stderr, "%s: the mean of the last %d epochs' weights (validation loss %.5f)\n", L.name.c_str(), averaged, lastVal);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json j;
  j["name"] = L.name;
  j["epochs"] = L.epochs;
  j["train_loss"] = lastTrain;
  j["val_loss"] = lastVal;
  j["best_epoch"] = bestEpoch;
  j["best_val_loss"] = bestVal;
  j["kept_epoch"] = (!best.empty() && L.keepBest) ? bestEpoch : L.epochs;
  if (averaged > 0 && !L.keepBest) j["averaged_epochs"] = averaged;
  if (!L.extraColumn.empty()) j[L.extraColumn] = lastExtra;
  j["seconds_this_run"] = seconds;
  j["train_samples"] = L.train.size();
  j["val_samples"] = L.val.size();
  return j;
}

std::vector<int> limited(std::vector<int> v, int limit) {
  if (limit > 0 && int(v.size()) > limit) v.resize(size_t(limit));
  return v;
}

std::map<std::string, std::string> trainMeta(const Common& o, const nlohmann::json& res) {
  std::map<std::string, std::string> m = {{"dataset", fs::path(o.data).filename().string()}, {"result", res.dump()}, {"seed", std::to_string(o.seed)}};
  if (o.jointLoss > 0) m["joint_loss"] = std::to_string(o.jointLoss);
  return m;
}

// ---------------------------------------------------------------- per network

template <class Net>
std::vector<std::unique_ptr<Net>> makeReplicas(const NetConfig& c, int threads, uint64_t seed) {
  std::vector<std::unique_ptr<Net>> v;
  for (int i = 0; i < std::max(1, threads); ++i) v.push_back(std::make_unique<Net>(c, seed));
  return v;
}

template <class Net>
std::vector<nn::ParamStore*> storesOf(std::vector<std::unique_ptr<Net>>& v) {
  std::vector<nn::ParamStore*> s;
  for (auto& n : v) s.push_back(&n->params());
  return s;
}

// One tape per replica, reused across steps: Tape::clear() keeps every buffer, so a training
// step does not re-allocate (and page-fault) its activations.
std::vector<std::unique_ptr<nn::Tape>> makeTapes(int n) {
  std::vector<std::unique_ptr<nn::Tape>> v;
  for (int i = 0; i < std::max(1, n); ++i) v.push_back(std::make_unique<nn::Tape>());
  return v;
}

nlohmann::json trainSegmentNet(const std::string& kind, const Common& o, const TrainingData& d, const BodyModel& body) {
  const NetConfig cfg = configOf(o);
  auto tapes = makeTapes(o.threads);
  BatchOptions bo;
  bo.points = cfg.points;
  bo.world = cfg.variant == NetVariant::Paper;
  const std::string name = netName(kind, cfg);
  const bool isMember = o.member >= 0 && o.members > 1;
  const std::string runName = isMember ? name + "_m" + std::to_string(o.member + 1) : name;  // logs, checkpoints
  Loop L;
  L.name = runName;
  L.title = "train " + runName;
  L.train = limited(d.segmentIndices(Split::Train), o.limit);
  L.val = limited(d.segmentIndices(Split::Validation), o.limit);
  L.epochs = o.epochs > 0 ? o.epochs : 20;  // the paper's; ours too, with early stopping
  L.batch = o.batch > 0 ? o.batch : 16;
  L.lr = o.lr > 0 ? o.lr : 1e-3f;
  L.seed = o.seed;
  L.keepBest = o.keepBest;
  // stochastic weight averaging over the last 8 epochs by default for `ours` (the committed
  // recipe, models/README.md); the paper variants keep the last epoch
  L.averageLast = std::min(o.averageLast >= 0 ? o.averageLast : (cfg.variant == NetVariant::Ours ? 8 : 0), L.epochs);
  if (L.train.empty()) throw Error("train " + name + ": the dataset has no training segments");
  std::vector<std::unique_ptr<RouteNet>> routes;
  std::vector<std::unique_ptr<PoseNet>> poses;
  std::vector<std::unique_ptr<BaseNet>> bases;
  std::unique_ptr<RouteNet> frozen;
  const uint64_t netSeed = mixSeed(std::uint64_t(o.seed), kind == "route" ? 11 : kind == "pose" ? 12 : 13);
  // joint term (ours route / pose): the prior and one body context per replica thread
  std::unique_ptr<PosePrior> jointPrior;
  std::vector<SegmentJointTerm> jterms(size_t(std::max(1, o.threads)));
  const bool useJoints = o.jointLoss > 0 && cfg.variant == NetVariant::Ours && (kind == "route" || kind == "pose");
  if (useJoints) {
    jointPrior = std::make_unique<PosePrior>(1);
    jointPrior->load(o.prior);
    for (auto& jt : jterms) jt = SegmentJointTerm{jointPrior.get(), segmentJointContext(body), o.jointLoss};
  }
  auto jtOf = [&](int r) { return useJoints ? &jterms[size_t(r)] : nullptr; };
  auto valSegments = [&](const std::vector<int>& idx, const std::function<double(const SegmentBatch&)>& f) {
    double s = 0;
    int n = 0;
    SegmentBatch b;
    for (size_t i = 0; i < idx.size(); i += 32) {
      std::vector<int> part(idx.begin() + i, idx.begin() + std::min(idx.size(), i + 32));
      makeSegmentBatch(d, part, body, bo, nullptr, b);
      s += f(b) * b.size(), n += b.size();
    }
    return n ? s / n : std::nan("");
  };
  if (kind == "route") {
    routes = makeReplicas<RouteNet>(cfg, o.threads, netSeed);
    L.replicas = storesOf(routes);
    L.step = [&](int r, const std::vector<int>& idx, nn::Rng& rng, double) {
      SegmentBatch b;
      makeSegmentBatch(d, idx, body, bo, &rng, b);
      nn::Tape& t = *tapes[size_t(r)];
      t.clear();
      nn::Var loss = routeLoss(t, *routes[size_t(r)], b, jtOf(r));
      t.backward(loss);
      return double(loss.value().item());
    };
    L.validate = [&](const std::vector<int>& idx) {
      return valSegments(idx, [&](const SegmentBatch& b) { nn::Tape t; return double(routeLoss(t, *routes[0], b, jtOf(0)).value().item()); });
    };
  } else if (kind == "pose") {
    NetConfig rc = cfg;
    rc.routeTOnly = false;
    const std::string rpath = o.out + "/" + netName("route", rc) + ".safetensors";
    if (!fs::exists(rpath)) throw Error("train " + name + ": needs the frozen RouteNet " + rpath + " (train route first)");
    {  // member k of PoseNet is trained on member k of RouteNet
      auto members = netMembersFromBytes<RouteNet>(readNetFile(rpath), "route", rpath);
      const int k = std::max(0, o.member);
      if (int(members.size()) != std::max(1, o.members))
        throw Error("train " + name + ": " + rpath + " has " + std::to_string(members.size()) + " members, expected " +
                    std::to_string(std::max(1, o.members)));
      frozen = std::move(members[size_t(k)]);
      if (frozen->config().useScene != cfg.useScene)
        throw Error("train " + name + ": RouteNet member " + std::to_string(k + 1) + " of " + rpath + (cfg.useScene ? " has no" : " has") +
                    " scene input, unlike this PoseNet (a mixed ensemble is packed from separately trained pairs: train all, train pack)");
    }
    poses = makeReplicas<PoseNet>(cfg, o.threads, netSeed);
    L.replicas = storesOf(poses);
    // captured by value below: this lambda ends with the block, the loop runs after it
    auto routeOf = [&frozen](const SegmentBatch& b) { nn::Tape t; return frozen->forward(t, b).value(); };
    L.step = [&, routeOf](int r, const std::vector<int>& idx, nn::Rng& rng, double) {
      SegmentBatch b;
      makeSegmentBatch(d, idx, body, bo, &rng, b);
      const nn::Tensor route = routeOf(b);  // frozen: its own tape, no gradient reaches it
      nn::Tape& t = *tapes[size_t(r)];
      t.clear();
      nn::Var loss = poseLoss(t, *poses[size_t(r)], b, route, jtOf(r));
      t.backward(loss);
      return double(loss.value().item());
    };
    L.validate = [&, routeOf](const std::vector<int>& idx) {
      return valSegments(idx, [&](const SegmentBatch& b) { nn::Tape t; return double(poseLoss(t, *poses[0], b, routeOf(b), jtOf(0)).value().item()); });
    };
  } else {
    bases = makeReplicas<BaseNet>(cfg, o.threads, netSeed);
    L.replicas = storesOf(bases);
    L.step = [&](int r, const std::vector<int>& idx, nn::Rng& rng, double) {
      SegmentBatch b;
      makeSegmentBatch(d, idx, body, bo, &rng, b);
      nn::Tape& t = *tapes[size_t(r)];
      t.clear();
      nn::Var loss = baseLoss(t, *bases[size_t(r)], b);
      t.backward(loss);
      return double(loss.value().item());
    };
    L.validate = [&](const std::vector<int>& idx) {
      return valSegments(idx, [&](const SegmentBatch& b) { nn::Tape t; return double(baseLoss(t, *bases[0], b).value().item()); });
    };
  }
  std::fprintf(stderr, "train %s: %zu training / %zu validation segments, %d epochs, batch %d, %d thread(s), %lld parameters%s\n",
               name.c_str(), L.train.size(), L.val.size(), L.epochs, L.batch, o.threads, (long long)L.replicas[0]->numel(),
               useJoints ? (", joint loss x" + std::to_string(o.jointLoss)).c_str() : "");
  nlohmann::json res = runLoop(L, o.out, o.resume);
  const std::string outPath = isMember ? o.out + "/checkpoints/" + runName + ".final.safetensors" : o.out + "/" + name + ".safetensors";
  // the committed form (Q8: int8 weight rows, nn/safetensors.h); an ensemble member in float32
  // until packNetMembers quantizes the pack once
  saveNet(*L.replicas[0], cfg, kind == "base" ? "base" : kind, outPath, isMember ? nn::Dtype::F32 : nn::Dtype::Q8, trainMeta(o, res));
  res["out"] = outPath;
  return res;
}

// An ensemble (design: models/README.md): members k = 0..K-1 trained one after another with seeds
// S + k, then packed into one file (networks.h). RouteNet's K is --members (default 4 for ours and its no-scene ablation, 1
// for paper and the t-only ablation); PoseNet has as many members as its frozen RouteNet file, member k
// trained on RouteNet member k.
nlohmann::json trainSegmentMembers(const std::string& kind, const Common& o, const TrainingData& d, const BodyModel& body) {
  const NetConfig cfg = configOf(o);
  int K = 1;
  if (kind == "pose") {
    NetConfig rc = cfg;
    rc.routeTOnly = false;
    const std::string rpath = o.out + "/" + netName("route", rc) + ".safetensors";
    if (!fs::exists(rpath)) throw Error("train " + netName(kind, cfg) + ": needs the frozen RouteNet " + rpath + " (train route first)");
    K = netMemberCount(readNetFile(rpath), rpath);
  } else if (kind == "route") {
    K = o.members > 0 ? o.members : (cfg.variant == NetVariant::Ours && !cfg.routeTOnly ? 4 : 1);
  } else if (o.members > 1) {
    throw Error("--members: applies to train route (PoseNet follows its RouteNet; BaseNet is one network)");
  }
  if (K == 1) {
    Common one = o;
    one.members = 1, one.member = -1;
    return trainSegmentNet(kind, one, d, body);
  }
  nlohmann::json runs = nlohmann::json::array();
  std::vector<std::string> paths;
  const std::string name = netName(kind, cfg);
  for (int k = 0; k < K; ++k) {
    Common m = o;
    m.members = K, m.member = k, m.seed = o.seed + k;
    std::fprintf(stderr, "train %s: member %d of %d (seed %d)\n", name.c_str(), k + 1, K, m.seed);
    nlohmann::json r = trainSegmentNet(kind, m, d, body);
    paths.push_back(r["out"].get<std::string>());
    runs.push_back(r);
  }
  const std::string out = o.out + "/" + name + ".safetensors";
  packNetMembers(paths, out);
  double seconds = 0;
  for (auto& r : runs) seconds += r["seconds_this_run"].get<double>();
  return {{"name", name}, {"members", runs}, {"out", out}, {"seconds_this_run", seconds}};
}

nlohmann::json trainCvae(const Common& o, const TrainingData& d, const BodyModel& body, const std::string& priorPath) {
  const NetConfig cfg = configOf(o);
  auto tapes = makeTapes(o.threads);
  BatchOptions bo;
  bo.points = cfg.points;
  bo.world = cfg.variant == NetVariant::Paper;
  const std::string name = netName("cvae", cfg);
  Loop L;
  L.name = name;
  L.title = "train " + name;
  L.train = limited(d.subgoalIndices(Split::Train), o.limit);
  // Seated (and floor, lying) sub-goals are ~6 % of the samples; repeat them so every batch sees
  // some and the scene condition is worth learning (without it the CVAE never sat at a seat).
  {
    const std::vector<int> base = L.train;
    for (int i : base)
      if (d.subgoals[size_t(i)].state != BodyState::Standing)
        for (int r = 1; r < 8; ++r) L.train.push_back(i);
  }
  L.val = limited(d.subgoalIndices(Split::Validation), o.limit);
  L.epochs = o.epochs > 0 ? o.epochs : 15;
  L.batch = o.batch > 0 ? o.batch : 16;
  L.lr = o.lr > 0 ? o.lr : 5e-4f;
  L.seed = o.seed;
  L.keepBest = o.keepBest;
  if (L.train.empty()) throw Error("train " + name + ": the dataset has no training sub-goals");
  auto nets = makeReplicas<SubgoalCVAE>(cfg, o.threads, mixSeed(std::uint64_t(o.seed), 14));
  L.replicas = storesOf(nets);
  // Each replica owns a pose prior and a body context: backward writes their scratch.
  std::vector<std::unique_ptr<PosePrior>> priors;
  std::vector<std::shared_ptr<BodyOpContext>> ctx;
  const std::vector<int> subset = cvaeVertexSubset(body, 8);
  for (size_t r = 0; r < nets.size(); ++r) {
    priors.push_back(std::make_unique<PosePrior>(1));
    priors.back()->load(priorPath);
    ctx.push_back(std::make_shared<BodyOpContext>(body, BodyOpConfig{subset, false}));
  }
  auto weightsAt = [&](double epoch) {
    CvaeLossWeights w;
    w.kl = 0.1f * float(std::min(1.0, epoch / 7.5));  // annealed over 7.5 epochs
    return w;
  };
  L.step = [&](int r, const std::vector<int>& idx, nn::Rng& rng, double epoch) {
    SubgoalBatch b;
    makeSubgoalBatch(d, idx, body, bo, &rng, b);
    nn::Tape& t = *tapes[size_t(r)];
    t.clear();
    CvaeLossParts p = cvaeLoss(t, *nets[size_t(r)], b, *priors[size_t(r)], ctx[size_t(r)], weightsAt(epoch), rng);
    t.backward(p.total);
    return double(p.total.value().item());
  };
  L.validate = [&](const std::vector<int>& idx) {
    double s = 0;
    int n = 0;
    SubgoalBatch b;
    nn::Rng rng(7);
    for (size_t i = 0; i < idx.size(); i += 32) {
      std::vector<int> part(idx.begin() + i, idx.begin() + std::min(idx.size(), i + 32));
      makeSubgoalBatch(d, part, body, bo, nullptr, b);
      nn::Tape t;
      CvaeLossParts p = cvaeLoss(t, *nets[0], b, *priors[0], ctx[0], weightsAt(1e9), rng);
      s += p.total.value().item() * b.size(), n += b.size();
    }
    return n ? s / n : std::nan("");
  };
  std::fprintf(stderr, "train %s: %zu training / %zu validation sub-goals, %d epochs, batch %d, %d thread(s), %lld parameters\n",
               name.c_str(), L.train.size(), L.val.size(), L.epochs, L.batch, o.threads, (long long)L.replicas[0]->numel());
  nlohmann::json res = runLoop(L, o.out, o.resume);
  saveNet(*L.replicas[0], cfg, "cvae", o.out + "/" + name + ".safetensors", nn::Dtype::Q8, trainMeta(o, res));
  res["out"] = o.out + "/" + name + ".safetensors";
  return res;
}

std::string modelsDir() {
  const char* e = std::getenv("LONGMOTION_MODELS");
  return e && *e ? e : "models";
}

}  // namespace

int trainNets(const std::string& kind, const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion train %s [--model paper|ours] [--data FILE] [--epochs N] [--batch B] [--lr LR]\n"
        "              [--threads T] [--seed S] [--out DIR] [--no-scene] [--route-t-only] [--resume] [--keep-best]\n"
        "              [--limit N] [--joint-loss W] [--prior FILE] [--average-last N] [--members K] [--no-probes]\n"
        "  Trains %s on the dataset FILE (default out/dataset.safetensors; `train all` builds it first\n"
        "  when missing, from $LONGMOTION_DATA or ../shared/data). Writes DIR/<kind>_<model>[_noscene].safetensors\n"
        "  (float16, default DIR = models), per-epoch checkpoints in DIR/checkpoints (--resume continues\n"
        "  from them), DIR/logs/<name>.csv and .svg. `all` trains, for each model, route, pose (on the\n"
        "  frozen route), cvae and base, the no-scene and t-only ablations of ours, and evaluates on the\n"
        "  test subjects (DIR/logs/recon_test.md, .json). --limit N uses only N samples per split.\n"
        "  --keep-best keeps the epoch with the lowest validation loss (the validation subject only walks,\n"
        "  so by default the last epoch is kept). --joint-loss W (ours route / pose; default 3, 0 = L1 only) adds W x\n"
        "  the mean distance (m) of the 22 body joints to the target's, the body posed in the graph with\n"
        "  the pose prior --prior (default models/pose_prior.safetensors). --average-last N (route, pose,\n"
        "  base; default 8 for ours, 0 for paper) keeps the mean of the weights at the ends of the last N\n"
        "  epochs (stochastic weight averaging; a --resume inside those epochs averages only the rest).\n"
        "  --members K (route; default 4 for ours and ours --no-scene, 1 for paper and t only): an ensemble of K\n"
        "  RouteNets trained with seeds S..S+K-1, packed into one file; `train pose` then trains as many\n"
        "  PoseNets, member k on RouteNet member k; synthesis averages the K pairs' predictions.\n"
        "  --no-probes (ours route / pose with scene): without the per-frame scene probes (the scene's SDF\n"
        "  at 48 points around each interpolated frame, training_data.h), the crop's PointNet feature only.\n",
        kind.c_str(), kind == "all" ? "every learned stage" : kind.c_str());
    return 0;
  }
  Args a(argv, {"no-scene", "route-t-only", "resume", "keep-best", "no-probes"},
         {"model", "data", "epochs", "batch", "lr", "threads", "seed", "out", "limit", "prior", "joint-loss", "average-last", "members"}, "train " + kind);
  Common o;
  o.data = a.get("data", "out/dataset.safetensors");
  o.out = a.get("out", modelsDir());
  o.variant = parseNetVariant(a.get("model", "ours"), "--model");
  o.noScene = a.has("no-scene");
  o.routeTOnly = a.has("route-t-only");
  o.probes = !a.has("no-probes");
  o.resume = a.has("resume");
  o.keepBest = a.has("keep-best");
  o.epochs = a.integer("epochs", 0, 0, 100000);
  o.batch = a.integer("batch", 0, 0, 4096);
  o.lr = float(a.number("lr", 0, 0, 1));
  o.threads = a.integer("threads", 2, 1, 64);
  o.seed = a.integer("seed", 1, 0, 1 << 30);
  o.limit = a.integer("limit", 0, 0, 1 << 30);
  o.averageLast = a.integer("average-last", -1, 0, 100000);
  o.members = a.integer("members", 0, 1, 64);
  const std::string prior = a.get("prior", modelsDir() + "/pose_prior.safetensors");
  o.prior = prior;
  o.jointLoss = float(a.number("joint-loss", 3.0, 0.0, 1000.0));  // 3: as the committed weights (models/README.md)
  if (o.routeTOnly && kind != "route" && kind != "all") throw Error("--route-t-only: applies to train route only");
  const auto t0 = std::chrono::steady_clock::now();
  if (!fs::exists(o.data)) {
    if (kind != "all") throw Error(o.data + ": no such dataset (build one with `longmotion dataset build --out " + o.data + "`)");
    std::fprintf(stderr, "train all: building the dataset %s first\n", o.data.c_str());
    DatasetOptions dopt;
    dopt.dataDir = defaultDataPath();
    dopt.posePriorPath = prior;
    dopt.segmentStride = 5;  // as the committed weights (models/README.md)
    DatasetResult r = buildDataset(dopt, [](int done, int total, const std::string& clip) {
      std::fprintf(stderr, "\rdataset  %d/%d clips  %-40s", done, total, clip.c_str());
    });
    std::fprintf(stderr, "\n");
    writeFileAtomic(o.data, r.bytes);
    writeFileAtomic(o.data + ".stats.json", r.statsJson);
  }
  const TrainingData d = loadTrainingData(o.data);
  const BodyModel body = buildMannequin();
  fs::create_directories(o.out);
  nlohmann::json results = nlohmann::json::array();
  if (kind == "all") {
    // the committed defaults first, then the comparisons (paper, ablations, BaseNet)
    Common ours = o, paper = o, noScene = o, tOnly = o;
    ours.variant = NetVariant::Ours;
    paper.variant = NetVariant::Paper;
    noScene.variant = NetVariant::Ours;
    noScene.noScene = true;
    tOnly.variant = NetVariant::Ours;
    tOnly.routeTOnly = true;
    paper.members = tOnly.members = 1;  // the comparisons are single networks; no scene is 4 like ours (like with like)
    results.push_back(trainSegmentMembers("route", ours, d, body));
    results.push_back(trainSegmentMembers("pose", ours, d, body));
    results.push_back(trainCvae(ours, d, body, prior));
    results.push_back(trainSegmentNet("route", paper, d, body));
    results.push_back(trainSegmentNet("pose", paper, d, body));
    results.push_back(trainSegmentMembers("route", noScene, d, body));
    results.push_back(trainSegmentMembers("pose", noScene, d, body));
    // the committed ours: the members with scene input and those without in one ensemble (each
    // group is better where the other is worse — sit / stand vs locomotion and jumps;
    // models/README.md). Packing flattens ensembles and re-packing Q8 is lossless (test_networks).
    for (const std::string k : {"route", "pose"}) {
      const std::string outPath = o.out + "/" + k + "_ours.safetensors";
      const int K = packNetMembers({outPath, o.out + "/" + k + "_ours_noscene.safetensors"}, outPath);
      std::fprintf(stderr, "train all: %s_ours.safetensors = %d members (with and without scene input)\n", k.c_str(), K);
    }
    results.push_back(trainSegmentNet("base", ours, d, body));
    results.push_back(trainSegmentNet("base", paper, d, body));
    results.push_back(trainCvae(paper, d, body, prior));
    results.push_back(trainSegmentNet("route", tOnly, d, body));
  } else if (kind == "cvae") {
    results.push_back(trainCvae(o, d, body, prior));
  } else {
    results.push_back(trainSegmentMembers(kind, o, d, body));
  }
  nlohmann::json j;
  j["trained"] = results;
  j["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (kind == "all") {
    // OUT becomes a complete models folder (eval recon and synthesize --models read the prior there)
    const std::string outPrior = o.out + "/pose_prior.safetensors";
    if (!fs::exists(outPrior)) fs::copy_file(prior, outPrior);
    std::fprintf(stderr, "train all: evaluating on the test subjects\n");
    std::vector<std::string> ev = {"--data", o.data, "--models", o.out, "--out", o.out + "/logs"};
    if (o.limit > 0) ev.insert(ev.end(), {"--limit", std::to_string(o.limit)});
    evalRecon(ev);
    j["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  std::printf("%s\n", j.dump().c_str());
  return 0;
}

int trainPack(const std::vector<std::string>& argv) {
  if (argv.empty() || argv[0] == "--help" || argv[0] == "-h") {
    std::printf(
        "usage: longmotion train pack --out FILE [--store q8|f16|f32] MEMBER.safetensors...\n"
        "  Packs network files of one kind (each trained alone, e.g. with --seed S, S+1, ..., or ensembles:\n"
        "  all their members, in order) into one ensemble file whose members synthesis averages (what\n"
        "  `train route --members K` writes). Members may differ in config (e.g. with and without scene\n"
        "  input, as the committed ours), not in variant or crop points. PoseNet member k must have been\n"
        "  trained on RouteNet member k: pack both files from the same list. Default store q8.\n");
    return argv.empty() ? 2 : 0;
  }
  std::vector<std::string> members, rest;
  for (size_t i = 0; i < argv.size(); ++i) {
    if ((argv[i] == "--out" || argv[i] == "--store") && i + 1 < argv.size()) rest.push_back(argv[i]), rest.push_back(argv[++i]);
    else if (argv[i].rfind("--", 0) == 0) rest.push_back(argv[i]);
    else members.push_back(argv[i]);
  }
  Args a(rest, {}, {"out", "store"}, "train pack");
  if (!a.has("out")) throw Error("train pack: --out FILE is required");
  if (members.empty()) throw Error("train pack: no member files given");
  const std::string st = a.get("store", "q8");
  if (st != "q8" && st != "f16" && st != "f32") throw Error("--store: expected q8, f16 or f32, got '" + st + "'");
  const int K = packNetMembers(members, a.get("out"), st == "q8" ? nn::Dtype::Q8 : st == "f16" ? nn::Dtype::F16 : nn::Dtype::F32);
  std::printf("%s: %d members\n", a.get("out").c_str(), K);
  return 0;
}

}  // namespace lm::cli
