// Runs the built `deflect` binary for the CLI tests (compiled with
// LIBFIT_BINARY_DIR; register such tests under if(LIBFIT_BUILD_APPS)).
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace libfit::test {

inline const std::string kDeflect = LIBFIT_BINARY_DIR "/apps/deflect";

// `deflect ARGS` with stdout discarded; its stderr into *err when given
// (discarded otherwise). Returns the exit status, -1 when it did not exit.
inline int Deflect(const std::string& args, std::string* err = nullptr) {
  const std::filesystem::path e =
      std::filesystem::temp_directory_path() / ("deflect_cli_stderr_" + std::to_string(::getpid()));
  const std::string cmd = kDeflect + " " + args + " >/dev/null 2>" + (err ? e.string() : std::string("&1"));
  const int rc = std::system(cmd.c_str());
  if (err) {
    std::ifstream f(e);
    std::stringstream ss;
    ss << f.rdbuf();
    *err = ss.str();
    std::error_code ec;
    std::filesystem::remove(e, ec);
  }
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace libfit::test
