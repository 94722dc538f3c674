// longmotion — the motion capture corpus under <data>/mocap/cmu: clip listing from
// the manifests and the subject split.
//
// Split by CMU subject, never by frame (documented here, used by every learned stage):
//   test:       subjects 7, 13, 14  (walks; jumps and other; 14: a stepstool sit-down and stand-up,
//               the only held-out sitting — needed to measure the scene input on sit segments)
//   validation: subject 8        (walks)
//   train:      every other subject in the folder (1, 2, 3, 5, 6, 12, 16, 75, 139)
// Subjects 9, 10, 15 and 49 are the data README's evaluation hold-out and never appear here.
#pragma once
#include <string>
#include <vector>

namespace lm {

enum class Split { Train, Validation, Test };
const char* splitName(Split s);
Split subjectSplit(int subject);

struct MocapClipInfo {
  std::string path;       ///< absolute or data-relative path of the BVH file
  std::string file;       ///< path inside mocap/cmu, e.g. "mb_friendly/75_17.bvh"
  int subject = 0;
  std::string category;   ///< walk, turn, jump, sit, get_up, other
  std::string description;
  double seconds = 0;
  Split split = Split::Train;
};

/// Every clip listed in the manifest.tsv files of <dataDir>/mocap/cmu and its subfolders, in
/// manifest order. Throws lm::Error if the folder or a manifest is missing or malformed.
std::vector<MocapClipInfo> listMocap(const std::string& dataDir);

}  // namespace lm
