// Commands about calibrations made by other tools: mocap calib convert (and check).
#pragma once

#include "app/command.h"

namespace mocap::app {

// `mocap calib <subcommand>`: convert (EasyMocap / Qualisys / toml -> calibration.toml).
CommandRunner DefineCalib(CLI::App* command);

}  // namespace mocap::app
