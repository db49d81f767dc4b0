// Subjects made from the MakeHuman assets: random adult attributes, the cmu_mb skeleton of a
// shaped mesh, a body model of one subject, and the body-vertex joint regressor.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "model/body_model.h"
#include "model/joint_regressor.h"
#include "model/makehuman_assets.h"

namespace mocap {

// Adult attributes spread over both sexes, short to tall, thin to heavy, muscular or not, with
// random ethnic mixes and limb-length measures.
MakeHumanAttributes SampleAdultAttributes(std::mt19937* random);

// The cmu_mb skeleton of a full shaped mesh: per bone (in rig order) head and tail positions.
struct MakeHumanSkeleton {
  std::vector<std::string> bone_names;
  std::vector<int> parents;
  Eigen::Matrix3Xd heads_m;
  Eigen::Matrix3Xd tails_m;
  Eigen::VectorXd LengthsM() const { return (tails_m - heads_m).colwise().norm().transpose(); }
};
MakeHumanSkeleton CmuSkeleton(const MakeHumanAssets& assets, const Eigen::Matrix3Xd& vertices_m);
// The same for any rig of the assets (the default rig's 163 bones, say).
MakeHumanSkeleton RigSkeleton(const MakeHumanRig& rig, const Eigen::Matrix3Xd& vertices_m);

// The unique joint names of the cmu_mb rig (bone heads and tails), in a fixed order.
std::vector<std::string> CmuJointNames(const MakeHumanAssets& assets);

// A body model of one subject: its body mesh as the template (root joint moved to the origin),
// its cmu_mb skeleton and the cmu_mb weights (weights beyond the seed's BFS distance 3 of a
// vertex's main bone dropped and the rest renormalised). It has no length or shape basis; a
// learned model (`mocap learn`) has both.
BodyModel MakeHumanSubjectModel(const MakeHumanAssets& assets, const Eigen::Matrix3Xd& vertices_m,
                                const std::string& name);

struct ScanPose;

struct JointRegressorReport {
  int num_training_subjects = 0;
  int num_test_subjects = 0;
  // Joint errors over the held-out subjects in millimetres: all, at rest, posed.
  double test_mean_mm = 0;
  double test_max_mm = 0;
  double test_rest_mean_mm = 0;
  double test_posed_mean_mm = 0;
  double training_mean_mm = 0;
  // Joints taken exactly as their vertex groups (all on the body).
  int num_exact_joints = 0;
  // The worst joints on the held-out subjects: (name, mean error mm).
  std::vector<std::pair<std::string, double>> worst_joints;
};

// Fits the cmu_mb joint regressor over body vertices on `num_training` random adult subjects
// and measures it on `num_test` others. With `poses`, three subjects in four are posed with a
// random one of them (SynthesizeScan), so that the regressor holds on posed scans too; the
// others stay at rest. Joints whose vertex groups lie on the body are taken exactly; the rest
// (joint cubes) by FitJointRegressor.
JointRegressor FitCmuJointRegressor(const MakeHumanAssets& assets, const std::vector<ScanPose>& poses,
                                    int num_training, int num_test, uint32_t seed,
                                    const JointRegressorOptions& options, JointRegressorReport* report);

}  // namespace mocap
