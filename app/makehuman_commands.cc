#include "app/makehuman_commands.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>

#include "core/error.h"
#include "core/log.h"
#include "model/mesh_io.h"
#include "model/makehuman_subject.h"
#include "model/scan_corpus.h"
#include "model/body_state.h"
#include "model/bvh.h"
#include "model/joint_names.h"
#include "model/pose_io.h"
#include "model/retarget.h"
#include "capture/image_util.h"
#include "capture/sequence.h"
#include "capture/mesh_render.h"
#include "model/pose.h"
#include "model/model_io.h"

namespace mocap::app {
namespace {

namespace fs = std::filesystem;

// The given files, or every .bvh file of `folder` in name order when none is given.
std::vector<fs::path> BvhFilesOrDefault(const std::vector<std::string>& given, const fs::path& folder) {
  std::vector<fs::path> paths(given.begin(), given.end());
  if (paths.empty() && fs::is_directory(folder)) {
    for (const auto& entry : fs::directory_iterator(folder)) {
      if (entry.path().extension() == ".bvh") paths.push_back(entry.path());
    }
    std::sort(paths.begin(), paths.end());
  }
  return paths;
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

void AddMakeHumanSubjectOptions(CLI::App* command, MakeHumanAttributes* attributes, const std::string& prefix) {
  attributes->african = attributes->asian = attributes->caucasian = 1.0 / 3.0;
  command->add_option("--gender", attributes->gender, prefix + "0 female .. 1 male")->capture_default_str();
  command->add_option("--age", attributes->age, prefix + "0.5 = 25 years .. 1 = 90 years")->capture_default_str();
  command->add_option("--muscle", attributes->muscle, prefix + "0 .. 1")->capture_default_str();
  command->add_option("--weight", attributes->weight, prefix + "0 .. 1")->capture_default_str();
  command->add_option("--height", attributes->height, prefix + "0 .. 1 (0.5 neutral)")->capture_default_str();
  command->add_option("--proportions", attributes->proportions, prefix + "0 .. 1 (0.5 neutral)")->capture_default_str();
  command->add_option("--african", attributes->african, prefix + "ethnic mix, normalised to sum 1 (all 0: the base mesh's form)")
      ->capture_default_str();
  command->add_option("--asian", attributes->asian, prefix + "ethnic mix")->capture_default_str();
  command->add_option("--caucasian", attributes->caucasian, prefix + "ethnic mix")->capture_default_str();
}

CommandRunner DefineMakeHumanPack(CLI::App* command) {
  struct Options {
    std::string assets;
    std::string out;
    int training_subjects = 300;
    int test_subjects = 100;
    JointRegressorOptions regressor;
    std::vector<std::string> poses;
    std::vector<std::string> clips;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--assets", options->assets, "MakeHuman asset folder (3dobjs/, targets/, rigs/, ...)")
      ->required();
  command->add_option("--out", options->out, "Pack file to write")->required();
  command->add_option("--train", options->training_subjects, "Subjects to fit the joint regressor on")
      ->capture_default_str();
  command->add_option("--test", options->test_subjects, "Held-out subjects to measure it on")
      ->capture_default_str();
  command->add_option("--candidates", options->regressor.num_candidates,
                      "Body vertices each joint is regressed from")->capture_default_str();
  command->add_option("--ridge", options->regressor.ridge, "Ridge weight towards equal weights")
      ->capture_default_str();
  command->add_option("--pose", options->poses,
                      "Default-rig BVH poses for posed training subjects (default: data/makehuman/poses/*.bvh)");
  command->add_option("--clip", options->clips, "CMU BVH clips for posed training subjects (default: data/motion/cmu/*.bvh)");
  command->footer(
      "Reads the original MakeHuman assets, fits the cmu_mb joint regressor over body vertices\n"
      "and writes the compact pack that the project ships (data/makehuman/makehuman.pack).\n"
      "Example: mocap makehuman-pack --assets ../shared/data/makehuman --out data/makehuman/makehuman.pack");
  return [options]() {
    if (options->training_subjects < 50 || options->test_subjects < 1) {
      throw InputError("--train must be at least 50 and --test at least 1");
    }
    auto start = std::chrono::steady_clock::now();
    MakeHumanAssets assets = MakeHumanAssets::ReadOriginals(options->assets);
    spdlog::info("read {} targets, rigs {} ({} bones) and {} ({} bones) in {:.1f} s",
                 assets.Targets().size(), assets.CmuRig().name, assets.CmuRig().bones.size(),
                 assets.DefaultRig().name, assets.DefaultRig().bones.size(), SecondsSince(start));
    start = std::chrono::steady_clock::now();
    const fs::path data(DataDir());
    const std::vector<ScanPose> poses =
        LoadScanPoses(BvhFilesOrDefault(options->poses, data / "makehuman" / "poses"),
                      BvhFilesOrDefault(options->clips, data / "motion" / "cmu"), /*clip_sample_fps=*/10);
    JointRegressorReport report;
    assets.SetRegressor(FitCmuJointRegressor(assets, poses, options->training_subjects, options->test_subjects,
                                             /*seed=*/2024, options->regressor, &report));
    std::printf("joint regressor (%zu cmu_mb joints, %d exact from body-vertex groups), %.1f s:\n",
                assets.Regressor().joint_names.size(), report.num_exact_joints, SecondsSince(start));
    std::printf("  training subjects %d: mean %.2f mm\n", report.num_training_subjects, report.training_mean_mm);
    std::printf("  held-out subjects %d: mean %.2f mm (at rest %.2f, posed %.2f), max %.2f mm\n",
                report.num_test_subjects, report.test_mean_mm, report.test_rest_mean_mm, report.test_posed_mean_mm,
                report.test_max_mm);
    for (const auto& [joint, error_mm] : report.worst_joints) {
      std::printf("  worst: %-28s %.2f mm\n", joint.c_str(), error_mm);
    }
    assets.WritePack(options->out);
    spdlog::info("wrote {} ({:.1f} MB)", options->out, fs::file_size(options->out) / 1e6);
    return kExitOk;
  };
}

CommandRunner DefineMakeHumanSubject(CLI::App* command) {
  struct Options {
    std::string pack;
    std::string out;
    std::string model_out;
    MakeHumanAttributes attributes;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--pack", options->pack, "MakeHuman asset pack (default: the shipped one)");
  command->add_option("--out", options->out, "Mesh of the subject's body (.ply, .obj, ...)")->required();
  command->add_option("--model-out", options->model_out,
                      "Also write the subject as a body model file (cmu_mb skeleton and weights)");
  AddMakeHumanSubjectOptions(command, &options->attributes);
  command->footer("Example: mocap makehuman-subject --gender 1 --height 0.8 --out tall_man.ply");
  return [options]() {
    const fs::path pack = options->pack.empty() ? ShippedMakeHumanPack(DataDir()) : fs::path(options->pack);
    const MakeHumanAssets assets = MakeHumanAssets::ReadPack(pack);
    const Eigen::Matrix3Xd vertices = assets.ShapedVertices(options->attributes);
    const Mesh mesh{vertices.leftCols(kMakeHumanBodyVertices), assets.Base().body_faces};
    WriteMesh(mesh, options->out);
    const Eigen::VectorXd heights = mesh.vertices.row(1).transpose();
    spdlog::info("subject: {:.3f} m tall, {:.0f} years; wrote {}", heights.maxCoeff() - heights.minCoeff(),
                 options->attributes.AgeYears(), options->out);
    if (!options->model_out.empty()) {
      const BodyModel model = MakeHumanSubjectModel(assets, vertices, "MakeHuman subject (no bases)");
      WriteBodyModel(model, options->model_out);
      spdlog::info("wrote {}", options->model_out);
    }
    return kExitOk;
  };
}

CommandRunner DefineSynthScans(CLI::App* command) {
  struct Options {
    std::string out;
    std::string pack;
    std::vector<std::string> poses;
    std::vector<std::string> clips;
    ScanCorpusOptions corpus;
    bool force = false;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--out", options->out, "Corpus folder to write")->required();
  command->add_option("--pack", options->pack, "MakeHuman asset pack (default: the shipped one)");
  command->add_option("--pose", options->poses,
                      "BVH pose files on MakeHuman's default rig (default: data/makehuman/poses/*.bvh)");
  command->add_option("--clip", options->clips, "BVH clips with CMU joint names (default: data/motion/cmu/*.bvh)");
  command->add_option("--subjects", options->corpus.num_subjects, "Subjects")->capture_default_str();
  command->add_option("--scans", options->corpus.num_scans, "Scans in all")->capture_default_str();
  command->add_option("--multi-pose-subjects", options->corpus.num_multi_pose_subjects,
                      "Subjects with more than one scan (the rest get one)")->capture_default_str();
  command->add_option("--noise-mm", options->corpus.noise_mm, "Per-coordinate vertex noise (standard deviation)")
      ->capture_default_str();
  command->add_option("--clip-fps", options->corpus.clip_sample_fps, "Rate at which clip frames become poses")
      ->capture_default_str();
  command->add_option("--seed", options->corpus.seed, "Seed of all random choices")->capture_default_str();
  command->add_option("--threads", options->corpus.threads, "Worker threads (0: all cores)")->capture_default_str();
  command->add_flag("--force", options->force, "Replace an existing corpus folder");
  command->footer(
      "Writes a registered-scan corpus (index.json, <subject>/<scan>.ply and a ground-truth\n"
      "<scan>.json each): MakeHuman subjects posed with the 163-bone default rig and dual-quaternion\n"
      "skinning. The default size mirrors the seed's data set.\n"
      "Example: mocap synth-scans --out out/corpus");
  return [options]() {
    namespace fs = std::filesystem;
    const fs::path data(DataDir());
    const std::vector<fs::path> poses = BvhFilesOrDefault(options->poses, data / "makehuman" / "poses");
    const std::vector<fs::path> clips = BvhFilesOrDefault(options->clips, data / "motion" / "cmu");
    if (!options->corpus.Check()) throw InputError("synth-scans: invalid options (see above)");
    const fs::path pack = options->pack.empty() ? ShippedMakeHumanPack(data) : fs::path(options->pack);
    const MakeHumanAssets assets = MakeHumanAssets::ReadPack(pack);
    const std::vector<ScanPose> pose_pool = LoadScanPoses(poses, clips, options->corpus.clip_sample_fps);
    spdlog::info("{} poses from {} pose files and {} clips", pose_pool.size(), poses.size(), clips.size());
    const ScanCorpusReport report = WriteScanCorpus(assets, pose_pool, options->corpus, options->out, options->force);
    std::printf("corpus %s: %d subjects, %d scans (%d subjects with several poses hold %d), %.1f s, %.1f MB\n",
                options->out.c_str(), report.num_subjects, report.num_scans, report.num_multi_pose_subjects,
                report.num_scans_of_multi_pose_subjects, report.seconds, report.bytes / 1e6);
    return kExitOk;
  };
}

CommandRunner DefineRetarget(CLI::App* command) {
  struct Options {
    std::string clip;
    std::string out;
    std::string pack;
    double fps = 30;
    MakeHumanAttributes attributes;
    std::string sheet;
    int sheet_frames = 8;
  };
  auto options = std::make_shared<Options>();
  command->add_option("CLIP", options->clip, "BVH clip (CMU MotionBuilder or 3ds Max joint names)")->required();
  command->add_option("--out", options->out, "Output folder: model.mbm and poses/<frame>.json")->required();
  command->add_option("--pack", options->pack, "MakeHuman asset pack (default: the shipped one)");
  command->add_option("--fps", options->fps, "Frame rate of the output")->capture_default_str();
  AddMakeHumanSubjectOptions(command, &options->attributes, "Subject: ");
  command->add_option("--sheet", options->sheet, "Also render frames of the result, side view, into this PNG");
  command->add_option("--sheet-frames", options->sheet_frames, "Frames on the sheet")->capture_default_str();
  command->footer(
      "Retargets a clip onto a MakeHuman subject's cmu_mb skeleton (rest poses aligned, root path\n"
      "scaled by leg length, feet turned to stand flat where they stand still, soles put on the floor z = 0) and writes one frame JSON per frame.\n"
      "Example: mocap retarget data/motion/cmu/12_03_walk.bvh --out out/walk --sheet out/walk.png");
  return [options]() {
    namespace fs = std::filesystem;
    if (!(options->fps > 0)) throw InputError("--fps must be positive");
    if (options->sheet_frames < 1) throw InputError("--sheet-frames must be at least 1");
    const fs::path pack = options->pack.empty() ? ShippedMakeHumanPack(DataDir()) : fs::path(options->pack);
    const MakeHumanAssets assets = MakeHumanAssets::ReadPack(pack);
    const BodyModel model = MakeHumanSubjectModel(assets, assets.ShapedVertices(options->attributes),
                                                  "MakeHuman subject (no bases) for " + fs::path(options->clip).filename().string());
    const BodyShape shape = BodyShape::Mean(model);
    const RetargetedClip clip = RetargetClipFile(options->clip, model, shape, options->fps);
    const fs::path out(options->out);
    WriteBodyModel(model, out / "model.mbm");
    const int num_frames = static_cast<int>(clip.poses.size());
    for (int frame = 0; frame < num_frames; ++frame) {
      WriteFramePose(model, FramePose{frame, frame / options->fps, shape, clip.poses[frame]},
                     out / "poses" / FrameFileName(frame, "json"));
    }
    spdlog::info("{} frames at {} fps, root path scaled by {:.4f}, feet flattened by {:.1f}° left ({} stance frames), "
                 "{:.1f}° right ({}), lowered {:.1f} mm onto the floor; wrote {}",
                 num_frames, options->fps, clip.root_scale, clip.feet.left.tilt_rad * 180 / M_PI,
                 clip.feet.left.stance_frames.size(), clip.feet.right.tilt_rad * 180 / M_PI, clip.feet.right.stance_frames.size(),
                 1000 * clip.lowered_m, out.string());
    if (!options->sheet.empty()) {
      std::vector<Mesh> meshes;
      std::vector<std::string> labels;
      BodyState<double> state(model);
      const int count = std::min(options->sheet_frames, num_frames);
      for (int i = 0; i < count; ++i) {
        const int frame = i * (num_frames - 1) / std::max(1, count - 1);
        SetPose(model, clip.poses[frame], &state);
        meshes.push_back(Mesh{state.Positions(), model.Data().faces});
        labels.push_back("frame " + std::to_string(frame));
      }
      WritePng(RenderSideViews(meshes, labels, 300), options->sheet);
      spdlog::info("wrote {}", options->sheet);
    }
    return kExitOk;
  };
}

}  // namespace mocap::app
