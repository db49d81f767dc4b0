#include "app/track_commands.h"

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "core/error.h"
#include "core/log.h"
#include "capture/frame_source.h"
#include "capture/sequence_silhouettes.h"
#include "model/rig.h"
#include "tracking/physics_options.h"
#include "tracking/track_live.h"
#include "tracking/track_sequence.h"

namespace mocap::app {

namespace fs = std::filesystem;

namespace {

std::atomic<bool> stop_tracking{false};

void StopTracking(int /*signal*/) { stop_tracking = true; }

// "x", "-y", "z", ... as a unit vector.
Eigen::Vector3d ParseUp(const std::string& text) {
  const bool negative = !text.empty() && text[0] == '-';
  const std::string axis = negative ? text.substr(1) : text;
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  if (axis == "x") up.x() = 1;
  else if (axis == "y") up.y() = 1;
  else if (axis == "z") up.z() = 1;
  else throw InputError("--up: expected x, y, z, -x, -y or -z, got '" + text + "'");
  return negative ? Eigen::Vector3d(-up) : up;
}

}  // namespace

CommandRunner DefineTrack(CLI::App* command) {
  struct Options {
    std::string sequence;
    std::string out;
    std::string model;
    std::string config;
    std::string rig;
    int first = 0;
    int frames = 0;
    std::string overlay;
    std::string masks;
    bool physics = false;
    std::string physics_config;
    bool physics_dynamics = false;
    std::string holdout;
    bool preload = false;
    std::vector<std::string> devices;
    std::vector<std::string> videos;
    std::string calibration;
    std::vector<std::string> camera_names;
    std::string backgrounds;
    int empty_frames = 30;
    std::string up = "z";
    std::string silhouette_config;
    V4L2Options capture;
  };
  auto options = std::make_shared<Options>();
  command->add_option("SEQ", options->sequence, "Sequence folder (calibration.toml, masks/<camera>/); or live with --device");
  command->add_option("--out", options->out, "Output folder: poses/<frame>.json and summary.json")->required();
  command->add_option("--model", options->model, "Body model file (default: the shipped model)");
  command->add_option("--config", options->config, "Tracker settings (default: configs/tracker.json)");
  command->add_option("--rig", options->rig, "Joint limits (default: configs/rigs/cmu_mb.json)");
  command->add_option("--first", options->first, "First frame")->capture_default_str();
  command->add_option("--frames", options->frames, "Number of frames (0: all)")->capture_default_str();
  command->add_option("--masks", options->masks, "Masks folder <masks>/<camera>/<frame>.png (default: SEQ/masks)");
  command->add_flag("--physics", options->physics,
                    "Add the physics prior: contacts from the motion, root residual, joint torques, no-slip");
  command->add_option("--physics-config", options->physics_config,
                      "Physics settings (default: configs/physics.json); implies --physics");
  command->add_flag("--physics-dynamics", options->physics_dynamics,
                    "Also write each frame's joint torques and contact forces; implies --physics");
  command->add_option("--holdout", options->holdout,
                      "A camera left out of the fit; the model's agreement with its silhouettes is reported");
  command->add_flag("--preload", options->preload,
                    "Read every frame's masks before tracking, so that the tracking stage is timed alone (holds them all "
                    "in memory: about 10 MB a frame for 4 cameras at 540x960)");
  command->add_option("--device", options->devices, "Live: a V4L2 device (repeat for each camera), e.g. /dev/video0");
  command->add_option("--video", options->videos,
                      "As live, from a recorded camera: a video file or image folder (repeat for each camera)");
  command->add_option("--calibration", options->calibration, "Live: the cameras' calibration.toml");
  command->add_option("--camera", options->camera_names,
                      "Live: the calibrated camera of each --device/--video, in order (default: the calibration's order)");
  command->add_option("--backgrounds", options->backgrounds,
                      "Live: folder of empty-scene plates <camera>.png, matched to the first frames' light (default: the "
                      "first --empty-frames frames)");
  command->add_option("--empty-frames", options->empty_frames, "Live: frames of the empty scene at the start")
      ->capture_default_str();
  command->add_option("--up", options->up, "Live: the world's up axis in the calibration (x, y, z, -x, -y, -z)")
      ->capture_default_str();
  command->add_option("--silhouette-config", options->silhouette_config,
                      "Live: silhouette settings (default: configs/silhouettes.json)");
  command->add_option("--width", options->capture.width, "Live: frame width (px)")->capture_default_str();
  command->add_option("--height", options->capture.height, "Live: frame height (px)")->capture_default_str();
  command->add_option("--fps", options->capture.fps, "Live: frame rate")->capture_default_str();
  command->add_option("--overlay", options->overlay, "Write a PNG per frame: silhouettes with the fitted model's outline");
  command->footer(
      "Fits the body model to every frame's silhouettes (masks/, or those of mocap silhouettes), finding the\n"
      "person on the first frame without an initial pose. The first window_frames frames (configs/tracker.json)\n"
      "are tracked from up to four headings (a quarter turn apart) and the best kept; bone lengths and shape\n"
      "are fitted over them, and\n"
      "they are written together; then one JSON per frame as it goes.\n"
      "With --physics each frame also has \"contacts\" (feet and hands, inferred from the motion with one frame\n"
      "of lag) and the fit includes the physics prior (tracking/physics_prior.h, weights in configs/physics.json).\n"
      "With --holdout CAM the fit uses the other cameras, and CAM's silhouettes measure it (fit.holdout per frame,\n"
      "\"holdout\" in summary.json). Bad input (a broken calibration section, a camera whose silhouettes disagree\n"
      "with the others', missing masks) is survived and listed in summary.json \"input_problems\".\n"
      "Live (--device, or --video for recorded cameras read the same way): silhouettes are made as frames arrive,\n"
      "against plates (--backgrounds) or the first --empty-frames frames of the empty scene; --frames or Ctrl-C\n"
      "stops, and every frame written stays. The fit keeps up with about 30 frames/s on 2 cores after the first\n"
      "window, which takes about 10 s (summary.json \"after_window\"), but a live run also makes the silhouettes\n"
      "and checks the fit, and is slower than the cameras: live devices drop the frames it cannot take, counted\n"
      "in summary.json \"reading\" (see the README).\n"
      "Example: mocap track out/walk_ring6 --out out/walk_ring6_track\n"
      "         mocap track out/walk_ring6 --out out/walk_ring6_physics --physics\n"
      "         mocap track data/pose2sim/balancing --masks out/balancing_masks --out out/balancing_track\n"
      "         mocap track data/pose2sim/balancing --masks out/balancing_masks --out out/holdout --holdout cam04\n"
      "         mocap track --device /dev/video0 --device /dev/video2 --calibration calib.toml --out out/live");
  return [options]() {
    if (options->first < 0 || options->frames < 0) throw InputError("--first and --frames must not be negative");
    const bool live = !options->devices.empty() || !options->videos.empty();
    if (live == !options->sequence.empty()) throw InputError("track: give a sequence folder SEQ, or --device/--video cameras");
    if (live && options->calibration.empty()) throw InputError("track: --device and --video need --calibration");
    if (live && (!options->holdout.empty() || !options->masks.empty() || options->first != 0 || options->preload)) {
      throw InputError("track: --holdout, --masks, --first and --preload are for a sequence folder");
    }
    const BodyModel model = LoadModel(options->model);
    const fs::path config = options->config.empty() ? fs::path(ConfigDir()) / "tracker.json" : fs::path(options->config);
    const TrackerOptions tracker_options = ReadTrackerOptions(config);
    const fs::path rig_path = options->rig.empty() ? fs::path(ConfigDir()) / "rigs" / "cmu_mb.json" : fs::path(options->rig);
    const Rig rig(model, ReadRigConfig(rig_path));
    std::optional<PhysicsOptions> physics;
    if (options->physics || !options->physics_config.empty() || options->physics_dynamics) {
      const fs::path physics_path =
          options->physics_config.empty() ? fs::path(ConfigDir()) / "physics.json" : fs::path(options->physics_config);
      physics = ReadPhysicsOptions(physics_path);
      physics->write_dynamics = physics->write_dynamics || options->physics_dynamics;
    }
    SequenceTrackStats stats;
    if (live) {
      const fs::path silhouette_path = options->silhouette_config.empty() ? fs::path(ConfigDir()) / "silhouettes.json"
                                                                          : fs::path(options->silhouette_config);
      const SequenceSilhouetteOptions silhouettes = ReadSilhouetteOptions(silhouette_path);
      if (!options->capture.Check()) throw InputError("track: invalid --width, --height or --fps (see above)");
      std::vector<std::unique_ptr<FrameSource>> sources;
      for (const std::string& device : options->devices) sources.push_back(OpenV4L2Device(device, options->capture));
      for (const std::string& video : options->videos) sources.push_back(OpenFrameSource(video, options->capture.fps));
      LiveTrackJob job;
      job.calibration = options->calibration;
      job.camera_names = options->camera_names;
      job.out = options->out;
      job.overlay_folder = options->overlay;
      job.backgrounds = options->backgrounds;
      job.empty_frames = options->empty_frames;
      job.max_frames = options->frames;
      job.world_up = ParseUp(options->up);
      job.physics = physics ? &*physics : nullptr;
      stop_tracking = false;
      job.stop = &stop_tracking;
      std::signal(SIGINT, StopTracking);
      stats = TrackLive(job, std::move(sources), model, rig, tracker_options, silhouettes.silhouette);
      std::signal(SIGINT, SIG_DFL);
    } else {
      TrackJob job;
      job.sequence = options->sequence;
      job.out = options->out;
      job.masks_dir = options->masks;
      job.overlay_folder = options->overlay;
      job.first_frame = options->first;
      job.max_frames = options->frames;
      job.holdout_camera = options->holdout;
      job.physics = physics ? &*physics : nullptr;
      job.preload = options->preload;
      stats = TrackSequence(job, model, rig, tracker_options);
    }
    std::printf("%s: %d frames tracked of %d (%d lost, %d without silhouette) in %.1f s\n", options->out.c_str(),
                stats.tracked, stats.frames, stats.lost, stats.without_silhouette, stats.seconds);
    if (stats.holdout_mean_iou >= 0) {
      std::printf("  held-out camera %s: silhouette IoU mean %.3f, median %.3f, lowest %.3f\n", options->holdout.c_str(),
                  stats.holdout_mean_iou, stats.holdout_median_iou, stats.holdout_min_iou);
    }
    if (stats.input_problems > 0) {
      std::printf("  %d input problems survived; see %s/summary.json \"input_problems\"\n", stats.input_problems,
                  options->out.c_str());
    }
    std::printf("  per frame: masks and distance transforms %.1f ms, solve %.1f ms, IoU check %.1f ms, write %.1f ms\n",
                stats.read_ms, stats.solve_ms, stats.iou_ms, stats.write_ms);
    if (stats.single_frames > 0) {
      std::printf("  tracked one by one (outside a window): %d frames, median solve %.1f ms, mean %.1f ms (%.2f frames/s); "
                  "end to end %.2f frames/s\n",
                  stats.single_frames, stats.single_solve_ms_median, stats.single_solve_ms_mean,
                  1000.0 / stats.single_solve_ms_mean, stats.frames / std::max(1e-9, stats.seconds));
    }
    return kExitOk;
  };
}

}  // namespace mocap::app
