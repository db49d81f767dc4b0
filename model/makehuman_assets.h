// The MakeHuman assets the project uses, in one object: the base mesh, the morph targets of
// adult subjects (macro details and measures), the cmu_mb and default rigs with their weights,
// the left/right mirror map and the body-vertex joint regressor of the cmu_mb rig.
//
// They load either from the original asset folder (shared/data/makehuman layout) or from the
// project's compact pack (data/makehuman/makehuman.pack) that `mocap makehuman-pack` writes:
// targets quantised to int16 per target (a step below 25 µm) and zlib-compressed.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "model/joint_regressor.h"
#include "model/makehuman.h"

namespace mocap {

class MakeHumanAssets {
 public:
  // Reads the originals under `folder` (3dobjs/base.obj, targets/, rigs/, mesh_metadata/):
  // every adult macro-detail target and every measure target. Throws InputError on bad files.
  static MakeHumanAssets ReadOriginals(const std::filesystem::path& folder);
  // Reads a pack; throws InputError naming the file when it is not one, damaged or inconsistent.
  static MakeHumanAssets ReadPack(const std::filesystem::path& path);
  // Writes the pack atomically.
  void WritePack(const std::filesystem::path& path) const;

  const MakeHumanBaseMesh& Base() const { return base_; }
  const MakeHumanRig& CmuRig() const { return cmu_rig_; }
  const MakeHumanWeights& CmuWeights() const { return cmu_weights_; }
  const MakeHumanRig& DefaultRig() const { return default_rig_; }
  const MakeHumanWeights& DefaultWeights() const { return default_weights_; }
  // mirror[v] is the body vertex mirroring body vertex v (itself on the midline).
  const std::vector<int>& Mirror() const { return mirror_; }
  const std::map<std::string, MorphTarget>& Targets() const { return targets_; }

  // The joint regressor of the cmu_mb rig's joints over the body vertices (empty until fitted).
  const JointRegressor& Regressor() const { return regressor_; }
  void SetRegressor(JointRegressor regressor) { regressor_ = std::move(regressor); }

  // The full mesh (3 x 19,158, metres) of a subject. Helper vertices that no rig joint uses are
  // left at their base positions. Throws InputError listing targets the assets do not hold
  // (e.g. child ages, which the pack leaves out).
  Eigen::Matrix3Xd ShapedVertices(const MakeHumanAttributes& attributes) const;

  // Vertices the targets move: the body and the helper vertices of rig joints.
  const std::vector<int>& ShapedVertexSet() const { return shaped_vertices_; }

 private:
  void BuildShapedVertexSet();

  MakeHumanBaseMesh base_;
  std::map<std::string, MorphTarget> targets_;
  MakeHumanRig cmu_rig_;
  MakeHumanWeights cmu_weights_;
  MakeHumanRig default_rig_;
  MakeHumanWeights default_weights_;
  std::vector<int> mirror_;
  JointRegressor regressor_;
  std::vector<int> shaped_vertices_;
  // Rig and weight file texts, kept to write them into the pack.
  std::string cmu_rig_text_, cmu_weights_text_, default_rig_text_, default_weights_text_;
};

// Path of the shipped pack (data/makehuman/makehuman.pack under `data_dir`).
std::filesystem::path ShippedMakeHumanPack(const std::filesystem::path& data_dir);

}  // namespace mocap
