// longmotion — synthesis request files: `longmotion synthesize --request FILE.json`.
//
//   {"scene": "room.glb" | "room": 7, "up": "y"|"z", "scale": 1,
//    "start": [x, z, heading_deg?], "end": [x, z, heading_deg?], "via": [[x, z], ...],
//    "action": "walk"|"sit"|"lie", "beta": [b0, ... up to 10], "seed": n, "candidates": k,
//    "optimize": true, "foot_lock": true, "snap": 0.3, "interp": false}
//
// Every key is optional (the CLI's flags fill or override them); unknown keys are an error (typos
// would otherwise be silently ignored). Ranges are the CLI's: seed and room integers in
// [0, 9.007e15], candidates 1..64, scale [1e-4, 1e4], beta ≤ 10 values within [-5, 5], ≤ 64 via
// points, every number finite. A scene path is used as written (relative to the working directory).
#pragma once
#include <cstdint>
#include <optional>
#include <string>

#include "longmotion/synthesizer.h"

namespace lm {

/// Largest request file read (bytes).
constexpr std::size_t kMaxRequestBytes = std::size_t(1) << 20;

struct RequestFile {
  SynthesisRequest request;          ///< defaults where the file is silent
  std::optional<std::string> scene;  ///< "scene"
  std::optional<std::uint64_t> room; ///< "room"
  char up = 'y';
  float scale = 1.0f;
  bool hasStart = false, hasEnd = false;
};

/// Parses request JSON. Throws lm::Error "<what>: <key>: <reason>" (one line) for invalid JSON, a
/// non-object, unknown keys, wrong types, non-finite numbers and values out of range; the parsed
/// request also passes validateRequest (when it has start and end).
RequestFile parseRequestJson(const std::string& text, const std::string& what);
/// Reads a file (≤ kMaxRequestBytes) and parses it; errors name the path.
RequestFile loadRequestJson(const std::string& path);

}  // namespace lm
