// Camera calibration: mocap calibrate.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineCalibrate(CLI::App* command);

}  // namespace mocap::app
