// Learning the body model from registered scans, as the seed's Section VII describes:
//   1. each scan's pose from landmarks (joints regressed from the scan's own vertices);
//   2. rounds of (a) skinning weights by least squares over every scan of the subjects with
//      more than one (Eq. 17–18), each vertex limited to bones within BFS distance 3;
//      (b) one template per subject by least squares (Eq. 19); (c) every scan's pose by BFGS;
//   3. the anthropometric regressor B_ℓ from bone lengths to templates (Eq. 20) and the shape
//      basis B_β, the first principal components of what it leaves.
// And the fit of a learned model to one scan (`mocap fit-scan`).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "model/body_model.h"
#include "model/joint_regressor.h"
#include "model/makehuman_assets.h"
#include "model/scan_corpus.h"
#include "model/scan_fit.h"

namespace mocap {

// What the learner needs to know about the corpus' topology: the skeleton (names, parents,
// rest orientations, child offsets of a reference subject), initial skinning weights, and the
// regressors of each bone's head and tail from scan vertices.
struct LearningRig {
  std::string name;
  BodyModelData skeleton;  // bone fields, up and forward only
  std::vector<std::vector<std::pair<int, double>>> initial_weights;  // per vertex
  std::vector<std::vector<std::pair<int, double>>> head_regressor;   // per bone
  std::vector<std::vector<std::pair<int, double>>> tail_regressor;   // per bone
  int NumVertices() const { return static_cast<int>(initial_weights.size()); }
};

// The rig of MakeHuman-topology corpora: cmu_mb skeleton of the default subject, its weights,
// and the pack's joint regressor.
LearningRig MakeHumanLearningRig(const MakeHumanAssets& assets);

enum class WeightConstraint { kPlain, kSumToOne, kNonNegative };

struct LearningOptions {
  // Rounds of steps (a)–(c); the seed found two close to convergence.
  int rounds = 2;
  // How the weights' least squares is constrained: plain (the seed), rows summing to one, or
  // summing to one and non-negative.
  WeightConstraint weights = WeightConstraint::kNonNegative;
  // Columns of the shape basis.
  int num_shape_components = 10;
  // Principal components of the training subjects' bone lengths kept in the model
  // (BodyModelData::length_components_m); over the shipped corpus the first four hold 98 % of
  // the lengths' variance (size alone 90 %). At most one fewer than the training subjects.
  int num_length_components = 4;
  // Subjects (the last ones of the index) kept out of learning and fitted with FitScan.
  int holdout_subjects = 0;
  // Ridge weight of the bone-length regression, relative to the data's scale.
  double length_ridge = 1e-4;
  // Ridge of each subject's template (Eq. 19) towards the vertex's median over the training
  // subjects, per scan, against the unit of a rigidly moved vertex. Where a vertex's bones turn
  // far apart in a scan, its blended transform nearly collapses (linear blend skinning's candy
  // wrapper) and the scan hardly determines it; unregularised, such vertices became spikes of
  // several centimetres per unit score in the shape basis. 0: the seed's plain least squares.
  double template_ridge = 0.01;
  PoseFitOptions pose;
  int threads = 0;  // 0: all cores
  bool Check() const;  // logs each violated constraint and returns false
};

struct LearningStep {
  std::string name;    // "landmarks", "weights", "templates", "poses", "basis"
  int round = 0;       // 0 for the initial and final steps
  double mean_error_mm = 0;  // mean vertex distance over training scans after the step
  double seconds = 0;
};

struct RegionError {
  std::string region;  // "hands", "feet", "head", "arms", "legs", "torso"
  double mean_mm = 0;
};

// How far the shape basis moves each vertex: per vertex, the largest displacement per unit
// score over the components. A vertex far above the rest is a spike out of the body.
struct ShapeBasisSpread {
  double max_mm = 0;
  double p99_mm = 0;  // the 99th percentile over vertices
  int worst_vertex = -1;
};
ShapeBasisSpread MeasureShapeBasisSpread(const BodyModel& model);

struct LearningReport {
  int num_subjects = 0;
  int num_scans = 0;
  int num_multi_pose_subjects = 0;
  int num_multi_pose_scans = 0;
  int num_holdout_subjects = 0;
  int num_holdout_scans = 0;
  std::vector<LearningStep> steps;
  // Training scans fitted with the final model (FitScan) and held-out scans the same way.
  double training_fit_mean_mm = 0;
  double training_fit_max_mm = 0;
  double holdout_mean_mm = 0;
  double holdout_max_mm = 0;
  std::vector<RegionError> holdout_regions;
  // Sum-to-one and non-negativity of the learned weights.
  double negative_weight_fraction = 0;
  ShapeBasisSpread shape_basis;
  // The share of the training subjects' bone-length variance each kept length component holds.
  std::vector<double> length_component_variance;
  double seconds = 0;
  double peak_memory_mb = 0;
};

// Learns a model; throws InputError before any long work for scans of differing vertex counts,
// NaN coordinates, missing files, a rig that does not fit the scans, or too few subjects for
// the requested shape components.
BodyModel LearnBodyModel(const ScanCorpusIndex& corpus, const LearningRig& rig, const LearningOptions& options,
                         LearningReport* report);

struct ScanFit {
  BodyShape shape;
  Pose pose;
  Eigen::Matrix3Xd fitted_m;        // the model's mesh after the fit (3 x V)
  Eigen::VectorXd vertex_errors_m;  // per vertex distance to the scan
  double mean_mm = 0;
  double max_mm = 0;
};

// Fits bone lengths, shape and pose of a learned model (with landmark regressors) to a scan of
// its topology: lengths from the regressed bones, pose from landmarks then vertices, then
// alternating the pose (BFGS) with lengths and shape together (linear least squares, the
// lengths held near the regressed ones). Throws InputError when the scan's vertex count differs or the
// model has no landmark regressors.
ScanFit FitScan(const BodyModel& model, const Eigen::Matrix3Xd& scan_m, const PoseFitOptions& options);

// Mean vertex errors over body regions (by each vertex's main bone name).
std::vector<RegionError> RegionErrors(const BodyModel& model, const Eigen::VectorXd& vertex_errors_m);

}  // namespace mocap
