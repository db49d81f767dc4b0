#include "app/calib_commands.h"

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "capture/calibration_import.h"
#include "core/calibration.h"
#include "core/error.h"

namespace mocap::app {

namespace fs = std::filesystem;

namespace {

// Parses "WIDTHxHEIGHT" (pixels) of option `option`.
void ParseImageSize(const std::string& text, const std::string& option, int* width_px,
                    int* height_px) {
  int width = 0;
  int height = 0;
  char trailing = '\0';
  if (std::sscanf(text.c_str(), "%dx%d%c", &width, &height, &trailing) != 2 || width <= 0 ||
      height <= 0) {
    throw InputError(option + ": expected WIDTHxHEIGHT in pixels (e.g. 1920x1080), got \"" +
                     text + "\"");
  }
  *width_px = width;
  *height_px = height;
}

// One line per camera: section, name, size, focal length and where it stands in the world.
void PrintCameras(const Calibration& calibration) {
  for (size_t i = 0; i < calibration.cameras.size(); ++i) {
    const Camera& camera = calibration.cameras[i];
    char section[32];
    std::snprintf(section, sizeof(section), "cam_%02zu", i + 1);
    const Eigen::Vector3d centre_in_world_m = camera.cam_from_world.Inverse().translation;
    std::printf("  [%s] %-12s %dx%d px, f %.1f px, centre (%.3f, %.3f, %.3f) m\n",
                camera.section.empty() ? section : camera.section.c_str(), camera.name.c_str(),
                camera.intrinsics.width_px, camera.intrinsics.height_px, camera.intrinsics.fx,
                centre_in_world_m.x(), centre_in_world_m.y(), centre_in_world_m.z());
  }
}

CommandRunner DefineCalibConvert(CLI::App* command) {
  struct Options {
    std::string in;
    std::string out;
    bool force = false;
    std::string image_size;
    bool plain_distortion = false;
  };
  auto options = std::make_shared<Options>();
  command->add_option("IN", options->in,
                      "EasyMocap folder (intri.yml + extri.yml) or either file, Qualisys .qca.txt, "
                      "or calibration.toml")
      ->required();
  command->add_option("OUT", options->out, "calibration.toml to write")->required();
  command->add_flag("--force", options->force, "Replace an existing OUT");
  command->add_option("--image-size", options->image_size,
                      "EasyMocap: WIDTHxHEIGHT for cameras without W_/H_ in intri.yml");
  command->add_flag("--plain-distortion", options->plain_distortion,
                    "Qualisys: distortion coefficients are plain, not in 1/64 units (QTM's own "
                    "export; Pose2Sim-made files need the default)");
  command->footer(
      "Converts a calibration made by another tool to calibration.toml (DESIGN.md). The format\n"
      "follows from IN: a folder or intri.yml/extri.yml is EasyMocap, .qca.txt is Qualisys.\n"
      "OUT is written atomically, and only when all of IN is valid.\n"
      "Example: mocap calib convert data/pose2sim/calibration/Calib.qca.txt out/calibration.toml");
  return [options]() {
    CalibrationImportOptions import_options;
    if (!options->image_size.empty()) {
      ParseImageSize(options->image_size, "--image-size",
                     &import_options.easymocap.width_px_when_missing,
                     &import_options.easymocap.height_px_when_missing);
    }
    import_options.qualisys.distortion_in_sub_pixel_units = !options->plain_distortion;
    if (fs::exists(options->out) && !options->force) {
      throw InputError(options->out + ": exists; pass --force to replace it");
    }
    const Calibration calibration = ImportCalibration(options->in, import_options);
    WriteCalibrationToml(calibration, options->out);
    std::printf("wrote %s: %zu cameras\n", options->out.c_str(), calibration.cameras.size());
    PrintCameras(calibration);
    return kExitOk;
  };
}

}  // namespace

CommandRunner DefineCalib(CLI::App* command) {
  command->require_subcommand(1);
  auto runner = std::make_shared<CommandRunner>();
  CLI::App* convert = command->add_subcommand(
      "convert", "Convert an EasyMocap or Qualisys calibration to calibration.toml");
  const CommandRunner run_convert = DefineCalibConvert(convert);
  convert->callback([runner, run_convert]() { *runner = run_convert; });
  command->footer(
      "Example: mocap calib convert data/pose2sim/calibration/Calib.qca.txt out/calibration.toml");
  return [runner]() { return (*runner)(); };
}

}  // namespace mocap::app
