// Subcommand registry of the deflect CLI. Each apps/cmd_<name>.cpp defines
// one subcommand and registers it with DEFLECT_COMMAND; main.cpp knows none
// of them by name.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace deflect {

// "deflect X.Y.Z": --version and the files' provenance. The number is written
// once, in the top-level CMakeLists.txt project() (DEFLECT_VERSION).
inline constexpr const char* kVersion = "deflect " DEFLECT_VERSION;

// Exit statuses (docs/cli.md).
inline constexpr int kExitOk = 0;
inline constexpr int kExitGateFailed = 1;
inline constexpr int kExitBadInput = 2;

struct Command {
  std::string name;
  std::string help;
  // Adds options to sub; returns the action run after parsing (returns exit status).
  std::function<std::function<int()>(CLI::App& sub)> setup;
};

std::vector<Command>& Registry();

struct Registrar {
  explicit Registrar(Command c) { Registry().push_back(std::move(c)); }
};

}  // namespace deflect

#define DEFLECT_CONCAT_(a, b) a##b
#define DEFLECT_CONCAT(a, b) DEFLECT_CONCAT_(a, b)
#define DEFLECT_COMMAND(name, help, setup_fn) \
  static ::deflect::Registrar DEFLECT_CONCAT(deflect_registrar_, __LINE__)(::deflect::Command{name, help, setup_fn})
