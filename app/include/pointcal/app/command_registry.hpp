#pragma once
/// Subcommands of `pointcal` register themselves here, one file each, so that
/// adding a command never touches main.cpp.

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace pointcal::app {

/// Adds one subcommand to `app`; returns the action to run when it is chosen.
/// The action returns the process exit status and throws on error (main
/// turns the exception into one line on stderr and a non-zero exit).
using CommandFactory = std::function<std::function<int()>(CLI::App& app)>;

struct CommandEntry {
  std::string name;
  int order;  ///< position in `pointcal --help`
  CommandFactory factory;
};

std::vector<CommandEntry>& command_registry();

/// A static of this type in a command's .cpp registers it.
struct RegisterCommand {
  RegisterCommand(std::string name, int order, CommandFactory factory) {
    command_registry().push_back({std::move(name), order, std::move(factory)});
  }
};

}  // namespace pointcal::app
