// `mocap export-mjcf`: a subject's articulated body (bones, joints, masses and inertias from the
// model's mesh) as a MuJoCo MJCF file. `mocap refine`: a track refined with the physics prior
// over a sliding window.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineExportMjcf(CLI::App* command);
CommandRunner DefineRefine(CLI::App* command);

}  // namespace mocap::app
