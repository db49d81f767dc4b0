#include "app/capture_commands.h"

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "capture/contact_sheet.h"
#include "capture/image_util.h"
#include "capture/recording.h"
#include "capture/sequence.h"
#include "capture/sequence_silhouettes.h"
#include "core/calibration.h"
#include "core/error.h"
#include "core/file_util.h"

namespace mocap::app {

namespace fs = std::filesystem;

CommandRunner DefineSilhouettes(CLI::App* command) {
  struct Options {
    std::string sequence;
    std::string out;
    std::string config;
    std::string method;
    std::string sheet;
    int first = 0;
    int frames = 0;
    double working_scale = 0;
    bool force = false;
  };
  auto options = std::make_shared<Options>();
  command->add_option("SEQ", options->sequence, "Sequence folder (calibration.toml, videos/ or images/)")->required();
  command->add_option("--out", options->out,
                      "Masks folder, <out>/<camera>/<frame>.png (default: SEQ/masks, only when it does not exist)");
  command->add_option("--config", options->config, "Silhouette settings (default: configs/silhouettes.json)");
  command->add_option("--method", options->method, "colour (ours) or mog2 (OpenCV's, the baseline); overrides the config");
  command->add_option("--sheet", options->sheet, "Contact sheet PNG (default: <out>/contact_sheet.png)");
  command->add_option("--first", options->first, "First frame")->capture_default_str();
  command->add_option("--frames", options->frames, "Number of frames (0: all)")->capture_default_str();
  command->add_option("--working-scale", options->working_scale,
                      "Make the masks at this fraction of the image size (overrides the config; 0.5 for 1080x1920 video)");
  command->add_flag("--force", options->force, "Write into an existing masks folder");
  command->footer(
      "Separates the person from the background in every camera: background models from the\n"
      "plates in background/ and from the sequence itself, a brightness/chromaticity test that\n"
      "keeps shadows out, clean-up, and components outside the person's region (from the\n"
      "calibration) rejected. Prints per camera the foreground share and, when the sequence has\n"
      "its own masks/ (rendered sequences), their IoU with the new masks; and the time per frame.\n"
      "Example: mocap silhouettes data/pose2sim/balancing --out out/balancing_masks");
  return [options]() {
    const fs::path sequence = options->sequence;
    const fs::path config = options->config.empty() ? fs::path(ConfigDir()) / "silhouettes.json" : fs::path(options->config);
    SequenceSilhouetteOptions silhouette_options = ReadSilhouetteOptions(config);
    if (!options->method.empty()) silhouette_options.method = ParseSilhouetteMethod(options->method, "--method");
    if (options->first < 0 || options->frames < 0) throw InputError("--first and --frames must not be negative");
    if (options->working_scale != 0) {
      silhouette_options.silhouette.working_scale = options->working_scale;
      if (!silhouette_options.Check()) throw InputError("--working-scale must be in (0, 1]");
    }
    silhouette_options.first_frame = options->first;
    silhouette_options.frame_count = options->frames;
    const fs::path out = options->out.empty() ? sequence / "masks" : fs::path(options->out);
    if (fs::exists(out) && !options->force) {
      throw InputError(out.string() + ": already exists (masks of the sequence itself are never replaced; use --out, or --force)");
    }
    const fs::path reference = fs::exists(sequence / "masks") && fs::absolute(out) != fs::absolute(sequence / "masks")
                                   ? sequence / "masks"
                                   : fs::path();
    const SequenceSilhouetteStats stats = ExtractSequenceSilhouettes(sequence, silhouette_options, out, reference);
    std::printf("%s: %d frames, %zu cameras, masks in %s\n", sequence.string().c_str(), stats.frames, stats.cameras.size(),
                out.string().c_str());
    for (const CameraSilhouetteStats& camera : stats.cameras) {
      std::printf("  %-10s background %-14s foreground %5.1f%%  masks %d  missing %d", camera.name.c_str(),
                  camera.background.c_str(), 100 * camera.foreground_fraction, camera.frames, camera.frames_missing);
      if (camera.iou_frames > 0) std::printf("  IoU %.4f", camera.mean_iou);
      std::printf("\n");
    }
    if (!reference.empty()) std::printf("  mean IoU against %s: %.4f\n", reference.string().c_str(), stats.mean_iou);
    std::printf("  per frame (medians): decoding %.1f ms, silhouettes %.1f ms (all cameras); "
                "background models %.1f s; total %.1f s\n",
                stats.read_ms_per_frame, stats.silhouette_ms_per_frame, stats.background_seconds, stats.total_seconds);
    // The contact sheet: first, middle and last frame of every camera with the mask outline.
    if (stats.frames > 0) {
      std::vector<std::string> cameras;
      for (const CameraSilhouetteStats& camera : stats.cameras) cameras.push_back(camera.name);
      const int first = options->first;
      const int last = first + stats.frames - 1;
      const fs::path sheet = options->sheet.empty() ? out / "contact_sheet.png" : fs::path(options->sheet);
      WritePng(SequenceContactSheet(sequence, cameras, {first, (first + last) / 2, last}, 360, out), sheet);
      std::printf("  contact sheet: %s\n", sheet.string().c_str());
    }
    return kExitOk;
  };
}

}  // namespace mocap::app

