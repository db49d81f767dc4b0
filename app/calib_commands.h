// Commands about calibrations made by other tools: mocap calib convert, mocap calib check.
#pragma once

#include "app/command.h"

namespace mocap::app {

// `mocap calib <subcommand>`: convert (EasyMocap / Qualisys / toml -> calibration.toml) and check
// (cameras vs. a sequence's videos: names and image sizes).
CommandRunner DefineCalib(CLI::App* command);

}  // namespace mocap::app
