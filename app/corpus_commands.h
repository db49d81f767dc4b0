// Commands about registered-scan corpora: scan-sheet.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineScanSheet(CLI::App* command);

}  // namespace mocap::app
