#include "app/export_commands.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "capture/image_util.h"
#include "capture/sequence.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "model/body_model.h"
#include "tracking/export_bvh.h"
#include "tracking/export_gltf.h"
#include "tracking/export_track.h"
#include "tracking/export_trc.h"
#include "tracking/overlay.h"
#include "tracking/track_plots.h"

namespace mocap::app {

namespace fs = std::filesystem;

namespace {

// Parent of each named joint among the names (by the model's tree), -1 when none.
std::vector<int> ParentsAmong(const BodyModel& model, const std::vector<std::string>& names) {
  std::vector<int> parents(names.size(), -1);
  for (size_t j = 0; j < names.size(); ++j) {
    const std::optional<int> bone = model.Tree().Find(names[j]);
    if (!bone || model.Tree().Parent(*bone) < 0) continue;
    const std::string& parent_name = model.Tree().Name(model.Tree().Parent(*bone));
    for (size_t p = 0; p < names.size(); ++p) {
      if (names[p] == parent_name) parents[j] = static_cast<int>(p);
    }
  }
  return parents;
}

bool IsGroundTruthSequence(const fs::path& folder) {
  return !fs::is_directory(folder / "poses") && fs::exists(folder / "groundtruth" / "joints.json");
}

}  // namespace

CommandRunner DefineExport(CLI::App* command) {
  struct Options {
    std::string input;
    std::string format;
    std::string output;
    std::string model;
  };
  auto options = std::make_shared<Options>();
  command->add_option("OUT", options->input,
                      "Tracker output folder (poses/<frame>.json, summary.json), or a sequence folder with "
                      "groundtruth/joints.json")
      ->required();
  command->add_option("--format", options->format, "bvh, glb, trc or json")->required();
  command->add_option("-o,--output", options->output, "File to write (default: OUT/<OUT's name>.<format>)");
  command->add_option("--model", options->model, "Body model file the track was made with (default: the shipped model)");
  command->footer(
      "Writes a track for other tools, atomically:\n"
      "  bvh   cmu_mb skeleton with the subject's bone lengths as offsets, metres, Y-up, one frame per\n"
      "        frame (frames without a pose hold the previous pose), frame time 1/fps\n"
      "  glb   glTF 2.0 binary: skinned mesh, skeleton, animation, shape components as morph targets,\n"
      "        the frame rate in asset.extras\n"
      "  trc   OpenSim marker file of the joint centres (Y-up, metres; frames without a pose empty)\n"
      "  json  analysis summary: joint centres per frame, status, IoU, contacts, bone statistics\n"
      "A ground-truth sequence holds joint positions only (no rotations), so it exports as trc and json\n"
      "only, for comparison with the track's.\n"
      "Example: mocap export out/walk_track --format bvh -o out/walk.bvh\n"
      "         mocap export out/walk_ring6 --format trc      (the ground truth)");
  return [options]() {
    const std::string& format = options->format;
    if (format != "bvh" && format != "glb" && format != "trc" && format != "json") {
      throw InputError("--format: unknown value \"" + format + "\", expected bvh, glb, trc or json");
    }
    const fs::path input(options->input);
    const std::string name = fs::path(options->input).lexically_normal().filename().string().empty()
                                 ? fs::path(options->input).lexically_normal().parent_path().filename().string()
                                 : fs::path(options->input).lexically_normal().filename().string();
    const fs::path output = options->output.empty() ? input / (name + "." + format) : fs::path(options->output);
    const auto start = std::chrono::steady_clock::now();
    const BodyModel model = LoadModel(options->model);
    std::string summary;
    if (IsGroundTruthSequence(input)) {
      if (format == "bvh" || format == "glb") {
        throw InputError(input.string() + ": groundtruth/joints.json holds joint positions only (no joint rotations "
                         "or body), so a ground-truth sequence exports as trc or json; export its track for " +
                         format);
      }
      const JointSeries series = JointSeriesOfGroundTruth(ReadGroundTruth(input));
      if (format == "trc") {
        WriteFileAtomically(output, TrcOfJointSeries(series, output.filename().string()));
      } else {
        WriteFileAtomically(output, AnalysisJson(series, ParentsAmong(model, series.joint_names)).dump(1) + "\n");
      }
      summary = std::to_string(series.frames.size()) + " ground-truth frames, " +
                std::to_string(series.joint_names.size()) + " joints";
    } else {
      const ExportTrack track = ReadExportTrack(model, input);
      if (format == "bvh" || format == "glb") {
        const PoseClip clip = PoseClipOf(track);
        if (!clip.held_frames.empty()) {
          spdlog::warn("{}: {} frames have no pose and hold the previous frame's", input.string(), clip.held_frames.size());
        }
        if (format == "bvh") {
          WriteBvh(BvhOfClip(model, clip), output);
          char fps[32];
          std::snprintf(fps, sizeof(fps), "%g", clip.fps);
          summary = std::to_string(clip.poses.size()) + " frames at " + fps + " fps, " +
                    std::to_string(model.NumBones()) + " joints";
        } else {
          const GlbStats stats = WriteGlb(model, clip, output);
          summary = std::to_string(stats.frames) + " frames, " + std::to_string(stats.joints) + " joints, " +
                    std::to_string(stats.vertices) + " vertices, " + std::to_string(stats.triangles) + " triangles, " +
                    std::to_string(stats.morph_targets) + " morph targets";
        }
        summary += ", " + std::to_string(clip.held_frames.size()) + " held";
      } else {
        const JointSeries series = JointSeriesOfTrack(model, track);
        if (format == "trc") {
          WriteFileAtomically(output, TrcOfJointSeries(series, output.filename().string()));
        } else {
          WriteFileAtomically(output, AnalysisJson(series, ParentsAmong(model, series.joint_names)).dump(1) + "\n");
        }
        summary = std::to_string(series.frames.size()) + " frames, " + std::to_string(series.joint_names.size()) + " joints";
      }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%s: %s; %.1f kB in %.2f s\n", output.string().c_str(), summary.c_str(),
                static_cast<double>(fs::file_size(output)) / 1024.0, seconds);
    return kExitOk;
  };
}

CommandRunner DefineOverlay(CLI::App* command) {
  struct Options {
    std::string track;
    std::string sequence;
    std::string out;
    std::string model;
    OverlayOptions overlay;
    std::vector<int> png_frames;
  };
  auto options = std::make_shared<Options>();
  command->add_option("OUT", options->track, "Tracker output folder (poses/<frame>.json)")->required();
  command->add_option("SEQ", options->sequence, "The sequence folder it was tracked from")->required();
  command->add_option("--out", options->out, "Folder for the videos (default: OUT/overlay)");
  command->add_option("--model", options->model, "Body model file (default: the shipped model)");
  command->add_option("--opacity", options->overlay.mesh_opacity, "Mesh opacity 0..1 (0: outline only)")
      ->capture_default_str();
  command->add_option("--tile-height", options->overlay.mosaic_tile_height_px, "Height of a view in the mosaic (px)")
      ->capture_default_str();
  command->add_option("--columns", options->overlay.mosaic_columns, "Views per mosaic row (0: automatic)")
      ->capture_default_str();
  command->add_option("--png", options->png_frames, "Also write the mosaic of these frames as PNG");
  command->add_flag("!--no-crop", options->overlay.crop_mosaic, "Mosaic views whole instead of cropped to the body");
  command->footer(
      "Draws the fitted mesh (see-through, outlined), the skeleton and foot contacts (the track's, or the\n"
      "ground truth's when the track has none) over every camera's frames: OUT/overlay/<camera>.avi and\n"
      "mosaic.avi of all views (MJPG).\n"
      "Example: mocap overlay out/walk_track out/walk_ring6 --png 10");
  return [options]() {
    const BodyModel model = LoadModel(options->model);
    const ExportTrack track = ReadExportTrack(model, options->track);
    const fs::path out = options->out.empty() ? fs::path(options->track) / "overlay" : fs::path(options->out);
    const OverlayStats stats =
        WriteOverlayVideos(model, track, options->sequence, out, options->overlay, options->png_frames);
    std::printf("%s: %d frames x %d views and the mosaic in %.1f s\n", out.string().c_str(), stats.frames,
                stats.cameras, stats.seconds);
    return kExitOk;
  };
}

CommandRunner DefinePlot(CLI::App* command) {
  struct Options {
    std::string track;
    std::string out;
    std::string model;
    std::string groundtruth;
  };
  auto options = std::make_shared<Options>();
  command->add_option("OUT", options->track, "Tracker output folder (poses/<frame>.json)")->required();
  command->add_option("--out", options->out, "Folder for the PNGs (default: OUT/plots)");
  command->add_option("--model", options->model, "Body model file (default: the shipped model)");
  command->add_option("--groundtruth", options->groundtruth, "Sequence folder whose true angles and bone lengths to draw too");
  command->footer(
      "Writes joint_angles.png (knee, elbow and hip flexion from the joint centres), bone_lengths.png\n"
      "and fit_quality.png (mean silhouette IoU, lost frames) over the track's frames; with\n"
      "--groundtruth the true angles and lengths are drawn dashed.\n"
      "Example: mocap plot out/walk_track --groundtruth out/walk_ring6");
  return [options]() {
    const BodyModel model = LoadModel(options->model);
    const ExportTrack track = ReadExportTrack(model, options->track);
    const fs::path out = options->out.empty() ? fs::path(options->track) / "plots" : fs::path(options->out);
    std::unique_ptr<GroundTruth> truth;
    if (!options->groundtruth.empty()) truth = std::make_unique<GroundTruth>(ReadGroundTruth(options->groundtruth));
    const JointSeries series = JointSeriesOfTrack(model, track);
    std::unique_ptr<JointSeries> truth_series;
    if (truth) truth_series = std::make_unique<JointSeries>(JointSeriesOfGroundTruth(*truth));
    WritePng(JointAnglePlot(series, truth_series.get()), out / "joint_angles.png");
    WritePng(BoneLengthPlot(model, track, truth.get()), out / "bone_lengths.png");
    WritePng(FitQualityPlot(track), out / "fit_quality.png");
    std::printf("%s: joint_angles.png, bone_lengths.png, fit_quality.png (%zu frames)\n", out.string().c_str(),
                track.frames.size());
    return kExitOk;
  };
}

}  // namespace mocap::app
