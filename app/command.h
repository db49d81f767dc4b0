// The command table of the `mocap` binary. Each command is a thin function: it declares its
// options on a CLI11 subcommand and returns the runner that checks them, does the work through
// the libraries and returns the exit code. No algorithm code lives in app/.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace mocap::app {

// Runs a parsed command; returns the process exit code.
using CommandRunner = std::function<int()>;

struct Command {
  // The word after `mocap`.
  std::string name;
  // One line for `mocap --help`.
  std::string summary;
  // Declares the options on `subcommand` (with an example in its footer) and returns the runner.
  std::function<CommandRunner(CLI::App* subcommand)> define;
};

// Every command, in the order `mocap --help` lists them.
const std::vector<Command>& Commands();

// Exit codes shared by all commands.
constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;    // the work failed
constexpr int kExitBadInput = 2;   // bad arguments or input files

// The folder of shipped assets (data/) and of configs (configs/): the source tree's, unless
// MOCAP_DATA_DIR / MOCAP_CONFIG_DIR are set in the environment.
std::string DataDir();
std::string ConfigDir();

}  // namespace mocap::app

namespace mocap {
class BodyModel;
}

namespace mocap::app {

// The model a command uses: the named file, else the shipped default (data/models/default.mbm).
// Throws InputError when the file is missing or malformed.
BodyModel LoadModel(const std::string& path);

}  // namespace mocap::app
