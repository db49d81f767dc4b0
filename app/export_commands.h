// `mocap export`, `mocap overlay` and `mocap plot`: a track (or a ground-truth sequence) as BVH,
// glTF binary, TRC or an analysis JSON; overlay videos over the sequence; plots over time.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineExport(CLI::App* command);
CommandRunner DefineOverlay(CLI::App* command);
CommandRunner DefinePlot(CLI::App* command);

}  // namespace mocap::app
