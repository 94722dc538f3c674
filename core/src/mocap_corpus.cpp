// Mocap corpus listing and subject split (see mocap_corpus.h).
#include "longmotion/mocap_corpus.h"

#include <fstream>
#include <sstream>

#include "longmotion/common.h"

namespace lm {

const char* splitName(Split s) {
  switch (s) {
    case Split::Train: return "train";
    case Split::Validation: return "validation";
    case Split::Test: return "test";
  }
  return "?";
}

Split subjectSplit(int subject) {
  if (subject == 7 || subject == 13 || subject == 14) return Split::Test;
  if (subject == 8) return Split::Validation;
  return Split::Train;
}

std::vector<MocapClipInfo> listMocap(const std::string& dataDir) {
  const std::string root = dataDir + "/mocap/cmu";
  std::vector<MocapClipInfo> out;
  for (const std::string sub : {"", "daz_friendly/", "mb_friendly/", "iclone_cc/"}) {
    const std::string manifest = root + "/" + sub + "manifest.tsv";
    std::ifstream f(manifest);
    if (!f) {
      if (sub.empty()) throw Error(manifest + ": cannot open (is --data the shared data folder?)");
      continue;
    }
    std::string line;
    std::getline(f, line);  // header: file subject trial description category frames fps seconds
    int lineNo = 1;
    while (std::getline(f, line)) {
      ++lineNo;
      if (line.empty()) continue;
      std::vector<std::string> col;
      std::stringstream ss(line);
      std::string c;
      while (std::getline(ss, c, '\t')) col.push_back(c);
      if (col.size() < 8) throw Error(manifest + ": line " + std::to_string(lineNo) + ": expected 8 tab-separated columns");
      MocapClipInfo m;
      m.file = sub + col[0];
      m.path = root + "/" + m.file;
      try {
        m.subject = std::stoi(col[1]);
        m.seconds = std::stod(col[7]);
      } catch (const std::exception&) {
        throw Error(manifest + ": line " + std::to_string(lineNo) + ": bad subject or seconds");
      }
      m.description = col[3];
      m.category = col[4];
      m.split = subjectSplit(m.subject);
      out.push_back(m);
    }
  }
  return out;
}

}  // namespace lm
