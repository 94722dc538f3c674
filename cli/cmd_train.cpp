// `longmotion train pose-prior`: trains the PosePrior VAE on every training-subject frame of the
// retargeted CMU corpus (plus mirror images), with a progress line, a CSV log, an SVG plot of
// the curves and periodic checkpoints.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/mannequin.h"
#include "longmotion/mocap_corpus.h"
#include "longmotion/nn/ops.h"
#include "longmotion/nn/optim.h"
#include "longmotion/pose_prior.h"
#include "longmotion/retarget.h"
#include "longmotion/rotations.h"
#include "plot.h"

namespace lm::cli {

namespace {

using PoseVec = Eigen::Matrix<float, kPoseDim, 1>;

struct PoseSet {
  std::vector<PoseVec> poses;
  int clips = 0;
  double seconds = 0;
};

// Retargets every clip of the split (and its mirror image) and collects the 126-d body poses.
PoseSet collectPoses(const std::vector<MocapClipInfo>& clips, Split split, const BodyModel& body, bool mirror) {
  PoseSet s;
  for (const auto& c : clips) {
    if (c.split != split) continue;
    const Motion m = retargetBvh(loadBvh(c.path), body, RetargetOptions{}, nullptr, c.path);
    for (int pass = 0; pass < (mirror ? 2 : 1); ++pass) {
      const Motion mm = pass == 0 ? m : mirrorMotion(m);
      for (const auto& f : mm.frames) s.poses.push_back(f.pose);
    }
    s.clips++;
    s.seconds += m.seconds();
  }
  return s;
}

std::string modelsDefault() {
  const char* e = std::getenv("LONGMOTION_MODELS");
  return e && *e ? e : "models";
}

}  // namespace

int trainPosePrior(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion train pose-prior [--data DIR] [--epochs N] [--batch B] [--lr LR] [--kl W]\n"
        "                                   [--augment-deg D] [--seed S] [--out FILE] [--log DIR]\n"
        "  Trains the 32-d pose VAE (126 6D -> 512 -> 512 -> 32 -> 512 -> 512 -> 126) on the training\n"
        "  subjects of DIR/mocap/cmu (default $LONGMOTION_DATA or ../shared/data) and their mirror\n"
        "  images. Writes FILE (default models/pose_prior.safetensors, float16) with checkpoints every\n"
        "  10 epochs, and LOG/pose_prior.csv + pose_prior.svg (default out/train).\n"
        "  --augment-deg D: every epoch each joint rotation of each training pose is turned by a fresh\n"
        "  random rotation (axis-angle components ~ N(0, D deg), default 0 = off, as the committed weights)\n"
        "  — input and target alike — so the prior also covers poses near the training poses\n"
        "  --encoder-from FILE: start from the prior FILE and train only its encoder (decoder frozen;\n"
        "  loss adds the error of decode(mu)), so the latent space the rest of the system uses stays.\n"
        "  (models/README.md: 4 deg, KL 3e-3 gives 5.2 deg on the test subjects instead of 6.2).\n");
    return 0;
  }
  Args a(argv, {}, {"data", "epochs", "batch", "lr", "kl", "augment-deg", "seed", "out", "log", "encoder-from"}, "train pose-prior");
  const std::string data = a.get("data", defaultDataPath());
  const int epochs = a.integer("epochs", 150, 1, 100000);
  const int batch = a.integer("batch", 256, 1, 65536);
  const float lr = float(a.number("lr", 1e-3, 1e-7, 1.0));
  const float klWeight = float(a.number("kl", 1e-3, 0.0, 10.0));
  const float augmentRad = float(a.number("augment-deg", 0.0, 0.0, 45.0) * M_PI / 180.0);
  const int seed = a.integer("seed", 1, 0, 1 << 30);
  const std::string out = a.get("out", modelsDefault() + "/pose_prior.safetensors");
  const std::string logDir = a.get("log", "out/train");
  const std::string encoderFrom = a.get("encoder-from", "");

  const BodyModel body = buildMannequin();
  const auto clips = listMocap(data);
  std::fprintf(stderr, "train pose-prior: retargeting %zu clips from %s ...\n", clips.size(), data.c_str());
  const PoseSet train = collectPoses(clips, Split::Train, body, true);
  const PoseSet val = collectPoses(clips, Split::Validation, body, false);
  if (train.poses.size() < size_t(batch)) throw Error("train pose-prior: fewer training poses than one batch");
  std::fprintf(stderr, "train pose-prior: %zu training poses (%d clips, %.1f s, mirrored), %zu validation poses\n",
               train.poses.size(), train.clips, train.seconds, val.poses.size());

  PosePrior prior(uint64_t(seed) + 1);
  // --encoder-from: the decoder (what every consumer of the latent uses: sampling, the networks'
  // outputs, the optimizer) stays as it is; only the encoder learns to find better latents for it
  std::vector<nn::Parameter*> trained = prior.params().all();
  if (!encoderFrom.empty()) {
    prior.load(encoderFrom);
    trained.clear();
    for (nn::Parameter* q : prior.params().all())
      if (q->name.find(".dec") == std::string::npos) trained.push_back(q);
      else q->trainable = false;
    if (trained.empty() || trained.size() == prior.params().all().size())
      throw Error("train pose-prior: --encoder-from: cannot tell the encoder's parameters from the decoder's");
    std::fprintf(stderr, "train pose-prior: fine-tuning the encoder of %s (%zu tensors), decoder frozen\n", encoderFrom.c_str(),
                 trained.size());
  }
  nn::Adam adam(trained, nn::AdamOptions{lr});
  const int steps = int((train.poses.size() + batch - 1) / batch);
  adam.schedule = nn::cosineDecay(epochs * steps, lr * 0.02f);
  nn::Rng rng{uint64_t(seed)};
  std::vector<int> order(train.poses.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);

  std::filesystem::create_directories(logDir);
  const std::string csvPath = logDir + "/pose_prior.csv";
  std::string csv = "epoch,train_loss,train_rec,train_kl,val_deg\n";
  Series sLoss, sRec, sVal;
  sLoss.name = "train loss";
  sRec.name = "train rec";
  sVal.name = "val error (deg)";
  nn::Tape tape;
  nn::Tensor x, target;
  const auto t0 = std::chrono::steady_clock::now();
  for (int ep = 1; ep <= epochs; ++ep) {
    for (size_t i = order.size() - 1; i > 0; --i) std::swap(order[i], order[size_t(rng.next() % (i + 1))]);
    // KL weight ramps up over the first 10 % of the epochs so the decoder learns poses first
    const float wkl = encoderFrom.empty() ? klWeight * std::min(1.0f, float(ep) / std::max(1.0f, 0.1f * epochs)) : klWeight;
    double sumLoss = 0, sumRec = 0, sumKl = 0;
    int nb = 0;
    for (size_t b0 = 0; b0 + batch <= order.size(); b0 += batch) {
      x.resize(nn::Shape{batch, kPoseDim});
      for (int i = 0; i < batch; ++i) std::copy_n(train.poses[order[b0 + i]].data(), kPoseDim, x.ptr() + i * kPoseDim);
      // Augmentation (the held-out subjects show poses no training subject holds, e.g. 14_06's
      // stretches; 12k training poses fit in a thin manifold): R <- R Exp(w), w ~ N(0, sigma^2 I)
      if (augmentRad > 0)
        for (int i = 0; i < batch * kBodyJoints; ++i) {
          float* q = x.ptr() + 6 * i;
          const Eigen::Vector3f w(augmentRad * rng.normal(), augmentRad * rng.normal(), augmentRad * rng.normal());
          const float ang = w.norm();
          if (ang < 1e-8f) continue;
          const Mat3 R = rot6dToMatrix(q) * Eigen::AngleAxisf(ang, w / ang).toRotationMatrix();
          matrixToRot6d(R, q);
        }
      tape.clear();
      nn::Var vx = tape.constant(x);
      nn::Var mu, logvar;
      prior.encode(tape, vx, mu, logvar);
      nn::Var z = nn::reparameterize(mu, logvar, rng);
      nn::Var y = prior.decode(tape, z);
      nn::Var Rp = nn::rot6dToMatrix(nn::reshape(y, nn::Shape{batch, kBodyJoints, 6}));
      nn::Var Rt = nn::rot6dToMatrix(nn::reshape(vx, nn::Shape{batch, kBodyJoints, 6}));
      // squared Frobenius distance of the 21 rotation matrices, summed per pose
      nn::Var rec = nn::scale(nn::mseLoss(Rp, Rt), float(9 * kBodyJoints));
      nn::Var kl = nn::mean(nn::klDiagGaussian(mu, logvar));
      nn::Var loss = rec + nn::scale(kl, wkl);
      if (!encoderFrom.empty())  // the latent consumers read μ: fit decode(μ) too
        loss = loss + nn::scale(nn::mseLoss(nn::rot6dToMatrix(nn::reshape(prior.decode(tape, mu), nn::Shape{batch, kBodyJoints, 6})), Rt),
                                float(9 * kBodyJoints));
      adam.zeroGrad();
      tape.backward(loss);
      nn::clipGradNorm(adam.params(), 10.0f);
      adam.step();
      sumLoss += loss.value().item();
      sumRec += rec.value().item();
      sumKl += kl.value().item();
      ++nb;
    }
    double valDeg = std::nan("");
    if (!val.poses.empty() && (ep % 5 == 0 || ep == epochs || ep == 1)) {
      double s = 0;
      int n = 0;
      for (size_t i = 0; i < val.poses.size(); i += 3, ++n) s += meanJointAngle(val.poses[i], prior.decodePose(prior.encodeMean(val.poses[i])));
      valDeg = s / n * 180.0 / M_PI;
    }
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fprintf(stderr, "\repoch %d/%d  loss %.4f  rec %.4f  kl %.2f  val %.2f deg  (%.1f s, %.1f epochs/min)   ", ep, epochs,
                 sumLoss / nb, sumRec / nb, sumKl / nb, valDeg, el, ep / el * 60);
    char line[256];
    std::snprintf(line, sizeof line, "%d,%.6f,%.6f,%.6f,%.4f\n", ep, sumLoss / nb, sumRec / nb, sumKl / nb, valDeg);
    csv += line;
    sLoss.x.push_back(ep); sLoss.y.push_back(sumLoss / nb);
    sRec.x.push_back(ep); sRec.y.push_back(sumRec / nb);
    if (std::isfinite(valDeg)) { sVal.x.push_back(ep); sVal.y.push_back(valDeg); }
    if (!std::isfinite(sumLoss)) throw Error("train pose-prior: loss became non-finite at epoch " + std::to_string(ep));
    if (ep % 10 == 0 || ep == epochs) {
      prior.save(out, true);
      writeFileAtomic(csvPath, csv);
      writeFileAtomic(logDir + "/pose_prior.svg", svgLinePlot("PosePrior training", "epoch", {sLoss, sRec}, true));
      writeFileAtomic(logDir + "/pose_prior_val.svg", svgLinePlot("PosePrior validation", "epoch", {sVal}, false));
    }
  }
  std::fprintf(stderr, "\n");
  nlohmann::json j;
  j["out"] = out;
  j["epochs"] = epochs;
  j["train_poses"] = train.poses.size();
  j["val_poses"] = val.poses.size();
  j["final_train_rec"] = sRec.y.back();
  j["final_val_deg"] = sVal.y.empty() ? 0.0 : sVal.y.back();
  j["log"] = csvPath;
  std::printf("%s\n", j.dump().c_str());
  return 0;
}

}  // namespace lm::cli
