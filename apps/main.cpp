// deflect: static deflection calibration toolkit (docs/cli.md).
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <new>

#include "command.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/reading.hpp"

namespace deflect {
std::vector<Command>& Registry() {
  static std::vector<Command> r;
  return r;
}
namespace {

// What a command printed must have reached stdout (`deflect export ... >/dev/full`).
bool StdoutWritten() {
  errno = 0;
  std::cout.flush();
  if (std::cout && std::fflush(stdout) == 0 && !std::ferror(stdout)) return true;
  std::fprintf(stderr, "deflect: error: <stdout>: write failed: %s\n", std::strerror(errno != 0 ? errno : EIO));
  return false;
}

// No allocation here: the message is built from strings that already exist.
int OutOfMemory() {
  const char* now = libfit::io::CurrentInput();
  const char* last = libfit::io::LastInput();
  if (*now != '\0')
    std::fprintf(stderr, "deflect: error: out of memory while reading %s\n", now);
  else if (*last != '\0')
    std::fprintf(stderr, "deflect: error: out of memory after reading %s\n", last);
  else
    std::fputs("deflect: error: out of memory\n", stderr);
  return kExitBadInput;
}

}  // namespace
}  // namespace deflect

int main(int argc, char** argv) {
  using namespace deflect;
  CLI::App app{"deflect: static deflection calibration for LCD glass-handling robots"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(deflect::kVersion));
  auto& reg = Registry();
  std::sort(reg.begin(), reg.end(), [](const Command& a, const Command& b) { return a.name < b.name; });
  std::function<int()> action;
  for (auto& c : reg) {
    CLI::App* sub = app.add_subcommand(c.name, c.help);
    auto run = c.setup(*sub);
    sub->callback([&action, run] { action = run; });
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints help/version (rc 0) or the usage error
    return rc == 0 && StdoutWritten() ? kExitOk : kExitBadInput;
  }
  try {
    const int rc = action ? action() : kExitBadInput;
    return StdoutWritten() ? rc : kExitBadInput;
  } catch (const std::bad_alloc&) {
    return OutOfMemory();
  } catch (const libfit::io::InputError& e) {
    std::cerr << "deflect: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "deflect: error: " << e.what() << "\n";
    return kExitBadInput;
  }
}