namespace mocap::app {

namespace {

std::atomic<bool> stop_recording{false};

void StopRecording(int /*signal*/) { stop_recording = true; }

}  // namespace

CommandRunner DefineRecord(CLI::App* command) {
  struct Options {
    std::vector<std::string> devices;
    std::string out;
    std::string calibration;
    RecordOptions record;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--device", options->devices, "A V4L2 device (repeat for each camera), e.g. /dev/video0")->required();
  command->add_option("--out", options->out, "Sequence folder to create")->required();
  command->add_option("--calibration", options->calibration, "calibration.toml to copy into the sequence");
  command->add_option("--width", options->record.capture.width, "Frame width (px)")->capture_default_str();
  command->add_option("--height", options->record.capture.height, "Frame height (px)")->capture_default_str();
  command->add_option("--fps", options->record.capture.fps, "Frame rate")->capture_default_str();
  command->add_option("--frames", options->record.frames, "Stop after this many frames (0: at Ctrl-C)")->capture_default_str();
  command->add_option("--seconds", options->record.seconds, "Stop after this many seconds (0: at Ctrl-C)")->capture_default_str();
  command->footer(
      "Records synchronised cameras (frames grouped by capture time; drops counted) into a sequence\n"
      "folder: videos/camNN.avi (MJPG), timestamps/camNN.csv, sequence.json, record.json.\n"
      "Ctrl-C stops cleanly; what was recorded stays.\n"
      "Example: mocap record --device /dev/video0 --device /dev/video2 --out out/session1 --seconds 10");
  return [options]() {
    if (options->record.frames < 0 || options->record.seconds < 0) throw InputError("--frames and --seconds must not be negative");
    if (!options->calibration.empty()) ReadCalibrationToml(options->calibration);  // reject a bad file before recording
    std::vector<std::unique_ptr<FrameSource>> sources;
    for (const std::string& device : options->devices) sources.push_back(OpenV4L2Device(device, options->record.capture));
    stop_recording = false;
    std::signal(SIGINT, StopRecording);
    const RecordStats stats = RecordSequence(std::move(sources), options->record, options->out, stop_recording);
    std::signal(SIGINT, SIG_DFL);
    if (!options->calibration.empty()) fs::copy_file(options->calibration, fs::path(options->out) / "calibration.toml");
    std::printf("%s: %d frame groups in %.1f s\n", options->out.c_str(), stats.groups, stats.seconds);
    for (const CameraReadStats& camera : stats.cameras) {
      std::printf("  %s: %d frames, %d dropped, missing from %d groups%s%s\n", camera.name.c_str(), camera.frames_read,
                  camera.frames_dropped, camera.groups_missing, camera.end_reason.empty() ? "" : "; ",
                  camera.end_reason.c_str());
    }
    return kExitOk;
  };
}

}  // namespace mocap::app
