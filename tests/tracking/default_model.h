// The shipped default model and the tracking rig, loaded once per test binary; shared by the
// tracking tests.
#pragma once

#include <filesystem>

#include "model/model_io.h"
#include "model/rig.h"

namespace mocap::testing {

inline const std::filesystem::path kSource(MOCAP_SOURCE_DIR);

inline const BodyModel& DefaultModel() {
  static const BodyModel model = ReadBodyModel(kSource / "data" / "models" / "default.mbm");
  return model;
}

inline const Rig& DefaultRig() {
  static const Rig rig(DefaultModel(), ReadRigConfig(kSource / "configs" / "rigs" / "cmu_mb.json"));
  return rig;
}

}  // namespace mocap::testing
