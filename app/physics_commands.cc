#include "app/physics_commands.h"

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/file_util.h"
#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/inertia.h"
#include "tracking/inverse_dynamics.h"
#include "tracking/mjcf_export.h"
#include "tracking/physics_options.h"
#include "tracking/refine_track.h"

namespace mocap::app {

namespace fs = std::filesystem;

CommandRunner DefineExportMjcf(CLI::App* command) {
  struct Options {
    std::string out;
    std::string model;
    std::string subject;
    std::string rig;
    std::string physics;
    std::vector<double> up = {0, 0, 1};
    MjcfOptions mjcf;
    bool no_limits = false;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--out", options->out, "MJCF file to write (.xml)")->required();
  command->add_option("--model", options->model, "Body model file (default: the shipped model)");
  command->add_option("--subject", options->subject,
                      "Bone lengths and shape from a JSON file: a track's summary.json, a tracker frame or "
                      "fit-scan --json (default: the model's mean subject)");
  command->add_option("--rig", options->rig, "Rig config: joints and limits (default: configs/rigs/cmu_mb.json)");
  command->add_option("--physics", options->physics, "Physics config: density, voxel size (default: configs/physics.json)");
  command->add_option("--up", options->up, "World up direction x y z (gravity points against it)")
      ->expected(3)
      ->capture_default_str();
  command->add_flag("--floor", options->mjcf.floor, "Add a floor plane under the standing body");
  command->add_flag("--no-limits", options->no_limits, "Write the joints without the rig's limits");
  command->add_option("--name", options->mjcf.name, "Model name in the file")->capture_default_str();
  command->footer(
      "Writes the subject as a MuJoCo model: one body per bone in its rest frame, a free root,\n"
      "the rig's ball and hinge joints, masses, centres of mass and inertias from the volume of the\n"
      "model's mesh each bone carries (times the density of the physics config), capsules along\n"
      "the bones for looks. The body stands upright in its rest pose with its soles at height 0.\n"
      "Its generalised coordinates are the tracker's (tracking/inverse_dynamics.h), and mj_inverse\n"
      "on it gives the tracker's inverse-dynamics torques (tests/tracking/mjcf_export_test.cc).\n"
      "Example: mocap export-mjcf --out out/subject.xml --subject out/walk_track/summary.json --floor");
  return [options]() {
    const Eigen::Vector3d up(options->up[0], options->up[1], options->up[2]);
    if (!(up.allFinite() && up.norm() > 0)) throw InputError("--up: expected a non-zero direction x y z");
    options->mjcf.world_up = up.normalized();
    options->mjcf.joint_limits = !options->no_limits;
    if (!options->mjcf.Check()) throw InputError("export-mjcf: invalid options (see above)");
    const fs::path rig_path = options->rig.empty() ? fs::path(ConfigDir()) / "rigs" / "cmu_mb.json" : fs::path(options->rig);
    const fs::path physics_path = options->physics.empty() ? fs::path(ConfigDir()) / "physics.json" : fs::path(options->physics);
    const BodyModel model = LoadModel(options->model);
    const Rig rig(model, ReadRigConfig(rig_path));
    const PhysicsOptions physics = ReadPhysicsOptions(physics_path);
    const BodyShape shape = options->subject.empty() ? BodyShape::Mean(model) : ReadSubjectShape(model, options->subject);
    const BodyInertia inertia = ComputeBodyInertia(model, shape, physics.inertia);
    const ArticulatedBody body = MakeArticulatedBody(model, rig, shape, inertia);
    WriteFileAtomically(options->out, MjcfDocument(model, shape, rig, body, options->mjcf));
    std::printf("%s: %d bodies, %d degrees of freedom, mass %.2f kg (mesh volume %.4f m3 at %.0f kg/m3)\n",
                options->out.c_str(), model.NumBones(), body.num_coordinates, body.total_mass_kg, inertia.mesh_volume_m3,
                physics.inertia.density_kg_m3);
    return kExitOk;
  };
}

CommandRunner DefineRefine(CLI::App* command) {
  struct Options {
    std::string track;
    std::string out;
    std::string model;
    std::string rig;
    std::string physics;
    int window = -1;
    double physics_scale = -1;
    std::vector<double> up = {0, 0, 1};
  };
  auto options = std::make_shared<Options>();
  command->add_option("TRACK", options->track, "Track folder (poses/, summary.json) of mocap track")->required();
  command->add_option("--out", options->out, "Output track folder")->required();
  command->add_option("--model", options->model, "Body model file (default: the shipped model)");
  command->add_option("--rig", options->rig, "Rig config (default: configs/rigs/cmu_mb.json)");
  command->add_option("--physics-config", options->physics, "Physics config (default: configs/physics.json)");
  command->add_option("--window", options->window, "Frames refined together (overrides refine.window_frames)");
  command->add_option("--physics-scale", options->physics_scale, "Overrides refine.physics_scale");
  command->add_option("--up", options->up, "World up direction x y z")->expected(3)->capture_default_str();
  command->footer(
      "Refines a track's poses with the physics prior over a sliding window (tracking/physics_refiner.h):\n"
      "each frame held near the tracker's fit, the root's generalised force explained by contact forces at\n"
      "the contacts inferred from the motion, joint torques kept small, active contacts not sliding.\n"
      "Frames keep their fit section; contacts are inferred again on the refined motion.\n"
      "Example: mocap refine out/walk_track --out out/walk_refined && mocap eval out/walk_refined --groundtruth out/walk");
  return [options]() {
    const Eigen::Vector3d up(options->up[0], options->up[1], options->up[2]);
    if (!(up.allFinite() && up.norm() > 0)) throw InputError("--up: expected a non-zero direction x y z");
    const fs::path rig_path = options->rig.empty() ? fs::path(ConfigDir()) / "rigs" / "cmu_mb.json" : fs::path(options->rig);
    const fs::path physics_path = options->physics.empty() ? fs::path(ConfigDir()) / "physics.json" : fs::path(options->physics);
    const BodyModel model = LoadModel(options->model);
    const Rig rig(model, ReadRigConfig(rig_path));
    PhysicsOptions physics = ReadPhysicsOptions(physics_path);
    if (options->window >= 0) physics.refine.window_frames = options->window;
    if (options->physics_scale >= 0) physics.refine.physics_scale = options->physics_scale;
    if (!physics.Check()) throw InputError("refine: invalid --window or --physics-scale (see above)");
    const RefineTrackStats stats = RefineTrack(model, rig, options->track, options->out, physics, up.normalized());
    std::printf("%s: %d of %d frames refined, %.1f ms per frame\n", options->out.c_str(), stats.refined, stats.frames,
                stats.ms_per_frame);
    return kExitOk;
  };
}

}  // namespace mocap::app
