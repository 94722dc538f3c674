// longmotion — atomic file writes for the core's exporters (the CLI has its own in cli/cli.h).
#pragma once
#include <string>

namespace lm {

/// Writes `bytes` to `path` through a temporary file next to it (path + ".tmp<pid>") and a
/// rename, so readers never see a half-written file; creates missing parent directories. An
/// existing non-regular file (/dev/null, a FIFO) is written in place; a directory is an error.
/// Throws lm::Error("<path>: reason") on failure (the temporary file is removed).
void writeFileAtomically(const std::string& path, const std::string& bytes);

}  // namespace lm
