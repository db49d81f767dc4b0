#include <cstdlib>
#include <filesystem>

#include "app/calib_commands.h"
#include "app/capture_commands.h"
#include "app/calibrate_commands.h"
#include "app/command.h"
#include "app/corpus_commands.h"
#include "app/export_commands.h"
#include "app/learn_commands.h"
#include "app/makehuman_commands.h"
#include "app/model_commands.h"
#include "app/physics_commands.h"
#include "app/render_commands.h"
#include "app/track_commands.h"
#include "core/error.h"
#include "model/model_io.h"

namespace mocap::app {

const std::vector<Command>& Commands() {
  static const std::vector<Command> commands = {
      {"demo", "Run the main job on the shipped default data", DefineDemo},
      {"synth-model", "Write a procedural body model (for tests and trials)", DefineSynthModel},
      {"model-info", "Check a body model file and print what it holds", DefineModelInfo},
      {"pose-mesh", "Write the mesh of a model in a pose read from a frame JSON file",
       DefinePoseMesh},
      {"makehuman-pack", "Pack the MakeHuman assets into the project's compact form",
       DefineMakeHumanPack},
      {"makehuman-subject", "Write a MakeHuman subject's body from its attributes",
       DefineMakeHumanSubject},
      {"synth-scans", "Write a registered-scan corpus of MakeHuman subjects in many poses",
       DefineSynthScans},
      {"scan-sheet", "Render a contact sheet of a scan corpus", DefineScanSheet},
      {"learn", "Learn the body model from a registered-scan corpus", DefineLearn},
      {"fit-scan", "Fit a learned model's bone lengths, shape and pose to one scan", DefineFitScan},
      {"retarget", "Retarget a BVH clip onto a MakeHuman subject, one frame JSON per frame",
       DefineRetarget},
      {"render", "Render a synthetic multi-view sequence with ground truth", DefineRender},
      {"silhouettes", "Make a sequence's silhouettes (masks) from its video, with a contact sheet",
       DefineSilhouettes},
      {"record", "Record live V4L2 cameras into a sequence folder", DefineRecord},
      {"calib", "Calibrations: convert to calibration.toml, check against videos", DefineCalib},
      {"calibrate", "Calibrate cameras from board images: intrinsics, extrinsics, world frame, checks",
       DefineCalibrate},
      {"track", "Track a sequence: pose from multi-view silhouettes", DefineTrack},
      {"eval", "Score a track against a sequence's ground truth", DefineEval},
      {"export", "Write a track (or ground truth) as BVH, glTF binary, TRC or analysis JSON", DefineExport},
      {"overlay", "Videos of a track drawn over its sequence, per camera and as a mosaic", DefineOverlay},
      {"plot", "Plots of a track: joint angles, bone lengths, fit quality", DefinePlot},
      {"export-mjcf", "Write a subject's articulated body (masses from its mesh) as a MuJoCo MJCF model",
       DefineExportMjcf},
      {"refine", "Refine a track with the physics prior over a sliding window of frames", DefineRefine},
  };
  return commands;
}

std::string DataDir() {
  const char* path = std::getenv("MOCAP_DATA_DIR");
  return path != nullptr ? path : MOCAP_DEFAULT_DATA_DIR;
}

BodyModel LoadModel(const std::string& path) {
  if (!path.empty()) return ReadBodyModel(path);
  const std::filesystem::path shipped = std::filesystem::path(DataDir()) / "models" / "default.mbm";
  if (!std::filesystem::exists(shipped)) {
    throw InputError("no model named and the shipped default " + shipped.string() +
                     " is missing (scripts/learn_default_model.sh makes it)");
  }
  return ReadBodyModel(shipped);
}

std::string ConfigDir() {
  const char* path = std::getenv("MOCAP_CONFIG_DIR");
  return path != nullptr ? path : MOCAP_DEFAULT_CONFIG_DIR;
}

}  // namespace mocap::app
