// Commands about the MakeHuman assets: makehuman-pack, makehuman-subject, synth-scans, retarget.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineMakeHumanPack(CLI::App* command);
CommandRunner DefineMakeHumanSubject(CLI::App* command);
CommandRunner DefineSynthScans(CLI::App* command);
CommandRunner DefineRetarget(CLI::App* command);

}  // namespace mocap::app
