// Commands that learn and apply the body model: learn, fit-scan.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineLearn(CLI::App* command);
CommandRunner DefineFitScan(CLI::App* command);

}  // namespace mocap::app
