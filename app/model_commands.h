// Commands about the body model: demo, synth-model, model-info, pose-mesh.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineDemo(CLI::App* command);
CommandRunner DefineSynthModel(CLI::App* command);
CommandRunner DefineModelInfo(CLI::App* command);
CommandRunner DefinePoseMesh(CLI::App* command);

}  // namespace mocap::app
