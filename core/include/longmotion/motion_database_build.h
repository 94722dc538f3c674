// longmotion — building the MotionMatcher's database (motion_matching.h) from motion capture.
// Offline: the runtime reads the committed file (models/motion_db.safetensors).
//
// Clips: the train split's walks and turns (mocap_corpus.h categories "walk", "turn"), retargeted
// onto the body, with their mirror images. Per frame: the playback data and the features of
// motion_matching.h; features are normalized per group (trajectory positions, trajectory
// directions, ankle positions, ankle velocities, pelvis velocity: mean per feature, one standard
// deviation per group) and weighted (1, 1.5, 0.75, 1, 1). A frame is searchable when at least
// 15 frames of its clip follow it (the trajectory features look 30 frames ahead, clamped at the
// clip's end, so frames near an end read as "stopping").
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "longmotion/body_model.h"
#include "longmotion/motion_matching.h"
#include "longmotion/pose_prior.h"
#include "longmotion/retarget.h"

namespace lm {

struct NamedMotion {
  std::string name;
  Motion motion;  ///< 30 fps, on the body the database is built with, floor at y = 0
};

/// The database of the given clips (each ≥ 20 frames; longer than 2047 frames are cut into
/// pieces), with the transitions of `sitClips` and their standing pieces (runs of ≥ 30 frames
/// with the pelvis at ≥ 0.95 of its standing height, less 20 frames next to a sit-down or
/// stand-up: stepping and turning about in front of a seat) as clips to match. Throws lm::Error when no clip is usable or a motion is not at 30 fps.
MotionDatabase motionDatabaseFromMotions(const BodyModel& model, const PosePrior& prior, const std::vector<NamedMotion>& clips,
                                         const std::vector<NamedMotion>& sitClips = {});

/// The sit-down and stand-up transitions of a clip. Seated = a run of ≥ 20 frames with the pelvis
/// below 0.82 of its standing height (restPelvis(β).y). A sit-down starts 10 frames before the
/// last standing frame (pelvis ≥ 0.95) before the run and ends 10 frames after the pelvis has
/// settled (within 1 cm of its lowest over the next 15 frames); a stand-up starts 30 frames before
/// the run's end and ends 10 frames after the first standing frame after it. Windows that run
/// past the clip are not taken.
std::vector<TransitionClip> findTransitions(const BodyModel& model, const PosePrior& prior, const NamedMotion& clip);

struct MotionDatabaseBuildOptions {
  std::string dataDir;                                   ///< holds mocap/cmu
  std::vector<std::string> categories = {"walk", "turn"};
  std::vector<std::string> transitionCategories = {"sit"};  ///< clips whose sit-downs / stand-ups are kept
  bool mirror = true;                                    ///< add every clip's mirror image
  int limit = 0;                                         ///< > 0: only the first N clips (tests)
};

/// Retargets the train split's clips of the categories and builds the database; progress(done,
/// total) after each clip. Throws lm::Error naming the data folder when it has no such clip.
MotionDatabase buildMotionDatabase(const BodyModel& model, const PosePrior& prior, const MotionDatabaseBuildOptions& o,
                                   const std::function<void(int, int)>& progress = {});

}  // namespace lm
