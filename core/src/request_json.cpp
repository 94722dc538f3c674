// Synthesis request files (see request_json.h): JSON → SynthesisRequest with the CLI's checks.
#include "longmotion/request_json.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <sys/stat.h>

#include <nlohmann/json.hpp>

namespace lm {

namespace {

using json = nlohmann::json;

struct Reader {
  const std::string& what;
  [[noreturn]] void fail(const std::string& key, const std::string& why) const {
    throw Error(what + ": " + key + ": " + why);
  }
  static std::string fmt(double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  }
  double number(const json& v, const std::string& key) const {
    if (!v.is_number()) fail(key, "must be a number, not " + std::string(v.type_name()));
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(key, "'" + fmt(x) + "' is not a finite number");
    return x;
  }
  double ranged(const json& v, const std::string& key, double lo, double hi) const {
    const double x = number(v, key);
    if (x < lo || x > hi) fail(key, fmt(x) + " is out of range [" + fmt(lo) + ", " + fmt(hi) + "]");
    return x;
  }
  double integer(const json& v, const std::string& key, double lo, double hi) const {
    const double x = ranged(v, key, lo, hi);
    if (x != std::floor(x)) fail(key, "'" + fmt(x) + "' is not an integer");
    return x;
  }
  bool boolean(const json& v, const std::string& key) const {
    if (!v.is_boolean()) fail(key, "must be true or false");
    return v.get<bool>();
  }
  // [x, z] or (withHeading) [x, z, heading_deg]
  Eigen::Vector2f point(const json& v, const std::string& key, std::optional<float>* heading) const {
    const size_t maxN = heading ? 3 : 2;
    if (!v.is_array() || v.size() < 2 || v.size() > maxN)
      fail(key, heading ? "must be [x, z] or [x, z, heading_deg]" : "must be [x, z]");
    const float x = float(number(v[0], key)), z = float(number(v[1], key));
    if (!std::isfinite(x) || !std::isfinite(z)) fail(key, "is out of the float range");
    if (heading) {
      heading->reset();
      if (v.size() == 3) *heading = float(ranged(v[2], key, -1e6, 1e6));
    }
    return Eigen::Vector2f(x, z);
  }
};

}  // namespace

RequestFile parseRequestJson(const std::string& text, const std::string& what) {
  if (text.size() > kMaxRequestBytes)
    throw Error(what + ": larger than " + std::to_string(kMaxRequestBytes) + " bytes (not a request file?)");
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    std::string m = e.what();
    const size_t close = m.find("] ");
    if (m.rfind("[json.exception", 0) == 0 && close != std::string::npos) m = m.substr(close + 2);
    for (char& c : m) if (c == '\n' || c == '\r') c = ' ';
    if (m.size() > 200) m = m.substr(0, 200) + "...";
    throw Error(what + ": invalid JSON: " + m);
  }
  if (!j.is_object()) throw Error(what + ": a request must be a JSON object, not " + std::string(j.type_name()));
  const Reader rd{what};
  RequestFile rf;
  SynthesisRequest& r = rf.request;
  for (const auto& [key, v] : j.items()) {
    if (key == "scene") {
      if (!v.is_string() || v.get<std::string>().empty()) rd.fail(key, "must be a non-empty file name");
      rf.scene = v.get<std::string>();
    } else if (key == "room") {
      rf.room = std::uint64_t(rd.integer(v, key, 0, 9.007e15));
    } else if (key == "up") {
      if (!v.is_string() || (v.get<std::string>() != "y" && v.get<std::string>() != "z")) rd.fail(key, "must be \"y\" or \"z\"");
      rf.up = v.get<std::string>()[0];
    } else if (key == "scale") {
      rf.scale = float(rd.ranged(v, key, 1e-4, 1e4));
    } else if (key == "start") {
      r.start = rd.point(v, key, &r.startHeadingDeg);
      rf.hasStart = true;
    } else if (key == "end") {
      r.end = rd.point(v, key, &r.endHeadingDeg);
      rf.hasEnd = true;
    } else if (key == "via") {
      if (!v.is_array()) rd.fail(key, "must be an array of [x, z] points");
      if (v.size() > 64) rd.fail(key, std::to_string(v.size()) + " points given, at most 64 allowed");
      r.via.clear();
      for (size_t i = 0; i < v.size(); ++i) r.via.push_back(rd.point(v[i], "via[" + std::to_string(i) + "]", nullptr));
    } else if (key == "action") {
      if (!v.is_string()) rd.fail(key, "must be \"walk\", \"sit\" or \"lie\"");
      r.action = parseEndAction(v.get<std::string>(), what + ": action");
    } else if (key == "beta") {
      if (!v.is_array()) rd.fail(key, "must be an array of at most 10 numbers");
      if (v.size() > size_t(kBetas))
        rd.fail(key, std::to_string(v.size()) + " values given, at most " + std::to_string(kBetas) + " allowed");
      r.beta.setZero();
      for (size_t i = 0; i < v.size(); ++i) r.beta[int(i)] = float(rd.ranged(v[i], key, -5, 5));
    } else if (key == "seed") {
      r.seed = std::uint64_t(rd.integer(v, key, 0, 9.007e15));
    } else if (key == "candidates") {
      r.candidates = int(rd.integer(v, key, 1, 64));
    } else if (key == "optimize") {
      r.optimize = rd.boolean(v, key);
    } else if (key == "foot_lock") {
      r.footLock = rd.boolean(v, key);
    } else if (key == "steps") {
      // [{"action": "sit", "at": [x, z], "seconds": 3}, {"action": "walk", "to": [x, z]}, ...]
      if (!v.is_array() || v.empty()) rd.fail(key, "must be a non-empty array of {action, at | to, seconds?} objects");
      if (v.size() > 32) rd.fail(key, std::to_string(v.size()) + " steps given, at most 32 allowed");
      r.steps.clear();
      for (size_t i = 0; i < v.size(); ++i) {
        const std::string k = "steps[" + std::to_string(i) + "]";
        const json& o = v[i];
        if (!o.is_object()) rd.fail(k, "must be an object {action, at | to, seconds?}");
        SynthesisStep st;
        bool point = false;
        for (const auto& [sk, sv] : o.items()) {
          if (sk == "action") {
            if (!sv.is_string()) rd.fail(k + ".action", "must be \"walk\", \"sit\" or \"lie\"");
            st.kind = parseEndAction(sv.get<std::string>(), what + ": " + k + ".action");
          } else if (sk == "at" || sk == "to") {
            st.at = rd.point(sv, k + "." + sk, nullptr);
            point = true;
          } else if (sk == "seconds") {
            st.seconds = float(rd.ranged(sv, k + ".seconds", 0, 60));
          } else {
            rd.fail(k, "unknown key '" + sk.substr(0, 40) + "' (action, at, to, seconds)");
          }
        }
        if (!point) rd.fail(k, "needs \"at\" (sit, lie) or \"to\" (walk)");
        r.steps.push_back(st);
      }
      rf.hasEnd = true;  // a script needs no end
    } else if (key == "locomotion") {
      if (!v.is_string()) rd.fail(key, "must be \"matching\" or \"networks\"");
      r.locomotion = parseLocomotion(v.get<std::string>(), what + ": locomotion");
    } else if (key == "snap") {
      r.snap = float(rd.ranged(v, key, 0, 2));
    } else if (key == "interp") {
      r.useNetworks = !rd.boolean(v, key);
    } else {
      std::string k = key.substr(0, 40);
      for (char& c : k) if (static_cast<unsigned char>(c) < 32) c = '?';
      throw Error(what + ": unknown key '" + k +
                  "' (scene, room, up, scale, start, end, via, action, beta, seed, candidates, optimize, foot_lock, locomotion, snap, interp, steps)");
    }
  }
  if (rf.scene && rf.room) throw Error(what + ": give exactly one of scene or room");
  try {
    validateRequest(r);
  } catch (const Error& e) {
    throw Error(what + ": " + e.what());
  }
  return rf;
}

RequestFile loadRequestJson(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) throw Error(path + ": not a regular file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open file");
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  if (size < 0) throw Error(path + ": cannot read file");
  if (size_t(size) > kMaxRequestBytes)
    throw Error(path + ": larger than " + std::to_string(kMaxRequestBytes) + " bytes (not a request file?)");
  f.seekg(0);
  std::string text(size_t(size), '\0');
  f.read(text.data(), size);
  if (!f) throw Error(path + ": cannot read file");
  return parseRequestJson(text, path);
}

}  // namespace lm
