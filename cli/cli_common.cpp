#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "cli.h"
#include "longmotion/png_write.h"
#include "longmotion/atomic_write.h"

namespace lm::cli {

Args::Args(const std::vector<std::string>& argv, const std::vector<std::string>& flags,
           const std::vector<std::string>& valued, const std::string& command) {
  auto in = [](const std::vector<std::string>& v, const std::string& s) {
    for (auto& x : v) if (x == s) return true;
    return false;
  };
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a.size() > 2 && a[0] == '-' && a[1] == '-') {
      std::string key = a.substr(2), val;
      auto eq = key.find('=');
      bool hasEq = eq != std::string::npos;
      if (hasEq) { val = key.substr(eq + 1); key = key.substr(0, eq); }
      if (in(flags, key)) {
        if (hasEq) throw Error(command + ": option --" + key + " takes no value");
        values_[key] = "1";
      } else if (in(valued, key)) {
        if (!hasEq) {
          if (i + 1 >= argv.size()) throw Error(command + ": option --" + key + " needs a value");
          val = argv[++i];
        }
        values_[key] = val;
      } else {
        throw Error(command + ": unknown option --" + key + " (see --help)");
      }
    } else {
      positional_.push_back(a);
    }
  }
}

std::string Args::get(const std::string& key, const std::string& def) const {
  auto it = values_.find(key);
  return it == values_.end() ? def : it->second;
}

double Args::number(const std::string& key, double def, double lo, double hi) const {
  if (!has(key)) return def;
  const std::string s = get(key);
  char* end = nullptr;
  double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
    throw Error("--" + key + ": '" + s + "' is not a finite number");
  if (v < lo || v > hi) {
    std::ostringstream o;
    o << "--" << key << ": " << v << " is out of range [" << lo << ", " << hi << "]";
    throw Error(o.str());
  }
  return v;
}

int Args::integer(const std::string& key, int def, int lo, int hi) const {
  double v = number(key, def, lo, hi);
  if (v != std::floor(v)) throw Error("--" + key + ": '" + get(key) + "' is not an integer");
  return static_cast<int>(v);
}

std::vector<float> Args::floats(const std::string& key, size_t maxCount) const {
  std::vector<float> out;
  if (!has(key)) return out;
  std::stringstream ss(get(key));
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(v))
      throw Error("--" + key + ": '" + item + "' is not a finite number");
    out.push_back(static_cast<float>(v));
  }
  if (out.size() > maxCount) {
    throw Error("--" + key + ": " + std::to_string(out.size()) + " values given, at most " +
                std::to_string(maxCount) + " allowed");
  }
  return out;
}

// One implementation for the core and the CLI: temporary file "<path>.tmp<pid>" + rename.
void writeFileAtomic(const std::string& path, const std::string& bytes) { writeFileAtomically(path, bytes); }

std::string figureHtml(const std::string& caption, const RgbImage& img) {
  return "<figure><img src='data:image/png;base64," + base64(encodePng(img)) + "'><figcaption>" + htmlEscape(caption) +
         "</figcaption></figure>\n";
}

std::string base64(const std::string& in) {
  static const char* T = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8 | (unsigned char)in[i + 2];
    out += T[v >> 18], out += T[(v >> 12) & 63], out += T[(v >> 6) & 63], out += T[v & 63];
  }
  if (i + 1 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16;
    out += T[v >> 18], out += T[(v >> 12) & 63], out += "==";
  } else if (i + 2 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8;
    out += T[v >> 18], out += T[(v >> 12) & 63], out += T[(v >> 6) & 63], out += '=';
  }
  return out;
}

std::string htmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

std::string modelsDir(const Args& a) {
  if (a.has("models")) return a.get("models");
  const char* e = std::getenv("LONGMOTION_MODELS");
  if (e && *e) return e;
  std::vector<std::string> places = {"models"};
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) places.push_back((exe.parent_path() / ".." / "share" / "longmotion" / "models").lexically_normal().string());
#ifdef LONGMOTION_SOURCE_MODELS
  places.push_back(LONGMOTION_SOURCE_MODELS);
#endif
  for (const std::string& d : places)
    if (std::filesystem::exists(std::filesystem::path(d) / "pose_prior.safetensors", ec)) return d;
  std::string where;
  for (const std::string& d : places) where += (where.empty() ? "" : ", ") + d;
  throw Error("models: none of " + where + " holds pose_prior.safetensors (give --models DIR or set LONGMOTION_MODELS)");
}

}  // namespace lm::cli
