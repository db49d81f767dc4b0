// Commands about the MakeHuman assets: makehuman-pack, makehuman-subject.
#pragma once

#include "app/command.h"

namespace mocap::app {

CommandRunner DefineMakeHumanPack(CLI::App* command);
CommandRunner DefineMakeHumanSubject(CLI::App* command);

}  // namespace mocap::app
