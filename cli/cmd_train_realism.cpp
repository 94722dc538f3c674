// `longmotion train realism-encoder`: trains the realism encoder (realism_encoder.h) as the
// encoder of a window autoencoder with a realism head (captured vs corrupted windows) on the
// captured training subjects and their mirror images, data-parallel over --threads replicas, with
// a progress line, a CSV log and an SVG plot.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/mannequin.h"
#include "longmotion/nn/ops.h"
#include "longmotion/nn/optim.h"
#include "longmotion/realism_encoder.h"
#include "longmotion/training.h"
#include "plot.h"

namespace lm::cli {

namespace {

std::vector<RealismWindow> windowsOf(const std::vector<CapturedJoints>& clips, int stride) {
  std::vector<RealismWindow> all;
  for (const auto& c : clips) {
    auto w = realismWindows(c.joints, kRealismFps, 0.0f, stride);
    all.insert(all.end(), w.begin(), w.end());
  }
  return all;
}

// Mean reconstruction MSE (normalized units) of a window set, batches of 256; with acc, the
// realism head's accuracy on the windows and one corrupted copy of each (fixed seed).
double reconLoss(const RealismEncoder& enc, const std::vector<RealismWindow>& w, double* acc) {
  if (w.empty()) return std::nan("");
  std::vector<int> idx(w.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = int(i);
  nn::Tape t;
  double s = 0;
  int right = 0;
  for (size_t b0 = 0; b0 < w.size(); b0 += 256) {
    const int n = int(std::min<size_t>(256, w.size() - b0));
    t.clear();
    nn::Var x = t.constant(enc.batchInput(w, idx.data() + b0, n));
    nn::Var z = enc.encode(t, x);
    s += nn::mseLoss(enc.decode(t, z), x).value().item() * n;
    if (acc) {
      const nn::Var logit = enc.realismLogit(t, z);
      for (int i = 0; i < n; ++i) right += logit.value().ptr()[i] > 0;
    }
  }
  if (acc) {
    std::vector<RealismWindow> bad = w;
    nn::Rng rng(12345);
    for (size_t i = 0; i < bad.size(); ++i) corruptRealismWindow(bad[i], RealismCorruption(int(i % kRealismCorruptions)), rng);
    const Eigen::MatrixXd z = enc.encode(bad);
    for (Eigen::Index i = 0; i < z.rows(); ++i) {
      t.clear();
      nn::Tensor zi(nn::Shape{1, kRealismFeatureDim});
      for (int c = 0; c < kRealismFeatureDim; ++c) zi.ptr()[c] = float(z(i, c));
      right += enc.realismLogit(t, t.constant(zi)).value().item() <= 0;
    }
    *acc = right / (2.0 * double(w.size()));
  }
  return s / double(w.size());
}

}  // namespace

int trainRealismEncoder(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion train realism-encoder [--data DIR] [--epochs N] [--batch B] [--lr LR] [--stride S] [--realism W]\n"
        "                                        [--threads T] [--seed S] [--limit N] [--out FILE] [--log DIR]\n"
        "  Trains the realism encoder (2-s canonical windows of the 22 body joints -> 64-d feature; the\n"
        "  FID of `longmotion eval fid`) as the encoder of an autoencoder on the training subjects of\n"
        "  DIR/mocap/cmu (default $LONGMOTION_DATA or ../shared/data) and their mirror images, windows\n"
        "  every S frames (default 5); validation on the validation subject. Writes FILE (default\n"
        "  models/realism_encoder.safetensors, Q8) every 5 epochs and at the end, and LOG/realism_encoder.csv\n"
        "  + .svg (default models/logs). --limit N: only the first N clips of each split (tests).\n"
        "  --realism W: weight of the realism head's cross-entropy (default 3; 0 = a plain autoencoder):\n"
        "  every other window of a batch is corrupted (foot drift half of the time, else jitter or\n"
        "  float / sink) and a linear head on the feature tells captured from corrupted.\n");
    return 0;
  }
  Args a(argv, {}, {"data", "epochs", "batch", "lr", "stride", "threads", "seed", "limit", "out", "log", "realism"},
         "train realism-encoder");
  const std::string data = a.get("data", defaultDataPath());
  const int epochs = a.integer("epochs", 30, 1, 100000);
  const int batch = a.integer("batch", 64, 2, 65536);
  const float lr = float(a.number("lr", 1e-3, 1e-7, 1.0));
  const int stride = a.integer("stride", kRealismDefaultStride, 1, 600);
  const int threads = a.integer("threads", 2, 1, 64);
  const int seed = a.integer("seed", 1, 0, 1 << 30);
  const int limit = a.integer("limit", 0, 0, 100000);
  const float wReal = float(a.number("realism", 3.0, 0.0, 100.0));
  const char* me = std::getenv("LONGMOTION_MODELS");
  const std::string out = a.get("out", std::string(me && *me ? me : "models") + "/realism_encoder.safetensors");
  const std::string logDir = a.get("log", "models/logs");

