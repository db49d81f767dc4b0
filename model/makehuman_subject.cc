#include "model/makehuman_subject.h"

#include <algorithm>
#include <set>

#include "core/log.h"
#include "model/scan_corpus.h"

namespace mocap {
namespace {

Eigen::Matrix3Xd BodyColumns(const Eigen::Matrix3Xd& vertices_m) {
  return vertices_m.leftCols(kMakeHumanBodyVertices);
}

}  // namespace

MakeHumanAttributes SampleAdultAttributes(std::mt19937* random) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  MakeHumanAttributes attributes;
  attributes.gender = unit(*random) < 0.5 ? 0.15 * unit(*random) : 0.85 + 0.15 * unit(*random);
  attributes.age = 0.5 + 0.4 * unit(*random);  // 25 to 77 years
  attributes.muscle = unit(*random);
  attributes.weight = 0.1 + 0.8 * unit(*random);
  attributes.height = unit(*random);
  attributes.proportions = 0.2 + 0.6 * unit(*random);
  attributes.african = unit(*random);
  attributes.asian = unit(*random);
  attributes.caucasian = unit(*random);
  for (const char* measure : {"upperarm-length", "lowerarm-length", "upperleg-height",
                              "lowerleg-height", "neck-height", "shoulder-dist"}) {
    attributes.measures[measure] = 0.6 * (2 * unit(*random) - 1);
  }
  return attributes;
}

std::vector<std::string> CmuJointNames(const MakeHumanAssets& assets) {
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (const MakeHumanRig::Bone& bone : assets.CmuRig().bones) {
    for (const std::string& joint : {bone.head_joint, bone.tail_joint}) {
      if (seen.insert(joint).second) names.push_back(joint);
    }
  }
  return names;
}

MakeHumanSkeleton CmuSkeleton(const MakeHumanAssets& assets, const Eigen::Matrix3Xd& vertices_m) {
  return RigSkeleton(assets.CmuRig(), vertices_m);
}

MakeHumanSkeleton RigSkeleton(const MakeHumanRig& rig, const Eigen::Matrix3Xd& vertices_m) {
  MakeHumanSkeleton skeleton;
  std::vector<std::string> heads, tails;
  for (const MakeHumanRig::Bone& bone : rig.bones) {
    skeleton.bone_names.push_back(bone.name);
    skeleton.parents.push_back(bone.parent.empty() ? -1 : *rig.FindBone(bone.parent));
    heads.push_back(bone.head_joint);
    tails.push_back(bone.tail_joint);
  }
  skeleton.heads_m = RigJointPositions(rig, heads, vertices_m);
  skeleton.tails_m = RigJointPositions(rig, tails, vertices_m);
  return skeleton;
}

BodyModel MakeHumanSubjectModel(const MakeHumanAssets& assets, const Eigen::Matrix3Xd& vertices_m,
                                const std::string& name) {
  const MakeHumanSkeleton skeleton = CmuSkeleton(assets, vertices_m);
  const int num_bones = static_cast<int>(skeleton.bone_names.size());
  const int root = static_cast<int>(std::find(skeleton.parents.begin(), skeleton.parents.end(), -1) -
                                    skeleton.parents.begin());
  const Eigen::Vector3d origin = skeleton.heads_m.col(root);

  BodyModelData data;
  data.name = name;
  data.up_in_model = Eigen::Vector3d::UnitY();
  data.forward_in_model = Eigen::Vector3d::UnitZ();
  data.bone_names = skeleton.bone_names;
  data.bone_parents = skeleton.parents;
  data.mean_bone_lengths_m = skeleton.LengthsM();
  data.child_offsets = Eigen::Matrix3Xd::Zero(3, num_bones);
  for (int bone = 0; bone < num_bones; ++bone) {
    data.rest_rotations.push_back(StandardBoneRotation(skeleton.tails_m.col(bone) - skeleton.heads_m.col(bone),
                                                       data.forward_in_model, data.up_in_model));
    const int parent = skeleton.parents[bone];
    if (parent >= 0) {
      data.child_offsets.col(bone) =
          (skeleton.heads_m.col(bone) - skeleton.heads_m.col(parent)) / data.mean_bone_lengths_m[parent];
    }
  }
  data.mean_vertices_m = BodyColumns(vertices_m).colwise() - origin;
  data.length_basis = Eigen::MatrixXf::Zero(3 * kMakeHumanBodyVertices, num_bones);
  data.shape_basis = Eigen::MatrixXf::Zero(3 * kMakeHumanBodyVertices, 0);
  data.shape_stddev = Eigen::VectorXd::Zero(0);

  // Weights, kept within the seed's BFS distance of each vertex's heaviest bone.
  const KinematicTree tree(data.bone_names, data.bone_parents);
  data.weight_offsets.push_back(0);
  int dropped = 0;
  for (const auto& list : assets.CmuWeights().per_vertex) {
    const auto main = std::max_element(list.begin(), list.end(),
                                       [](const auto& a, const auto& b) { return a.second < b.second; });
    double sum = 0;
    for (const auto& [bone, weight] : list) {
      if (tree.Distance(main->first, bone) <= BodyModel::kMaxWeightBoneDistance) sum += weight;
    }
    for (const auto& [bone, weight] : list) {
      if (tree.Distance(main->first, bone) > BodyModel::kMaxWeightBoneDistance) {
        ++dropped;
        continue;
      }
      data.weight_bones.push_back(bone);
      data.weight_values.push_back(static_cast<float>(weight / sum));
    }
    data.weight_offsets.push_back(static_cast<int32_t>(data.weight_values.size()));
  }
  if (dropped > 0) spdlog::debug("MakeHumanSubjectModel: dropped {} weights beyond BFS distance 3", dropped);
  data.faces = assets.Base().body_faces;
  return BodyModel(std::move(data));
}

