// Atomic file write: temporary file + rename (see atomic_write.h).
#include "longmotion/atomic_write.h"

#include <cstdio>
#include <fstream>
#include <system_error>
#ifndef __EMSCRIPTEN__
#include <filesystem>
#include <unistd.h>
#endif

#include "longmotion/common.h"

namespace lm {

void writeFileAtomically(const std::string& path, const std::string& bytes) {
  if (path.empty()) throw Error("cannot write a file with an empty path");
#ifndef __EMSCRIPTEN__
  {
    std::filesystem::path parent = std::filesystem::path(path).parent_path();
    if (!parent.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(parent, ec);
      if (ec) throw Error(path + ": cannot create directory " + parent.string() + ": " + ec.message());
    }
  }
  // An existing non-regular file (/dev/null, /dev/stdout, a FIFO) is written in place: renaming a
  // temporary over it would replace the device node.
  {
    std::error_code ec;
    const auto st = std::filesystem::status(path, ec);
    if (!ec && std::filesystem::exists(st) && !std::filesystem::is_regular_file(st)) {
      if (std::filesystem::is_directory(st)) throw Error(path + ": is a directory");
      std::ofstream f(path, std::ios::binary);
      if (!f) throw Error(path + ": cannot open for writing");
      f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
      f.close();
      if (!f) throw Error(path + ": write failed");
      return;
    }
  }
  const std::string tmp = path + ".tmp" + std::to_string(static_cast<long>(getpid()));
#else
  const std::string tmp = path + ".tmp";
#endif
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw Error(path + ": cannot open for writing");
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.close();
    if (!f) {
      std::remove(tmp.c_str());
      throw Error(path + ": write failed");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw Error(path + ": cannot rename the temporary file into place");
  }
}

}  // namespace lm