  const auto t0 = std::chrono::steady_clock::now();
  auto since = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  const BodyModel body = buildMannequin();
  std::fprintf(stderr, "train realism-encoder: retargeting the training and validation clips of %s ...\n", data.c_str());
  const auto trainClips = capturedJoints(data, Split::Train, body, true, limit);
  const auto valClips = capturedJoints(data, Split::Validation, body, false, limit);
  const std::vector<RealismWindow> train = windowsOf(trainClips, stride);
  const std::vector<RealismWindow> val = windowsOf(valClips, stride);
  if (train.size() < size_t(batch)) throw Error("train realism-encoder: fewer training windows than one batch");

  std::vector<std::unique_ptr<RealismEncoder>> reps;
  std::vector<nn::ParamStore*> stores;
  for (int r = 0; r < threads; ++r) {
    reps.push_back(std::make_unique<RealismEncoder>(uint64_t(seed)));
    stores.push_back(&reps.back()->params());
  }
  RealismEncoder& enc = *reps[0];
  enc.setNormalization(train);
  std::fprintf(stderr, "train realism-encoder: %zu training windows (%zu clips with mirror images), %zu validation windows, "
               "%lld parameters, %d epochs, batch %d, %d thread(s) (data %.1f s)\n",
               train.size(), trainClips.size(), val.size(), (long long)enc.params().numel(), epochs, batch, threads, since());

