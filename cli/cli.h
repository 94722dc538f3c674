// longmotion CLI — shared helpers for subcommands. Each subcommand lives in its own cli/cmd_*.cpp
// and is registered in the table in cli/main.cpp.
#pragma once
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "longmotion/common.h"

namespace lm {
struct RgbImage;
}

namespace lm::cli {

/// Parsed "--key value" / "--flag" options plus positional arguments.
/// Unknown options are an error: each command lists what it accepts.
class Args {
 public:
  /// flags: options that take no value; valued: options that take one value.
  Args(const std::vector<std::string>& argv, const std::vector<std::string>& flags,
       const std::vector<std::string>& valued, const std::string& command);
  bool has(const std::string& key) const { return values_.count(key) > 0; }
  std::string get(const std::string& key, const std::string& def = "") const;
  /// Number option with range check; throws lm::Error "--key: <reason>".
  double number(const std::string& key, double def, double lo, double hi) const;
  int integer(const std::string& key, int def, int lo, int hi) const;
  /// Comma-separated floats, at most maxCount; throws on bad values or too many.
  std::vector<float> floats(const std::string& key, size_t maxCount) const;
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

/// Writes bytes to path atomically (temporary file + rename); creates parent directories.
void writeFileAtomic(const std::string& path, const std::string& bytes);
/// The weights directory of a command that reads them: --models DIR, else $LONGMOTION_MODELS, else
/// the first of ./models, <executable's dir>/../share/longmotion/models (an install) and the source
/// tree's models/ (a build tree) that holds pose_prior.safetensors. Throws lm::Error naming every
/// place it looked when none does.
std::string modelsDir(const Args& a);
/// Standard base64 (with '=' padding), for images inlined in HTML reports.
std::string base64(const std::string& in);
/// '<', '>' and '&' escaped for HTML text.
std::string htmlEscape(const std::string& s);
/// An HTML <figure> with the image inlined as a base64 PNG and the caption escaped.
std::string figureHtml(const std::string& caption, const RgbImage& img);

using Command = std::function<int(const std::vector<std::string>& args)>;

}  // namespace lm::cli
