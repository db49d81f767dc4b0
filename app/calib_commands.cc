#include "app/calib_commands.h"

#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "capture/calibration_check.h"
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
    bool pose2sim_distortion = false;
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
  command->add_flag("--pose2sim-distortion", options->pose2sim_distortion,
                    "Qualisys: divide the distortion coefficients by 64 as Pose2Sim does (reproduces "
                    "its calibration.toml; the plain coefficients fit the real lenses)");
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
    import_options.qualisys.distortion_in_sub_pixel_units = options->pose2sim_distortion;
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

CommandRunner DefineCalibCheck(CLI::App* command) {
  struct Options {
    std::string calibration;
    std::string sequence;
    std::string write;
    bool force = false;
  };
  auto options = std::make_shared<Options>();
  command->add_option("CALIBRATION", options->calibration,
                      "Calibration in any format calib convert reads")
      ->required();
  command->add_option("SEQUENCE", options->sequence,
                      "Sequence folder with videos/<camera>.<ext> or images/<camera>/")
      ->required();
  command->add_option("--write", options->write,
                      "Write the calibration with the image-size decisions applied (atomic)");
  command->add_flag("--force", options->force, "Replace an existing --write file");
  command->footer(
      "Matches the calibration's cameras to the sequence's videos (by name, by name without\n"
      "'_', or by sorted order with a warning), reports cameras without a video and videos\n"
      "without a camera, and compares calibrated and decoded image sizes. A video that differs\n"
      "by less than a 16 px macroblock is the calibrated image cut or padded at the right/bottom\n"
      "by the encoder (same pixels, new size); other differences are reported and left alone.\n"
      "Exit code 1 when something is unmatched or unresolved.\n"
      "Example: mocap calib check data/pose2sim/calibration/Calib_qualisys.toml \\\n"
      "             ../shared/data/pose2sim/balancing --write out/balancing/calibration.toml");
  return [options]() {
    if (!options->write.empty() && fs::exists(options->write) && !options->force) {
      throw InputError(options->write + ": exists; pass --force to replace it");
    }
    const Calibration calibration = ImportCalibration(options->calibration);
    const CameraSourceMatch match = MatchCamerasToVideos(calibration, options->sequence);
    std::map<std::string, ImageSize> actual_by_camera;
    for (const CameraSource& source : match.matched) {
      actual_by_camera[source.camera] = SourceImageSize(source.path);
      std::printf("  %-12s <- %s (%dx%d)\n", source.camera.c_str(), source.path.string().c_str(),
                  actual_by_camera[source.camera].width_px,
                  actual_by_camera[source.camera].height_px);
    }
    for (const std::string& camera : match.cameras_without_source) {
      std::printf("  camera %s: no video or image folder\n", camera.c_str());
    }
    for (const std::string& source : match.sources_without_camera) {
      std::printf("  video %s: no camera in the calibration\n", source.c_str());
    }
    const std::vector<ImageSizeMismatch> mismatches =
        CheckImageSizes(calibration, actual_by_camera);
    bool unresolved = false;
    for (const ImageSizeMismatch& mismatch : mismatches) {
      std::printf("  %s\n", mismatch.explanation.c_str());
      unresolved |= mismatch.decision == ImageSizeDecision::kUnresolved;
    }
    if (!options->write.empty()) {
      WriteCalibrationToml(ApplyImageSizeDecisions(calibration, mismatches), options->write);
      std::printf("wrote %s\n", options->write.c_str());
    }
    const bool complete = match.cameras_without_source.empty() &&
                          match.sources_without_camera.empty() && !unresolved;
    return complete ? kExitOk : kExitFailure;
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
  CLI::App* check = command->add_subcommand(
      "check", "Match a calibration's cameras to a sequence's videos and check image sizes");
  const CommandRunner run_check = DefineCalibCheck(check);
  check->callback([runner, run_check]() { *runner = run_check; });
  command->footer(
      "Example: mocap calib convert data/pose2sim/calibration/Calib.qca.txt out/calibration.toml\n"
      "         mocap calib check out/calibration.toml ../shared/data/pose2sim/balancing");
  return [runner]() { return (*runner)(); };
}

}  // namespace mocap::app
