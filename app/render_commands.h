// Commands about synthetic sequences and scoring: render, eval.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineRender(CLI::App* command);
CommandRunner DefineEval(CLI::App* command);

}  // namespace mocap::app
