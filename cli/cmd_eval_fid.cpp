// `longmotion eval fid`: the realism distance's reference numbers on captured motion
// (realism_encoder.h): FID(captured train, captured test) — the floor a synthesized set is read
// against —, FID between the two halves of the test clips, and FID of foot-sliding and jittered
// copies of the test clips.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "longmotion/mannequin.h"
#include "longmotion/realism_encoder.h"

namespace lm::cli {

int evalFid(const std::vector<std::string>& argv) {
  if (!argv.empty() && (argv[0] == "--help" || argv[0] == "-h")) {
    std::printf(
        "usage: longmotion eval fid [--data DIR] [--models DIR] [--stride S] [--limit N] [--json]\n"
        "  Reference FIDs of the realism encoder DIR/realism_encoder.safetensors (default $LONGMOTION_MODELS,\n"
        "  else models) on the captured clips of DIR/mocap/cmu (default $LONGMOTION_DATA or ../shared/data),\n"
        "  2-s windows every S frames (default 5): train vs test (the floor), test clips 0, 2, 4, ... vs\n"
        "  1, 3, 5, ..., test vs itself, and test vs its foot-sliding copy (ankles and feet circling\n"
        "  --slide-cm A, default 8, every --slide-period P s, default 1: 0.50 m/s) and its jittered copy\n"
        "  (--jitter-cm S, default 1). --limit N: only the first N clips of each split.\n");
    return 0;
  }
  Args a(argv, {"json"}, {"data", "models", "stride", "limit", "slide-cm", "slide-period", "jitter-cm"}, "eval fid");
  const std::string data = a.get("data", defaultDataPath());
  const std::string models = modelsDir(a);
  const int stride = a.integer("stride", kRealismDefaultStride, 1, 600);
  const int limit = a.integer("limit", 0, 0, 100000);
  RealismCorruptionParams cp;
  cp.slideAmplitudeM = float(a.number("slide-cm", cp.slideAmplitudeM * 100.0, 0.0, 100.0) / 100.0);
  cp.slidePeriodS = float(a.number("slide-period", cp.slidePeriodS, 0.05, 100.0));
  cp.jitterM = float(a.number("jitter-cm", cp.jitterM * 100.0, 0.0, 100.0) / 100.0);
  const double slideSpeed = 2.0 * M_PI * cp.slideAmplitudeM / cp.slidePeriodS;
  const auto t0 = std::chrono::steady_clock::now();
  RealismEncoder enc;
  const std::string path = models + "/realism_encoder.safetensors";
  enc.load(path);
  const BodyModel body = buildMannequin();
  const auto train = capturedJoints(data, Split::Train, body, false, limit);
  const auto test = capturedJoints(data, Split::Test, body, false, limit);
  const RealismReference r = realismReference(enc, train, test, stride, cp);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (a.has("json")) {
    nlohmann::json j;
    j["encoder"] = path;
    j["stride"] = stride;
    j["train_clips"] = train.size();
    j["test_clips"] = test.size();
    j["train_windows"] = r.trainWindows;
    j["test_windows"] = r.testWindows;
    j["half_windows"] = {r.halfWindowsA, r.halfWindowsB};
    j["fid_train_vs_test"] = r.trainVsTest;
    j["fid_test_halves"] = r.testHalves;
    j["fid_test_vs_self"] = r.testVsSelf;
    j["fid_foot_slide"] = r.footSlide;
    j["fid_jitter"] = r.jitter;
    j["slide_cm"] = cp.slideAmplitudeM * 100.0;
    j["slide_period_s"] = cp.slidePeriodS;
    j["slide_speed_mps"] = slideSpeed;
    j["jitter_cm"] = cp.jitterM * 100.0;
    j["seconds"] = secs;
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("realism FID (%s; 2-s windows every %d frames)\n", path.c_str(), stride);
  std::printf("  captured train (%zu clips, %d windows) vs test (%zu clips, %d windows): %.3f   <- floor\n", train.size(),
              r.trainWindows, test.size(), r.testWindows, r.trainVsTest);
  std::printf("  test halves (%d vs %d windows):                              %.3f\n", r.halfWindowsA, r.halfWindowsB, r.testHalves);
  std::printf("  test vs itself:                                              %.3f\n", r.testVsSelf);
  std::printf("  test vs foot-sliding copy (%.1f cm circles, %.2f s: %.2f m/s):   %.3f\n", cp.slideAmplitudeM * 100.0, cp.slidePeriodS,
              slideSpeed, r.footSlide);
  std::printf("  test vs jittered copy (%.1f cm):                             %.3f\n", cp.jitterM * 100.0, r.jitter);
  std::printf("  (%.1f s)\n", secs);
  return 0;
}

}  // namespace lm::cli
