// The tracking command: track.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineTrack(CLI::App* command);

}  // namespace mocap::app