JointRegressor FitCmuJointRegressor(const MakeHumanAssets& assets, const std::vector<ScanPose>& poses,
                                    int num_training, int num_test, uint32_t seed,
                                    const JointRegressorOptions& options, JointRegressorReport* report) {
  const std::vector<std::string> joint_names = CmuJointNames(assets);
  const MakeHumanRig& rig = assets.CmuRig();
  std::mt19937 random(seed);
  std::vector<Eigen::Matrix3Xd> meshes, joints;
  std::vector<bool> posed;
  // The default subject at rest first: its geometry picks each joint's candidate vertices.
  std::vector<MakeHumanAttributes> subjects = {MakeHumanAttributes{}};
  for (int i = 1; i < num_training + num_test; ++i) subjects.push_back(SampleAdultAttributes(&random));
  std::uniform_int_distribution<size_t> any_pose(0, poses.empty() ? 0 : poses.size() - 1);
  for (size_t i = 0; i < subjects.size(); ++i) {
    const Eigen::Matrix3Xd vertices = assets.ShapedVertices(subjects[i]);
    if (!poses.empty() && i % 4 != 0) {
      SynthesizedScan scan = SynthesizeScan(assets, vertices, poses[any_pose(random)]);
      meshes.push_back(std::move(scan.vertices_m));
      joints.push_back(std::move(scan.cmu_joints_m));
      posed.push_back(true);
    } else {
      meshes.push_back(BodyColumns(vertices));
      joints.push_back(RigJointPositions(rig, joint_names, vertices));
      posed.push_back(false);
    }
  }
  const std::vector<Eigen::Matrix3Xd> training_meshes(meshes.begin(), meshes.begin() + num_training);
  const std::vector<Eigen::Matrix3Xd> training_joints(joints.begin(), joints.begin() + num_training);
  JointRegressor regressor = FitJointRegressor(joint_names, training_meshes, training_joints, options);

  // Joints whose group lies wholly on the body are exact as the group mean.
  int exact = 0;
  for (size_t j = 0; j < joint_names.size(); ++j) {
    const std::vector<int>& group = rig.joints.at(joint_names[j]);
    if (std::all_of(group.begin(), group.end(), [](int v) { return v < kMakeHumanBodyVertices; })) {
      regressor.weights[j].clear();
      for (int v : group) regressor.weights[j].emplace_back(v, 1.0 / group.size());
      ++exact;
    }
  }

  if (report != nullptr) {
    *report = JointRegressorReport{};
    report->num_training_subjects = num_training;
    report->num_test_subjects = num_test;
    report->num_exact_joints = exact;
    std::vector<double> joint_error(joint_names.size(), 0.0);
    double training_sum = 0;
    double test_sum = 0;
    double rest_sum = 0, posed_sum = 0;
    int rest_count = 0, posed_count = 0;
    for (size_t s = 0; s < meshes.size(); ++s) {
      const Eigen::VectorXd errors = (regressor.Apply(meshes[s]) - joints[s]).colwise().norm().transpose() * 1000;
      if (static_cast<int>(s) < num_training) {
        training_sum += errors.mean();
      } else {
        test_sum += errors.mean();
        (posed[s] ? posed_sum : rest_sum) += errors.mean();
        ++(posed[s] ? posed_count : rest_count);
        report->test_max_mm = std::max(report->test_max_mm, errors.maxCoeff());
        for (size_t j = 0; j < joint_names.size(); ++j) joint_error[j] += errors[j] / num_test;
      }
    }
    report->training_mean_mm = training_sum / std::max(1, num_training);
    report->test_mean_mm = test_sum / std::max(1, num_test);
    report->test_rest_mean_mm = rest_sum / std::max(1, rest_count);
    report->test_posed_mean_mm = posed_sum / std::max(1, posed_count);
    std::vector<size_t> order(joint_names.size());
    for (size_t j = 0; j < order.size(); ++j) order[j] = j;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return joint_error[a] > joint_error[b]; });
    for (size_t i = 0; i < std::min<size_t>(5, order.size()); ++i) {
      report->worst_joints.emplace_back(joint_names[order[i]], joint_error[order[i]]);
    }
  }
  return regressor;
}

}  // namespace mocap