  nn::Adam adam(enc.params(), nn::AdamOptions{lr});
  const int steps = int(train.size() / size_t(batch));
  adam.schedule = nn::cosineDecay(epochs * steps, lr * 0.05f);
  nn::Rng rng{uint64_t(seed) * 7919u + 1};
  std::vector<int> order(train.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
  std::vector<std::unique_ptr<nn::Tape>> tapes;
  for (int r = 0; r < threads; ++r) tapes.push_back(std::make_unique<nn::Tape>());

  std::vector<RealismWindow> bw(static_cast<size_t>(batch));
  std::vector<float> label(size_t(batch), 1.0f);
  std::vector<int> ident(static_cast<size_t>(batch));
  for (int i = 0; i < batch; ++i) ident[size_t(i)] = i;
  std::string csv = "epoch,train_loss,train_mse,train_bce,val_mse,val_acc,seconds\n";
  Series sTrain, sVal;
  sTrain.name = "train MSE";
  sVal.name = "validation MSE";
  Series sBce;
  sBce.name = "train BCE (realism head)";
  const double tTrain = since();
  double trainMse = 0, valMse = 0;
  for (int ep = 1; ep <= epochs; ++ep) {
    for (size_t i = order.size() - 1; i > 0; --i) std::swap(order[i], order[size_t(rng.next() % (i + 1))]);
    double sum = 0, sumRec = 0, sumBce = 0;
    for (int s = 0; s < steps; ++s) {
      // the batch: every other window (after shuffling) corrupted when the realism head trains
      for (int i = 0; i < batch; ++i) {
        bw[size_t(i)] = train[size_t(order[size_t(s) * size_t(batch) + size_t(i)])];
        label[size_t(i)] = 1.0f;
        if (wReal > 0 && i % 2 == 1) {
          // foot drift (the subtle one: it needs the feet's contact) half of the time
          const int k = int(rng.next() % 4);
          corruptRealismWindow(bw[size_t(i)], k < 2 ? RealismCorruption::FootDrift : RealismCorruption(k - 1), rng);
          label[size_t(i)] = 0.0f;
        }
      }
      std::vector<double> recPart(size_t(threads), 0.0), bcePart(size_t(threads), 0.0);
      sum += parallelStep(stores, batch, [&](int r, int first, int count) {
        nn::Tape& t = *tapes[size_t(r)];
        const RealismEncoder& e = *reps[size_t(r)];
        t.clear();
        nn::Var x = t.constant(e.batchInput(bw, ident.data() + first, count));
        nn::Var z = e.encode(t, x);
        nn::Var rec = nn::mseLoss(e.decode(t, z), x);
        nn::Var loss = rec;
        if (wReal > 0) {
          nn::Var y = t.constant(nn::Tensor::from(nn::Shape{count, 1}, std::vector<float>(label.begin() + first, label.begin() + first + count)));
          nn::Var p = nn::sigmoid(e.realismLogit(t, z));
          nn::Var ll = nn::add(nn::mul(y, nn::log(nn::addScalar(p, 1e-6f))),
                               nn::mul(nn::addScalar(nn::scale(y, -1.0f), 1.0f), nn::log(nn::addScalar(nn::scale(p, -1.0f), 1.0f + 1e-6f))));
          nn::Var bce = nn::scale(nn::mean(ll), -1.0f);
          bcePart[size_t(r)] = bce.value().item() * count / double(batch);
          loss = nn::add(rec, nn::scale(bce, wReal));
        }
        recPart[size_t(r)] = rec.value().item() * count / double(batch);
        t.backward(loss);
        return double(loss.value().item());
      });
      for (int r = 0; r < threads; ++r) sumRec += recPart[size_t(r)], sumBce += bcePart[size_t(r)];
      nn::clipGradNorm(adam.params(), 5.0f);
      adam.step();
    }
    trainMse = sumRec / steps;
    const double trainBce = sumBce / steps;
    double valAcc = 0;
    valMse = reconLoss(enc, val, wReal > 0 ? &valAcc : nullptr);
    if (!std::isfinite(sum)) throw Error("train realism-encoder: loss became non-finite at epoch " + std::to_string(ep));
    const double el = since() - tTrain;
    std::fprintf(stderr, "\repoch %d/%d  train MSE %.4f  BCE %.4f  val MSE %.4f  acc %.3f  (%.1f s, %.0f windows/s)   ", ep, epochs,
                 trainMse, trainBce, valMse, valAcc, el, double(ep) * steps * batch / el);
    char line[200];
    std::snprintf(line, sizeof line, "%d,%.6f,%.6f,%.6f,%.6f,%.4f,%.1f\n", ep, sum / steps, trainMse, trainBce, valMse, valAcc, el);
    csv += line;
    sTrain.x.push_back(ep), sTrain.y.push_back(trainMse);
    if (std::isfinite(valMse)) sVal.x.push_back(ep), sVal.y.push_back(valMse);
    if (wReal > 0) sBce.x.push_back(ep), sBce.y.push_back(trainBce);
    if (ep % 5 == 0 || ep == epochs) {
      std::map<std::string, std::string> meta = {{"epochs", std::to_string(ep)},
                                                 {"train_windows", std::to_string(train.size())},
                                                 {"stride", std::to_string(stride)},
                                                 {"train_mse", std::to_string(trainMse)},
                                                 {"val_mse", std::to_string(valMse)},
                                                 {"realism_weight", std::to_string(wReal)},
                                                 {"val_realism_accuracy", std::to_string(valAcc)}};
      enc.save(out, nn::Dtype::Q8, meta);
      writeFileAtomic(logDir + "/realism_encoder.csv", csv);
      writeFileAtomic(logDir + "/realism_encoder.svg", svgLinePlot("Realism encoder (autoencoder) training", "epoch", wReal > 0 ? std::vector<Series>{sTrain, sVal, sBce} : std::vector<Series>{sTrain, sVal}, true));
    }
  }
  std::fprintf(stderr, "\n");
  nlohmann::json j;
  j["out"] = out;
  j["epochs"] = epochs;
  j["train_windows"] = train.size();
  j["val_windows"] = val.size();
  j["final_train_mse"] = trainMse;
  j["final_val_mse"] = valMse;
  j["realism_weight"] = wReal;
  j["train_seconds"] = since() - tTrain;
  j["total_seconds"] = since();
  j["log"] = logDir + "/realism_encoder.csv";
  std::printf("%s\n", j.dump().c_str());
  return 0;
}

}  // namespace lm::cli
