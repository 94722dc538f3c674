// Test helper: runs the built `longmotion` CLI with arguments and captures exit code, stdout
// and stderr (each test passes its own tag so parallel CTest runs use separate files).
#pragma once
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace clirun {

inline std::string cli() {
  const char* e = std::getenv("LONGMOTION_CLI");
  return e ? e : std::string(LM_BINARY_DIR) + "/longmotion";
}

struct Result {
  int code;
  std::string out, err;
};

inline std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

inline Result run(const std::string& args, const std::string& tag) {
  const std::string o = std::string(LM_BINARY_DIR) + "/" + tag + "_out.txt", e = std::string(LM_BINARY_DIR) + "/" + tag + "_err.txt";
  const int rc = std::system(("'" + cli() + "' " + args + " > '" + o + "' 2> '" + e + "' < /dev/null").c_str());
  return Result{WIFEXITED(rc) ? WEXITSTATUS(rc) : 128, slurp(o), slurp(e)};
}

}  // namespace clirun
