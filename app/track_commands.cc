#include "app/track_commands.h"

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "core/error.h"
#include "core/log.h"
#include "model/rig.h"
#include "tracking/physics_options.h"
#include "tracking/track_sequence.h"

namespace mocap::app {

namespace fs = std::filesystem;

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
  };
  auto options = std::make_shared<Options>();
  command->add_option("SEQ", options->sequence, "Sequence folder (calibration.toml, masks/<camera>/)")->required();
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
  command->add_option("--overlay", options->overlay, "Write a PNG per frame: silhouettes with the fitted model's outline");
  command->footer(
      "Fits the body model to every frame's silhouettes (masks/, or those of mocap silhouettes), finding the\n"
      "person on the first frame without an initial pose. The first window_frames frames (configs/tracker.json)\n"
      "are tracked from two headings and the better kept; bone lengths and shape are fitted over them, and\n"
      "they are written together; then one JSON per frame as it goes.\n"
      "With --physics each frame also has \"contacts\" (feet and hands, inferred from the motion with one frame\n"
      "of lag) and the fit includes the physics prior (tracking/physics_prior.h, weights in configs/physics.json).\n"
      "With --holdout CAM the fit uses the other cameras, and CAM's silhouettes measure it (fit.holdout per frame,\n"
      "\"holdout\" in summary.json). Bad input (a broken calibration section, a camera whose silhouettes disagree\n"
      "with the others', missing masks) is survived and listed in summary.json \"input_problems\".\n"
      "Not yet: live cameras (--device); the speed target (see the README).\n"
      "Example: mocap track out/walk_ring6 --out out/walk_ring6_track\n"
      "         mocap track out/walk_ring6 --out out/walk_ring6_physics --physics\n"
      "         mocap track data/pose2sim/balancing --masks out/balancing_masks --out out/balancing_track\n"
      "         mocap track data/pose2sim/balancing --masks out/balancing_masks --out out/holdout --holdout cam04");
  return [options]() {
    if (options->first < 0 || options->frames < 0) throw InputError("--first and --frames must not be negative");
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
    TrackJob job;
    job.sequence = options->sequence;
    job.out = options->out;
    job.masks_dir = options->masks;
    job.overlay_folder = options->overlay;
    job.first_frame = options->first;
    job.max_frames = options->frames;
    job.holdout_camera = options->holdout;
    job.physics = physics ? &*physics : nullptr;
    const SequenceTrackStats stats = TrackSequence(job, model, rig, tracker_options);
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
    return kExitOk;
  };
}

}  // namespace mocap::app
