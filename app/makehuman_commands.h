// Commands about the MakeHuman assets: makehuman-pack, makehuman-subject, synth-scans, retarget.
#pragma once

#include <string>

#include "app/command.h"

namespace mocap {
struct MakeHumanAttributes;
}

namespace mocap::app {

// Declares the MakeHuman subject options (--gender, --age, --muscle, --weight, --height,
// --proportions, --african, --asian, --caucasian) on `command`, each help text after `prefix`.
// The ethnic mix starts at MakeHuman's own default, a third each: the young average
// gender targets are empty, so with no ethnic target (all 0, the base mesh's form) --gender
// would change nothing.
void AddMakeHumanSubjectOptions(CLI::App* command, MakeHumanAttributes* attributes, const std::string& prefix = "");

CommandRunner DefineMakeHumanPack(CLI::App* command);
CommandRunner DefineMakeHumanSubject(CLI::App* command);
CommandRunner DefineSynthScans(CLI::App* command);
CommandRunner DefineRetarget(CLI::App* command);

}  // namespace mocap::app
