// `mocap export-mjcf`: a subject's articulated body (bones, joints, masses and inertias from the
// model's mesh) as a MuJoCo MJCF file.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineExportMjcf(CLI::App* command);

}  // namespace mocap::app
