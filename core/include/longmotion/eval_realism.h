// longmotion — `longmotion eval realism`: the realism ruler (gait_metrics.h) on captured and
// synthesized motion, in one table (docs/eval.md, "Realism").
//
// Captured rows: the mocap corpus's clips (mocap_corpus.h) retargeted onto the default body, cut
// into pieces of the long-term case lengths (2, 4, 6 s), averaged per group: every category of the
// test split (subjects 7, 13, 14) and the train split's walks. "motion capture, walks (test)" is
// the reference row. Synthesized rows: the long-term cases of `longmotion eval` (eval_cases.h) for
// every method, w/o the optimizer, with it, and with it and the foot-lock stage, averaged per
// method, setting and case kind.
// Every row holds GaitAverage means; extra holds optional columns that later stages add by name
// (a learned score, say), printed after the ruler's columns.
#pragma once
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "longmotion/eval_cases.h"
#include "longmotion/gait_metrics.h"
#include "longmotion/retarget.h"

namespace lm {

struct RealismRow {
  std::string name;          ///< "motion capture, walks (test)", "Ours w/ opt, walk cases"
  std::string key;           ///< "mocap_test_walk", "ours_opt_walk"
  std::string source;        ///< "mocap" or "synthesis"
  std::string group;         ///< mocap category (walk, jump, sit, other, …) or case kind (walk, sit)
  std::string split;         ///< mocap: "test" / "train"; synthesis: ""
  std::string method;        ///< synthesis: evalMethodKeys() key; mocap: ""
  bool opt = false;          ///< synthesis with the optimizer
  std::string setting;       ///< synthesis: RealismSetting key ("noopt", "opt_nolock", "opt")
  int clips = 0;             ///< mocap clips (or synthesis cases) that gave a motion
  int failed = 0;            ///< synthesis runs that failed (left out)
  GaitAverage gait;
  std::map<std::string, double> extra;  ///< optional columns by name (NaN: not measured)
  /// The row's motions as joint sequences (55×3 per frame, 30 fps, floor moved to y = 0), kept for
  /// scores over the whole set such as the realism FID (addRealismFid); not written out.
  std::vector<std::vector<Points>> joints;
};

struct RealismTable {
  std::vector<RealismRow> rows;
  int reference = -1;  ///< index of the mocap test walk row (−1: none)
  /// Markdown table: per row the motions, the ruler's means and the reference ratios: skating
  /// and swing clearance as row / reference, contact fraction as the difference in percentage
  /// points; then every extra column that some row has.
  std::string markdown() const;
  /// The same columns as CSV (numbers unrounded, empty for undefined).
  std::string csv() const;
  /// {"reference": key, "rows": [{name, key, source, group, split, method, opt, motions, seconds,
  /// clips, failed, metrics: {key: mean | null}, defined: {key: motions}, vs_reference: {...},
  /// extra: {...}}]}.
  std::string json() const;
};

/// The reference ratios of row `r` against the reference row (NaN where undefined): skate
/// ratio, contact difference (percentage points), clearance ratio.
struct RealismRatios {
  double skate = 0, contactPts = 0, clearance = 0;
};
RealismRatios realismRatios(const RealismTable& t, const RealismRow& r);

/// Captured rows: the test split per category (in the corpus's category order: walk, turn, jump,
/// sit, get_up, other, then any other) and the train split's walks, each clip retargeted onto
/// `model` (β fitted), cut into non-overlapping pieces of round(L · 30) + 1 frames from the start
/// for every L of `lengthsSec` (a clip shorter than L gives no piece of that length). limit > 0: the first `limit` clips
/// per row. progress(line) after each clip. Throws lm::Error for a missing corpus; a clip that
/// fails to load or retarget is reported through progress and left out.
std::vector<RealismRow> capturedRealismRows(const std::string& dataDir, const BodyModel& model, const std::vector<double>& lengthsSec,
                                            int limit, const std::function<void(const std::string&)>& progress = {});

/// One way of running synthesis for the synthesized rows: the segments as predicted ("noopt",
/// "w/o opt"), followed by the optimizer without the foot-lock stage ("opt_nolock", "w/ opt, no
/// foot lock"), or by the optimizer and the foot-lock stage as `synthesize` does ("opt", "w/ opt").
struct RealismSetting {
  std::string key, label;
  bool optimize = false, footLock = false;
};
/// noopt, then (withOpt) opt_nolock and opt.
std::vector<RealismSetting> realismSettings(bool withOpt);

/// Synthesized rows: every case × method × setting through synthesizeWith on `threads` threads,
/// the ruler on the whole motion (floor = the scene SDF's floor). Rows in order: setting, method,
/// case kind (walk, then sit); kinds with no case are left out. Keys <method>_<setting>_<kind>.
/// progress(line) after each run.
std::vector<RealismRow> synthesizedRealismRows(const SynthesisModels& models, const std::vector<EvalMethod>& methods,
                                               const std::vector<EvalScene>& scenes, const std::vector<EvalCase>& cases,
                                               const BodyModel& body, const std::vector<RealismSetting>& settings, int threads,
                                               const std::function<void(const std::string&)>& progress = {});

/// A table of rows; reference = the row keyed "mocap_test_walk".
RealismTable makeRealismTable(std::vector<RealismRow> rows);

class RealismEncoder;
/// The reference of one kind of motion for the learned realism distance: the encoder's features
/// of the captured test clips' 2-s windows of that category, and the floor = the distance of the
/// captured train clips of the category to them.
struct RealismFidReference {
  Eigen::MatrixXd test;
  double floor = 0;
  int trainWindows = 0;
};
/// The learned realism distance of every row whose group has a reference: extra["realism_fid"] =
/// frechetDistance of the encoder's features of the row's 2-s windows (every `stride` frames) against its
/// group's reference, extra["fid_x_floor"] = that / the group's floor. Walk rows are read against
/// captured walks, sit rows against captured sits: the test split as a whole mixes jumps and
/// exercise, against which a slow shuffle scores better than a captured walk. Rows with fewer
/// than 2 windows or without a reference get NaN.
void addRealismFid(RealismTable& t, const RealismEncoder& encoder, const std::map<std::string, RealismFidReference>& byGroup,
                   int stride = 5);

}  // namespace lm
