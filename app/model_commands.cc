#include "app/model_commands.h"

#include <chrono>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/progress.h"
#include "model/body_state.h"
#include "model/mesh_io.h"
#include "model/model_io.h"
#include "model/pose_io.h"
#include "model/synthetic_body.h"

namespace mocap::app {
namespace {

namespace fs = std::filesystem;

// The posed mesh of a shape and pose, with the model's faces.
Mesh PosedMesh(const BodyModel& model, const BodyShape& shape, const Pose& pose) {
  BodyState<double> state(model);
  SetShape(model, shape, &state);
  SetPose(model, pose, &state);
  return Mesh{state.Positions(), model.Data().faces};
}

}  // namespace

CommandRunner DefineDemo(CLI::App* command) {
  struct Options {
    std::string out = "out/demo";
    std::string model;
    std::string pose;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--out", options->out, "Output folder")->capture_default_str();
  command->add_option("--model", options->model, "Body model file (default: the shipped model)");
  command->add_option("--pose", options->pose,
                      "Frame JSON with the pose and subject (default: data/demo/stride.json)");
  command->footer(
      "Builds the default body, poses it with the shipped demo pose and writes the rest and\n"
      "posed meshes (PLY and OBJ), the frame JSON and the model file into --out.\n"
      "Example: mocap demo --out out/demo");
  return [options]() {
    const fs::path out(options->out);
    const fs::path pose_path =
        options->pose.empty() ? fs::path(DataDir()) / "demo" / "stride.json" : fs::path(options->pose);
    const BodyModel model = LoadModel(options->model);
    const FramePose frame_pose = ReadFramePose(model, pose_path);
    frame_pose.shape.CheckFor(model);

    const auto start = std::chrono::steady_clock::now();
    BodyState<float> state(model);
    SetShape(model, frame_pose.shape, &state);
    SetPose(model, frame_pose.pose, &state);
    const double reconstruction_ms = MillisecondsSince(start);

    const Mesh rest = PosedMesh(model, frame_pose.shape, Pose::Rest(model));
    const Mesh posed{state.Positions().cast<double>(), model.Data().faces};
    WriteMesh(rest, out / "rest.ply");
    WriteMesh(posed, out / "posed.ply");
    WriteMesh(posed, out / "posed.obj");
    WriteFramePose(model, frame_pose, out / "pose.json");
    WriteBodyModel(model, out / "model.mbm");
    nlohmann::json config = {{"model", model.Name()},
                             {"model_file", options->model},
                             {"pose_file", pose_path.string()}};
    WriteFileAtomically(out / "config.json", config.dump(1) + "\n");

    const Eigen::Vector3d up = model.Data().up_in_model;
    const Eigen::VectorXd heights = up.transpose() * rest.vertices;
    spdlog::info("model: {} ({} vertices, {} bones, {} shape components, {:.1f} MB)", model.Name(),
                 model.NumVertices(), model.NumBones(), model.NumShapeComponents(),
                 model.MemoryBytes() / 1e6);
    spdlog::info("subject: {:.3f} m tall at rest; posed body spans {:.3f} m to {:.3f} m in z",
                 heights.maxCoeff() - heights.minCoeff(), posed.vertices.row(2).minCoeff(),
                 posed.vertices.row(2).maxCoeff());
    spdlog::info("template and skinning in {:.2f} ms (first call, cold)", reconstruction_ms);
    spdlog::info("wrote {}/rest.ply, posed.ply, posed.obj, pose.json, model.mbm, config.json",
                 out.string());
    return kExitOk;
  };
}

CommandRunner DefineSynthModel(CLI::App* command) {
  struct Options {
    std::string out;
    SyntheticBodyOptions body;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--out", options->out, "Model file to write")->required();
  command->add_option("--vertices-per-ring", options->body.vertices_per_ring,
                      "Vertices around each tube ring")->capture_default_str();
  command->add_option("--rings", options->body.num_rings, "Rings over the whole body")
      ->capture_default_str();
  command->add_option("--max-weights", options->body.max_weights_per_vertex,
                      "Skinning weights per vertex at most")->capture_default_str();
  command->add_option("--shape-components", options->body.num_shape_components,
                      "Columns of the shape basis")->capture_default_str();
  command->footer(
      "Writes the procedural humanoid (cmu_mb skeleton, tubes around the bones); it is not a\n"
      "learned model. The MakeHuman body's size: --vertices-per-ring 20 --rings 669 --max-weights 8\n"
      "Example: mocap synth-model --out out/synthetic.mbm");
  return [options]() {
    if (!options->body.Check()) throw InputError("synth-model: invalid options (see above)");
    const BodyModel model = MakeSyntheticBody(options->body);
    WriteBodyModel(model, options->out);
    spdlog::info("wrote {} ({} vertices, {} bones, {} weights)", options->out, model.NumVertices(),
                 model.NumBones(), model.NumWeights());
    return kExitOk;
  };
}

CommandRunner DefineModelInfo(CLI::App* command) {
  auto path = std::make_shared<std::string>();
  command->add_option("MODEL", *path, "Body model file")->required();
  command->footer("Checks the file and prints its contents in brief.\n"
                  "Example: mocap model-info out/demo/model.mbm");
  return [path]() {
    const BodyModel model = ReadBodyModel(*path);
    const KinematicTree& tree = model.Tree();
    std::printf("model:            %s\n", model.Name().c_str());
    std::printf("vertices:         %d\n", model.NumVertices());
    std::printf("faces:            %zu\n", model.Data().faces.size());
    std::printf("bones:            %d (root %s)\n", model.NumBones(), tree.Name(tree.Root()).c_str());
    std::printf("shape components: %d\n", model.NumShapeComponents());
    std::printf("length components: %d%s\n", static_cast<int>(model.LengthComponents().cols()),
                model.LengthComponents().cols() > 0 ? " (the subjects' proportions, for the tracker's length prior)" : "");
    std::printf("weights:          %d (at most %d per vertex)\n", model.NumWeights(),
                model.MaxWeightsPerVertex());
    std::printf("memory:           %.2f MB\n", model.MemoryBytes() / 1e6);
    std::printf("%-18s %-18s %s\n", "bone", "parent", "mean length (m)");
    for (int bone : tree.TopologicalOrder()) {
      const int parent = tree.Parent(bone);
      std::printf("%-18s %-18s %.4f\n", tree.Name(bone).c_str(),
                  parent < 0 ? "-" : tree.Name(parent).c_str(), model.MeanBoneLengths()[bone]);
    }
    return kExitOk;
  };
}

CommandRunner DefinePoseMesh(CLI::App* command) {
  struct Options {
    std::string model;
    std::string pose;
    std::string out;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--model", options->model, "Body model file (default: the shipped model)");
  command->add_option("--pose", options->pose, "Frame JSON (tracker output or hand-written)")
      ->required();
  command->add_option("--out", options->out, "Mesh file to write (.ply, .obj, .off, .stl)")
      ->required();
  command->footer("Example: mocap pose-mesh --pose out/track/poses/000012.json --out frame12.ply");
  return [options]() {
    const BodyModel model = LoadModel(options->model);
    const FramePose frame_pose = ReadFramePose(model, options->pose);
    WriteMesh(PosedMesh(model, frame_pose.shape, frame_pose.pose), options->out);
    spdlog::info("wrote {}", options->out);
    return kExitOk;
  };
}

}  // namespace mocap::app
