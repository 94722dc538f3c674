// BVH parsing, forward kinematics and writing (see bvh.h).
#include "longmotion/bvh.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iomanip>
#include <sstream>

#include <sys/stat.h>

namespace lm {

int BvhClip::find(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return int(i);
  return -1;
}

namespace {

struct Lexer {
  const std::string& s;
  const std::string& what;
  size_t p = 0;
  int line = 1;
  Lexer(const std::string& text, const std::string& w) : s(text), what(w) {}
  [[noreturn]] void fail(const std::string& msg) const {
    throw Error(what + ": line " + std::to_string(line) + ": " + msg);
  }
  void skipSpace() {
    while (p < s.size() && std::isspace(static_cast<unsigned char>(s[p]))) {
      if (s[p] == '\n') ++line;
      ++p;
    }
  }
  bool atEnd() { skipSpace(); return p >= s.size(); }
  std::string token() {
    skipSpace();
    if (p >= s.size()) fail("unexpected end of file");
    size_t b = p;
    while (p < s.size() && !std::isspace(static_cast<unsigned char>(s[p]))) ++p;
    return s.substr(b, p - b);
  }
  void expect(const std::string& t) {
    std::string got = token();
    if (got != t) fail("expected '" + t + "', found '" + got.substr(0, 40) + "'");
  }
  double number() {
    std::string t = token();
    char* end = nullptr;
    double v = std::strtod(t.c_str(), &end);
    if (t.empty() || end != t.c_str() + t.size()) fail("'" + t.substr(0, 40) + "' is not a number");
    if (!std::isfinite(v)) fail("non-finite value '" + t.substr(0, 40) + "'");
    return v;
  }
  // rest of the current line (for names with spaces and "Frame Time:")
  std::string restOfLine() {
    while (p < s.size() && (s[p] == ' ' || s[p] == '\t')) ++p;
    size_t b = p;
    while (p < s.size() && s[p] != '\n' && s[p] != '\r') ++p;
    std::string r = s.substr(b, p - b);
    while (!r.empty() && std::isspace(static_cast<unsigned char>(r.back()))) r.pop_back();
    return r;
  }
};

BvhChannel parseChannel(Lexer& lx) {
  const std::string t = lx.token();
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i)
    if (t == names[i]) return BvhChannel(i);
  lx.fail("unknown channel '" + t.substr(0, 40) + "'");
}

void parseJoint(Lexer& lx, BvhClip& clip, int parent, const std::string& name) {
  if (clip.joints.size() >= 1024) lx.fail("more than 1024 joints");
  if (name.empty()) lx.fail("joint without a name");
  BvhJoint j;
  j.name = name;
  j.parent = parent;
  const int self = int(clip.joints.size());
  clip.joints.push_back(j);
  lx.expect("{");
  bool haveOffset = false;
  while (true) {
    const std::string t = lx.token();
    if (t == "}") break;
    if (t == "OFFSET") {
      Vec3d o;
      for (int k = 0; k < 3; ++k) o[k] = lx.number();
      clip.joints[self].offset = o;
      haveOffset = true;
    } else if (t == "CHANNELS") {
      // a second CHANNELS line would leave firstChannel pointing past the joint's columns (fuzz_bvh)
      if (!clip.joints[self].channels.empty()) lx.fail("joint " + name + " has a second CHANNELS line");
      const double n = lx.number();
      if (n < 0 || n > 6 || n != std::floor(n)) lx.fail("CHANNELS count must be 0..6");
      clip.joints[self].firstChannel = clip.numChannels;
      for (int k = 0; k < int(n); ++k) clip.joints[self].channels.push_back(parseChannel(lx));
      clip.numChannels += int(n);
    } else if (t == "JOINT") {
      parseJoint(lx, clip, self, lx.restOfLine());
    } else if (t == "End") {
      lx.expect("Site");
      lx.expect("{");
      lx.expect("OFFSET");
      Vec3d o;
      for (int k = 0; k < 3; ++k) o[k] = lx.number();
      lx.expect("}");
      clip.joints[self].hasEndSite = true;
      clip.joints[self].endSite = o;
    } else {
      lx.fail("unexpected '" + t.substr(0, 40) + "' in joint " + name);
    }
  }
  if (!haveOffset) lx.fail("joint " + name + " has no OFFSET");
}

Mat3d axisRotation(BvhChannel c, double deg) {
  const double a = deg * M_PI / 180.0;
  switch (c) {
    case BvhChannel::Xrotation: return Eigen::AngleAxisd(a, Vec3d::UnitX()).toRotationMatrix();
    case BvhChannel::Yrotation: return Eigen::AngleAxisd(a, Vec3d::UnitY()).toRotationMatrix();
    case BvhChannel::Zrotation: return Eigen::AngleAxisd(a, Vec3d::UnitZ()).toRotationMatrix();
    default: return Mat3d::Identity();
  }
}

}  // namespace

