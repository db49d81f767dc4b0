// mocap: markerless motion capture from multi-view video. One binary, one command table.
#include <exception>
#include <iostream>

#include "app/command.h"
#include "core/error.h"
#include "core/log.h"

#ifndef MOCAP_VERSION
#define MOCAP_VERSION "unknown"
#endif

int main(int argc, char** argv) {
  using namespace mocap::app;
  CLI::App cli("mocap: markerless motion capture with a learned body model and a physics prior",
               "mocap");
  cli.set_version_flag("--version", std::string("mocap ") + MOCAP_VERSION);
  int verbosity = 0;
  cli.add_flag("-v,--verbose", verbosity, "More log output (-vv for trace)");
  bool quiet = false;
  cli.add_flag("-q,--quiet", quiet, "Errors only");
  cli.require_subcommand(1);
  cli.footer("Run `mocap <command> --help` for a command's options and an example.");

  CommandRunner runner;
  for (const Command& command : Commands()) {
    CLI::App* subcommand = cli.add_subcommand(command.name, command.summary);
    CommandRunner run = command.define(subcommand);
    subcommand->callback([&runner, run]() { runner = run; });
  }
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int code = cli.exit(error);
    return code == 0 ? kExitOk : kExitBadInput;
  }
  mocap::SetupLogging(quiet ? -1 : verbosity);
  try {
    return runner();
  } catch (const mocap::InputError& error) {
    spdlog::error("{}", error.what());
    return kExitBadInput;
  } catch (const std::invalid_argument& error) {
    spdlog::error("invalid argument: {}", error.what());
    return kExitBadInput;
  } catch (const std::exception& error) {
    spdlog::error("failed: {}", error.what());
    return kExitFailure;
  }
}
