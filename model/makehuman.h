// The MakeHuman (CC0) body assets: base mesh, morph targets, rigs and skinning weights, and
// subjects made from MakeHuman's attributes by its macro blending. Distances are converted from
// MakeHuman's decimetres to metres on reading. The asset files' facts are in
// data/makehuman/README.md.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace mocap {

// MakeHuman's base mesh "hm08": vertices 0 .. kMakeHumanBodyVertices-1 are the body, the rest
// helper geometry (clothes helpers and the joint cubes that anchor rig joints).
inline constexpr int kMakeHumanBodyVertices = 13380;
inline constexpr int kMakeHumanAllVertices = 19158;
inline constexpr double kMetresPerMakeHumanUnit = 0.1;

struct MakeHumanBaseMesh {
  // Every vertex of base.obj in metres (3 x 19,158), Y up, facing +Z.
  Eigen::Matrix3Xd vertices_m;
  // Faces of the "body" group (quads), indices into vertices_m.
  std::vector<std::vector<int>> body_faces;
};

// Reads base.obj; throws InputError naming the file and line of a malformed record or a vertex
// count other than 19,158.
MakeHumanBaseMesh ReadMakeHumanBaseMesh(const std::filesystem::path& path);

// A sparse morph target: displacements (metres) of some vertices.
struct MorphTarget {
  std::vector<int> vertices;
  Eigen::Matrix3Xd offsets_m;
};

// Reads a .target file (`index dx dy dz` per line, '#' comments); throws InputError with file
// and line for a malformed line or an index outside [0, num_vertices).
MorphTarget ReadMorphTarget(const std::filesystem::path& path, int num_vertices = kMakeHumanAllVertices);

// A MakeHuman rig (.mhskel): joints as vertex groups, bones between a head and a tail joint.
struct MakeHumanRig {
  struct Bone {
    std::string name;
    std::string parent;  // empty for a root
    std::string head_joint;
    std::string tail_joint;
    // Default-rig bones this bone stands for (reduced rigs such as cmu_mb name them).
    std::vector<std::string> reference;
  };
  std::string name;
  // Bones with every parent before its children.
  std::vector<Bone> bones;
  // Joint name -> vertex indices (into the full base mesh) whose mean is the joint.
  std::map<std::string, std::vector<int>> joints;

  std::optional<int> FindBone(const std::string& name) const;
};

// Reads a .mhskel file; throws InputError naming the file and the bone or joint at fault
// (missing parent, unknown joint, vertex index out of range, cycles).
MakeHumanRig ReadMakeHumanRig(const std::filesystem::path& path);
// The same from the file's text; `file` names it in errors.
MakeHumanRig ParseMakeHumanRig(const std::string& text, const std::string& file);

// Skinning weights of a rig: per vertex, (bone index, weight) pairs normalised to sum to 1.
struct MakeHumanWeights {
  // One list per vertex of the body (13,380); bone indices refer to the rig's bones.
  std::vector<std::vector<std::pair<int, double>>> per_vertex;
};

// Reads a .mhw or weights.*.json file for `rig`. Weights of bones the rig lacks are an error;
// per-vertex sums (0.954–1.063 in the shipped files) are normalised to 1. Body vertices with no
// weight at all are an error.
MakeHumanWeights ReadMakeHumanWeights(const std::filesystem::path& path, const MakeHumanRig& rig);
// The same from the file's text; `file` names it in errors.
MakeHumanWeights ParseMakeHumanWeights(const std::string& text, const std::string& file,
                                       const MakeHumanRig& rig);

// Joint positions (3 x joints, metres) of a rig on a full (19,158-vertex) mesh: the means of
// the joints' vertex groups, in the order of `joint_names`.
Eigen::Matrix3Xd RigJointPositions(const MakeHumanRig& rig, const std::vector<std::string>& joint_names,
                                   const Eigen::Matrix3Xd& vertices_m);

// MakeHuman's macro attributes, each in [0, 1] (MakeHuman's slider values).
struct MakeHumanAttributes {
  // 0 female, 1 male.
  double gender = 0.5;
  // 0 baby (1 year), 0.1875 child (10), 0.5 young (25), 1 old (90 years).
  double age = 0.5;
  double muscle = 0.5;
  double weight = 0.5;
  // 0.5 is neutral; the max-height target has weight max(0, 2h − 1), the min one max(0, 1 − 2h).
  double height = 0.5;
  // 0.5 is neutral; "ideal" proportions towards 1, "uncommon" towards 0.
  double proportions = 0.5;
  // Ethnic mix (african, asian, caucasian), normalised to sum to 1 when any is positive; all 0
  // (the default) leaves the base mesh's own form, which is the 1.666 m default subject.
  double african = 0;
  double asian = 0;
  double caucasian = 0;
  // Measure sliders in [−1, 1] by measure name ("upperarm-length", "upperleg-height", ...):
  // v applies measure-<name>-incr with weight v, or -decr with weight −v.
  std::map<std::string, double> measures;

  // Age in years of the `age` slider (piecewise linear between the anchors).
  double AgeYears() const;
  bool Check() const;  // logs each violated constraint and returns false
};

// The targets (names relative to the targets folder, without ".target") and weights that
// MakeHuman's macro blending gives to `attributes`; zero weights are left out.
std::vector<std::pair<std::string, double>> MacroTargetWeights(const MakeHumanAttributes& attributes);

// The measure names that have incr/decr targets.
const std::vector<std::string>& MakeHumanMeasureNames();

}  // namespace mocap
