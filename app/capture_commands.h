// Commands of the capture stage: silhouettes from a sequence's video, live recording.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineSilhouettes(CLI::App* command);
CommandRunner DefineRecord(CLI::App* command);

}  // namespace mocap::app