BvhClip parseBvh(const std::string& text, const std::string& what) {
  Lexer lx(text, what);
  BvhClip clip;
  lx.expect("HIERARCHY");
  lx.expect("ROOT");
  parseJoint(lx, clip, -1, lx.restOfLine());
  lx.expect("MOTION");
  lx.expect("Frames:");
  const double nf = lx.number();
  if (nf < 1 || nf > 1e6 || nf != std::floor(nf)) lx.fail("Frames must be an integer in [1, 1000000]");
  lx.expect("Frame");
  lx.expect("Time:");
  clip.frameTime = lx.number();
  if (!(clip.frameTime > 1e-4 && clip.frameTime < 10)) lx.fail("Frame Time must be in (0.0001, 10) seconds");
  if (clip.numChannels == 0) lx.fail("the hierarchy has no channels");
  // Every value takes at least 2 characters ("0 "): refuse a frame count the rest of the file
  // cannot hold before allocating Frames x channels doubles.
  const double remaining = double(text.size() - std::min(text.size(), lx.p));
  if (nf * double(clip.numChannels) > remaining / 2 + 1)
    lx.fail("Frames: " + std::to_string(static_cast<long long>(nf)) + " frames of " + std::to_string(clip.numChannels) +
            " channels cannot fit in the " + std::to_string(static_cast<long long>(remaining)) + " bytes left (file truncated?)");
  clip.frames.resize(int(nf), clip.numChannels);
  for (int f = 0; f < int(nf); ++f)
    for (int c = 0; c < clip.numChannels; ++c) {
      if (lx.atEnd())
        lx.fail("frame " + std::to_string(f) + " has " + std::to_string(c) + " of " + std::to_string(clip.numChannels) +
                " values (file truncated?)");
      clip.frames(f, c) = lx.number();
    }
  if (!lx.atEnd()) lx.fail("more values than Frames x channels");
  return clip;
}

BvhClip loadBvh(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) throw Error(path + ": not a regular file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open");
  f.seekg(0, std::ios::end);
  const auto size = f.tellg();
  if (size < 0) throw Error(path + ": cannot read (not a regular file?)");
  if (size > std::streamoff(512) * 1024 * 1024) throw Error(path + ": larger than 512 MiB");
  f.seekg(0);
  std::string text(static_cast<size_t>(size), '\0');
  if (size > 0 && !f.read(text.data(), size)) throw Error(path + ": cannot read");
  return parseBvh(text, path);
}

void bvhPose(const BvhClip& clip, int frame, double scale, BvhPose& out) {
  const size_t n = clip.joints.size();
  out.position.resize(n);
  out.rotation.resize(n);
  out.tip.resize(n);
  for (size_t j = 0; j < n; ++j) {
    const BvhJoint& J = clip.joints[j];
    Vec3d trans = J.offset;
    Mat3d R = Mat3d::Identity();
    if (frame >= 0) {
      for (size_t k = 0; k < J.channels.size(); ++k) {
        const double v = clip.frames(frame, J.firstChannel + int(k));
        switch (J.channels[k]) {
          // position channels add to the OFFSET (root included: iClone roots carry the hip height there)
          case BvhChannel::Xposition: trans.x() = J.offset.x() + v; break;
          case BvhChannel::Yposition: trans.y() = J.offset.y() + v; break;
          case BvhChannel::Zposition: trans.z() = J.offset.z() + v; break;
          default: R = R * axisRotation(J.channels[k], v);
        }
      }
    }
    if (J.parent < 0) {
      out.position[j] = trans * scale;
      out.rotation[j] = R;
    } else {
      out.position[j] = out.position[J.parent] + out.rotation[J.parent] * (trans * scale);
      out.rotation[j] = out.rotation[J.parent] * R;
    }
    out.tip[j] = J.hasEndSite ? Vec3d(out.position[j] + out.rotation[j] * (J.endSite * scale)) : out.position[j];
  }
}

std::string writeBvh(const BvhClip& clip) {
  std::ostringstream o;
  o << std::setprecision(9);
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  std::vector<std::vector<int>> children(clip.joints.size());
  for (size_t j = 1; j < clip.joints.size(); ++j) children[clip.joints[j].parent].push_back(int(j));
  std::vector<int> order;  // the file lists joints depth-first; frame values follow that order
  std::function<void(int, int)> emit = [&](int j, int depth) {
    order.push_back(j);
    const std::string ind(depth, '\t');
    const BvhJoint& J = clip.joints[j];
    o << ind << (J.parent < 0 ? "ROOT " : "JOINT ") << J.name << "\n" << ind << "{\n";
    o << ind << "\tOFFSET " << J.offset.x() << " " << J.offset.y() << " " << J.offset.z() << "\n";
    o << ind << "\tCHANNELS " << J.channels.size();
    for (auto c : J.channels) o << " " << names[int(c)];
    o << "\n";
    for (int c : children[j]) emit(c, depth + 1);
    if (J.hasEndSite)
      o << ind << "\tEnd Site\n" << ind << "\t{\n" << ind << "\t\tOFFSET " << J.endSite.x() << " " << J.endSite.y() << " "
        << J.endSite.z() << "\n" << ind << "\t}\n";
    o << ind << "}\n";
  };
  o << "HIERARCHY\n";
  emit(0, 0);
  o << "MOTION\nFrames: " << clip.numFrames() << "\nFrame Time: " << clip.frameTime << "\n";
  for (int f = 0; f < clip.numFrames(); ++f) {
    bool first = true;
    for (int j : order)
      for (size_t k = 0; k < clip.joints[j].channels.size(); ++k) {
        o << (first ? "" : " ") << clip.frames(f, clip.joints[j].firstChannel + int(k));
        first = false;
      }
    o << "\n";
  }
  return o.str();
}

}  // namespace lm
