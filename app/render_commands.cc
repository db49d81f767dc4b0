#include "app/render_commands.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "app/makehuman_commands.h"
#include "capture/camera_rig.h"
#include "capture/contact_sheet.h"
#include "capture/image_util.h"
#include "capture/plot.h"
#include "capture/sequence.h"
#include "capture/sequence_render.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "model/makehuman_assets.h"
#include "model/makehuman_subject.h"
#include "model/model_io.h"
#include "model/pose_io.h"
#include "model/retarget.h"
#include "tracking/evaluation.h"
#include "tracking/track_plots.h"

namespace mocap::app {

namespace fs = std::filesystem;

CommandRunner DefineRender(CLI::App* command) {
  struct Options {
    std::string out;
    bool force = false;
    std::string clip;
    std::string body = "model";
    std::string model;
    std::string body_json;
    MakeHumanAttributes attributes;
    std::string calibration;
    double scale = 1;
    RingRigOptions ring;
    bool use_ring = false;
    int first = 0;
    int frames = 0;
    bool images = false;
    std::string sheet;
    SequenceRenderOptions render;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--out", options->out, "Sequence folder to write")->required();
  command->add_flag("--force", options->force, "Replace an existing sequence folder");
  command->add_option("--clip", options->clip, "BVH motion (default: data/motion/cmu/12_03_walk.bvh)");
  command->add_option("--body", options->body, "model: the learned model (with --model, --body-json); "
                                               "makehuman: a MakeHuman subject (with the attribute options)")
      ->capture_default_str();
  command->add_option("--model", options->model, "Body model file (default: the shipped model)");
  command->add_option("--body-json", options->body_json,
                      "Bone lengths and shape from a JSON file (fit-scan --json, or a tracker frame)");
  AddMakeHumanSubjectOptions(command, &options->attributes, "MakeHuman: ");
  command->add_option("--calibration", options->calibration,
                      "Camera rig from a calibration.toml (default: a ring, see --ring)");
  command->add_option("--scale", options->scale, "Scale the calibration's images by this factor")->capture_default_str();
  command->add_option("--ring", options->ring.num_cameras, "Ring rig: number of cameras")->capture_default_str();
  command->add_option("--radius", options->ring.radius_m, "Ring rig: radius (m)")->capture_default_str();
  command->add_option("--camera-height", options->ring.camera_height_m, "Ring rig: camera height (m)")
      ->capture_default_str();
  command->add_option("--image-width", options->ring.width_px, "Ring rig: image width (px)")->capture_default_str();
  command->add_option("--image-height", options->ring.height_px, "Ring rig: image height (px)")->capture_default_str();
  command->add_option("--fov", options->ring.horizontal_fov_deg, "Ring rig: horizontal field of view (deg)")
      ->capture_default_str();
  command->add_option("--fps", options->render.fps, "Frame rate")->capture_default_str();
  command->add_option("--first", options->first, "First frame of the clip (at --fps)")->capture_default_str();
  command->add_option("--frames", options->frames, "Number of frames (0: to the end of the clip)")->capture_default_str();
  command->add_option("--mask-noise", options->render.mask_noise_level,
                      "Mask noise level: 0 exact, 1 mild, 2 typical, 3 poor segmentation")
      ->capture_default_str();
  command->add_option("--sensor-noise", options->render.sensor_noise, "Pixel noise sigma (8-bit units)")
      ->capture_default_str();
  command->add_flag("--images", options->images, "Write PNG images per camera instead of MJPG videos");
  command->add_option("--seed", options->render.seed, "Seed of the background, noise and blobs")->capture_default_str();
  command->add_option("--threads", options->render.threads, "Worker threads (0: all cores)")->capture_default_str();
  command->add_option("--sheet", options->sheet,
                      "Also write a contact sheet PNG: first, middle and last frame of every camera, read back "
                      "from the written files, with the mask outline");
  command->footer(
      "Renders a body in a motion through a camera rig as a sequence folder (DESIGN.md layout):\n"
      "colour video per camera, masks, background plates, calibration, sequence.json, and\n"
      "groundtruth/joints.json (cmu_mb joints, bone lengths, per-foot contacts).\n"
      "Example: mocap render --out out/walk_ring6 --ring 6 --frames 60\n"
      "         mocap render --out out/walk_p2s --calibration data/pose2sim/calibration/Calib_qualisys.toml \\\n"
      "             --scale 0.5 --body makehuman --gender 0 --mask-noise 2");
  return [options]() {
    if (options->body != "model" && options->body != "makehuman") {
      throw InputError("--body: unknown value \"" + options->body + "\", expected model or makehuman");
    }
    if (options->first < 0 || options->frames < 0) throw InputError("--first and --frames must not be negative");
    options->render.video = !options->images;
    if (!options->render.Check()) throw InputError("render: invalid options (see above)");

    // The body.
    BodyModel model = [&]() {
      if (options->body == "model") return LoadModel(options->model);
      if (!options->attributes.Check()) throw InputError("render: invalid MakeHuman attributes (see above)");
      const MakeHumanAssets assets = MakeHumanAssets::ReadPack(ShippedMakeHumanPack(DataDir()));
      return MakeHumanSubjectModel(assets, assets.ShapedVertices(options->attributes), "MakeHuman subject");
    }();
    BodyShape shape = BodyShape::Mean(model);
    if (!options->body_json.empty()) {
      if (options->body != "model") throw InputError("--body-json applies to --body model only");
      shape = ReadFramePose(model, options->body_json).shape;
    }

    // The rig, and where the person goes in it.
    Calibration calibration;
    Eigen::Vector2d centre_xy = Eigen::Vector2d::Zero();
    if (!options->calibration.empty()) {
      calibration = ScaleCalibration(ReadCalibrationToml(options->calibration), options->scale);
      centre_xy = RigFocus(calibration).head<2>();
    } else {
      if (!options->ring.Check()) throw InputError("render: invalid ring rig (see above)");
      calibration = RingRig(options->ring);
    }

    // The motion.
    const std::string clip_path =
        options->clip.empty() ? (fs::path(DataDir()) / "motion" / "cmu" / "12_03_walk.bvh").string() : options->clip;
    RetargetedClip clip = RetargetClipFile(clip_path, model, shape, options->render.fps);
    const int available = static_cast<int>(clip.poses.size()) - options->first;
    if (available <= 0) {
      throw InputError("--first " + std::to_string(options->first) + ": the clip has " +
                       std::to_string(clip.poses.size()) + " frames at " + std::to_string(options->render.fps) + " fps");
    }
    const int count = options->frames > 0 ? std::min(options->frames, available) : available;
    std::vector<Pose> poses(clip.poses.begin() + options->first, clip.poses.begin() + options->first + count);
    CentreMotion(centre_xy, &poses);

    options->render.foot_floor_m = {clip.feet.left.floor_m, clip.feet.right.floor_m};
    options->render.description = "mocap render: " + fs::path(clip_path).filename().string() + " on " + model.Name() +
                                  (options->calibration.empty() ? ", ring of " + std::to_string(options->ring.num_cameras)
                                                                : ", rig " + options->calibration) +
                                  ", mask noise " + std::to_string(options->render.mask_noise_level);
    const SequenceRenderStats stats =
        RenderSequence(model, shape, poses, calibration, options->render, options->out, options->force);
    std::printf("%s: %d frames x %d cameras in %.1f s; rasterising %.1f ms a frame (all cameras, one core)\n",
                options->out.c_str(), stats.frames, stats.cameras, stats.total_seconds, stats.render_ms_per_frame);
    std::printf("  mask IoU against exact %.4f; contact share left %.2f, right %.2f\n", stats.mask_iou,
                stats.left_contact_fraction, stats.right_contact_fraction);
    std::printf("  feet flattened by %.1f deg left, %.1f deg right (stance frames in the clip: %d, %d), standing "
                "%.1f and %.1f mm above the floor\n",
                clip.feet.left.tilt_rad * 180 / M_PI, clip.feet.right.tilt_rad * 180 / M_PI,
                static_cast<int>(clip.feet.left.stance_frames.size()),
                static_cast<int>(clip.feet.right.stance_frames.size()), 1000 * clip.feet.left.floor_m,
                1000 * clip.feet.right.floor_m);
    if (!options->sheet.empty()) {
      std::vector<std::string> cameras;
      for (const Camera& camera : calibration.cameras) cameras.push_back(camera.name);
      WritePng(SequenceContactSheet(options->out, cameras, {0, count / 2, count - 1}, 320), options->sheet);
      spdlog::info("wrote {}", options->sheet);
    }
    return kExitOk;
  };
}

CommandRunner DefineEval(CLI::App* command) {
  struct Options {
    std::string track;
    std::string groundtruth;
    std::string json;
    std::string plot;
    std::string contact_plot;
  };
  auto options = std::make_shared<Options>();
  command->add_option("TRACK_OUT", options->track, "Tracker output folder (poses/<frame>.json)")->required();
  command->add_option("--groundtruth", options->groundtruth, "Sequence folder with groundtruth/joints.json")->required();
  command->add_option("--json", options->json, "Report JSON (default: TRACK_OUT/eval.json)");
  command->add_option("--plot", options->plot, "Per-frame error plot PNG (default: TRACK_OUT/eval.png)");
  command->add_option("--contact-plot", options->contact_plot,
                      "Contacts against the ground truth's, per frame and foot, when the track has contacts (default: "
                      "TRACK_OUT/contacts.png)");
  command->footer(
      "Scores a track: MPJPE and PA-MPJPE per joint and frame, bone lengths, knee, hip and elbow\n"
      "flexion angles, acceleration, jitter,\n"
      "foot skate during ground-truth contact, missing or failed frames, contact accuracy.\n"
      "Example: mocap eval out/track --groundtruth out/walk_ring6");
  return [options]() {
    const GroundTruth truth = ReadGroundTruth(options->groundtruth);
    const SequenceInfo info = ReadSequenceInfo(options->groundtruth);
    const Track track = ReadTrack(options->track);
    const Evaluation evaluation = Evaluate(truth, track, EvaluationOptions{info.world_up});

    std::printf("%s against %s: %d of %d frames scored (%zu missing, %zu failed), %zu joints\n", options->track.c_str(),
                options->groundtruth.c_str(), evaluation.scored_frames, evaluation.frames,
                evaluation.missing_frames.size(), evaluation.failed_frames.size(), evaluation.joints.size());
    std::printf("  %-34s %10.1f\n", "MPJPE (mm)", evaluation.mpjpe_mm);
    std::printf("  %-34s %10.1f\n", "PA-MPJPE (mm)", evaluation.pa_mpjpe_mm);
    std::printf("  %-34s %10.1f\n", "bone length error (mm)", evaluation.bone_length_error_mm);
    std::printf("  %-34s %10.1f", "flexion error (deg)", evaluation.flexion_error_deg);
    for (const auto& [joint, error] : evaluation.flexion_errors_deg) std::printf(" %s %.1f", joint.c_str(), error);
    std::printf("\n");
    std::printf("  %-34s %10.2f\n", "acceleration error (mm/frame^2)", evaluation.acceleration_error_mm);
    std::printf("  %-34s %10.1f (ground truth %.1f)\n", "jitter (m/s^3)", evaluation.jitter_track,
                evaluation.jitter_groundtruth);
    std::printf("  %-34s %10.2f (ground truth %.2f, %d foot-frames)\n", "foot skate (mm/frame)", evaluation.foot_skate_mm,
                evaluation.foot_skate_groundtruth_mm, evaluation.contact_frames);
    if (evaluation.contact_accuracy) std::printf("  %-34s %10.3f\n", "contact accuracy", *evaluation.contact_accuracy);
    std::printf("  per joint MPJPE (mm):");
    for (size_t j = 0; j < evaluation.joints.size(); ++j) {
      std::printf("%s %s %.1f", j % 6 == 0 ? "\n   " : ",", evaluation.joints[j].c_str(), evaluation.joint_mpjpe_mm[j]);
    }
    std::printf("\n");

    const fs::path json_path = options->json.empty() ? fs::path(options->track) / "eval.json" : fs::path(options->json);
    nlohmann::json json = EvaluationToJson(evaluation);
    json["track"] = options->track;
    json["groundtruth"] = options->groundtruth;
    WriteFileAtomically(json_path, json.dump(1) + "\n");
    PlotSeries mpjpe{"MPJPE", {}, evaluation.frame_mpjpe_mm, cv::Scalar(200, 80, 30)};
    PlotSeries pa{"PA-MPJPE", {}, evaluation.frame_pa_mpjpe_mm, cv::Scalar(40, 140, 40)};
    for (const GroundTruthFrame& frame : truth.frames) {
      mpjpe.x.push_back(frame.frame);
      pa.x.push_back(frame.frame);
    }
    const fs::path plot_path = options->plot.empty() ? fs::path(options->track) / "eval.png" : fs::path(options->plot);
    WritePng(PlotLines({mpjpe, pa}, "per-frame joint error: " + fs::path(options->track).filename().string(), "frame",
                       "mm"),
             plot_path);
    spdlog::info("wrote {} and {}", json_path.string(), plot_path.string());
    if (evaluation.contact_accuracy) {
      const fs::path contact_path =
          options->contact_plot.empty() ? fs::path(options->track) / "contacts.png" : fs::path(options->contact_plot);
      const std::string title = fmt::format("contacts of {}: {:.1f} % of frame-feet agree (red: they differ)",
                                            fs::path(options->track).filename().string(), 100 * *evaluation.contact_accuracy);
      WritePng(ContactTimelinePlot(truth, track, title), contact_path);
      spdlog::info("wrote {}", contact_path.string());
    }
    return kExitOk;
  };
}

}  // namespace mocap::app
