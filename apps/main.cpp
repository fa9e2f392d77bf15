// deflect: static deflection calibration toolkit (contract section 3).
#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>

#include "command.hpp"
#include "libfit/io/error.hpp"

namespace deflect {
std::vector<Command>& Registry() {
  static std::vector<Command> r;
  return r;
}
}  // namespace deflect

int main(int argc, char** argv) {
  using namespace deflect;
  CLI::App app{"deflect: static deflection calibration for LCD glass-handling robots"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("deflect 0.1.0"));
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
    return rc == 0 ? kExitOk : kExitBadInput;
  }
  try {
    return action ? action() : kExitBadInput;
  } catch (const libfit::io::InputError& e) {
    std::cerr << "deflect: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "deflect: error: " << e.what() << "\n";
    return kExitBadInput;
  }
}
