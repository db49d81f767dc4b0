// The scene the capture benchmarks share: the shipped default body walking (the CMU walk, every
// 10th frame), seen by the Pose2Sim rig scaled to 544×960.
#pragma once

#include <filesystem>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/mesh_render.h"
#include "capture/sequence_render.h"
#include "model/body_state.h"
#include "model/model_io.h"
#include "model/retarget.h"

namespace mocap {

struct Scene {
  BodyModel model;
  Calibration rig;
  std::vector<Mesh> meshes;
  std::vector<Pose> poses;  // the pose of each mesh
  MeshRenderOptions look;
};

inline const Scene& TheScene() {
  static const Scene the_scene = [] {
    const std::filesystem::path data(MOCAP_DATA_DIR);
    Scene scene{ReadBodyModel(data / "models" / "default.mbm"), {}, {}, {}, {}};
    scene.rig = ScaleCalibration(ReadCalibrationToml(data / "pose2sim" / "calibration" / "Calib_qualisys.toml"), 0.5);
    const BodyShape shape = BodyShape::Mean(scene.model);
    RetargetedClip clip = RetargetClipFile((data / "motion" / "cmu" / "12_03_walk.bvh").string(), scene.model, shape, 30);
    CentreMotion(RigFocus(scene.rig).head<2>(), &clip.poses);
    BodyState<double> state(scene.model);
    SetShape(scene.model, shape, &state);
    for (size_t f = 0; f < clip.poses.size(); f += 10) {
      SetPose(scene.model, clip.poses[f], &state);
      scene.meshes.push_back(Mesh{state.Positions(), scene.model.Data().faces});
      scene.poses.push_back(clip.poses[f]);
    }
    scene.look.face_colors_bgr = BodyFaceColors(scene.model);
    return scene;
  }();
  return the_scene;
}

}  // namespace mocap
