#include "model/learning.h"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include <Eigen/Dense>

#include "core/error.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "model/makehuman_subject.h"
#include "model/mesh_io.h"
#include "model/skinning.h"

namespace mocap {
namespace {

using Matrix34 = Eigen::Matrix<double, 3, 4>;
using WeightRows = std::vector<std::vector<std::pair<int, double>>>;

// FitScan: rounds of pose, then lengths and shape; prior weights per vertex (m² per unit²).
constexpr int kScanFitRounds = 4;
constexpr double kLengthPrior = 1e-2;
constexpr double kShapePrior = 1e-6;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

double PeakMemoryMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

Eigen::Matrix3Xd Regress(const WeightRows& regressor, const Eigen::Matrix3Xd& vertices) {
  Eigen::Matrix3Xd points = Eigen::Matrix3Xd::Zero(3, static_cast<Eigen::Index>(regressor.size()));
  for (size_t i = 0; i < regressor.size(); ++i) {
    for (const auto& [vertex, weight] : regressor[i]) points.col(static_cast<Eigen::Index>(i)) += weight * vertices.col(vertex);
  }
  return points;
}

// A model over the rig's skeleton with the given weights, template and bases: the scaffold
// whose kinematics and weights the steps use.
BodyModel Scaffold(const LearningRig& rig, const WeightRows& weights, const Eigen::Matrix3Xd& template_m,
                   const Eigen::VectorXd& mean_lengths_m, const std::vector<std::vector<int>>& faces) {
  BodyModelData data = rig.skeleton;
  data.mean_bone_lengths_m = mean_lengths_m;
  data.mean_vertices_m = template_m;
  const Eigen::Index rows = 3 * template_m.cols();
  data.length_basis = Eigen::MatrixXf::Zero(rows, static_cast<Eigen::Index>(data.bone_names.size()));
  data.shape_basis = Eigen::MatrixXf::Zero(rows, 0);
  data.shape_stddev = Eigen::VectorXd::Zero(0);
  data.weight_offsets = {0};
  for (const auto& row : weights) {
    for (const auto& [bone, weight] : row) {
      data.weight_bones.push_back(bone);
      data.weight_values.push_back(static_cast<float>(weight));
    }
    data.weight_offsets.push_back(static_cast<int32_t>(data.weight_values.size()));
  }
  data.faces = faces;
  data.head_regressor = rig.head_regressor;
  data.tail_regressor = rig.tail_regressor;
  return BodyModel(std::move(data));
}

// Keeps a weight row valid for BodyModel: bones within BFS distance 3 of its heaviest bone,
// sums to one, tiny entries dropped.
std::vector<std::pair<int, double>> CleanRow(const KinematicTree& tree, std::vector<std::pair<int, double>> row) {
  auto heaviest = std::max_element(row.begin(), row.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  const int main_bone = heaviest->first;
  std::vector<std::pair<int, double>> kept;
  double sum = 0;
  for (const auto& [bone, weight] : row) {
    if (std::abs(weight) < 1e-5 || tree.Distance(main_bone, bone) > BodyModel::kMaxWeightBoneDistance) continue;
    kept.emplace_back(bone, weight);
    sum += weight;
  }
  for (auto& entry : kept) entry.second /= sum;
  return kept;
}

// Least squares with an optional sum-to-one constraint (KKT) and optional non-negativity
// (active set: the most negative weight leaves until none is left).
Eigen::VectorXd SolveWeights(const Eigen::MatrixXd& normal, const Eigen::VectorXd& right, WeightConstraint constraint) {
  const int n = static_cast<int>(normal.rows());
  std::vector<bool> active(n, true);
  for (int attempt = 0; attempt <= n; ++attempt) {
    std::vector<int> index;
    for (int i = 0; i < n; ++i) {
      if (active[i]) index.push_back(i);
    }
    const int m = static_cast<int>(index.size());
    Eigen::VectorXd solution = Eigen::VectorXd::Zero(n);
    if (constraint == WeightConstraint::kPlain) {
      Eigen::MatrixXd a(m, m);
      Eigen::VectorXd b(m);
      for (int i = 0; i < m; ++i) {
        b[i] = right[index[i]];
        for (int j = 0; j < m; ++j) a(i, j) = normal(index[i], index[j]);
      }
      const Eigen::VectorXd x = a.ldlt().solve(b);
      for (int i = 0; i < m; ++i) solution[index[i]] = x[i];
      return solution;
    }
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(m + 1, m + 1);
    Eigen::VectorXd rhs(m + 1);
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < m; ++j) kkt(i, j) = normal(index[i], index[j]);
      kkt(i, m) = kkt(m, i) = 1;
      rhs[i] = right[index[i]];
    }
    rhs[m] = 1;
    const Eigen::VectorXd x = kkt.fullPivLu().solve(rhs);
    for (int i = 0; i < m; ++i) solution[index[i]] = x[i];
    if (constraint == WeightConstraint::kSumToOne) return solution;
    int most_negative = -1;
    for (int i = 0; i < n; ++i) {
      if (active[i] && solution[i] < -1e-9 && (most_negative < 0 || solution[i] < solution[most_negative])) most_negative = i;
    }
    if (most_negative < 0 || m == 1) return solution.cwiseMax(0.0);
    active[most_negative] = false;
  }
  return Eigen::VectorXd::Zero(n);
}

struct Scan {
  int subject = 0;
  Eigen::Matrix3Xd vertices_m;
  Pose pose;
  std::vector<Matrix34> transforms;  // of the current pose and lengths
};

struct Subject {
  std::string id;
  std::vector<int> scans;
  Eigen::VectorXd lengths_m;
  Eigen::Matrix3Xd template_m;
};

// Mean vertex error (metres) of every scan in `scan_indices` for the current state.
double MeanError(const BodyModel& scaffold, const std::vector<Subject>& subjects, const std::vector<Scan>& scans,
                 const std::vector<int>& scan_indices, int threads) {
  std::vector<double> errors(scan_indices.size());
  ParallelFor(static_cast<int>(scan_indices.size()), threads, [&](int i) {
    const Scan& scan = scans[scan_indices[i]];
    const Subject& subject = subjects[scan.subject];
    errors[i] = (SkinTemplate(scaffold, subject.lengths_m, subject.template_m, scan.pose) - scan.vertices_m)
                    .colwise().norm().mean();
  });
  double sum = 0;
  for (double error : errors) sum += error;
  return sum / std::max<size_t>(1, errors.size());
}

// Each vertex coordinate's median over the templates of the first `count` subjects.
Eigen::Matrix3Xd MedianTemplate(const std::vector<Subject>& subjects, int count) {
  Eigen::Matrix3Xd median(3, subjects.front().template_m.cols());
  std::vector<double> values(count);
  for (Eigen::Index i = 0; i < median.size(); ++i) {
    for (int s = 0; s < count; ++s) values[s] = subjects[s].template_m.data()[i];
    const auto middle = values.begin() + count / 2;
    std::nth_element(values.begin(), middle, values.end());
    median.data()[i] = *middle;
  }
  return median;
}

}  // namespace

bool LearningOptions::Check() const {
  bool ok = true;
  auto require = [&ok](bool condition, const char* message) {
    if (!condition) {
      spdlog::error("learning: {}", message);
      ok = false;
    }
  };
  require(rounds >= 1, "rounds must be at least 1");
  require(num_shape_components >= 0, "shape components must be >= 0");
  require(num_length_components >= 0, "length components must be >= 0");
  require(holdout_subjects >= 0, "held-out subjects must be >= 0");
  require(length_ridge >= 0, "length ridge must be >= 0");
  require(template_ridge >= 0, "template ridge must be >= 0");
  require(threads >= 0, "threads must be >= 0");
  return ok && pose.Check();
}

LearningRig MakeHumanLearningRig(const MakeHumanAssets& assets) {
  const Eigen::Matrix3Xd vertices = assets.ShapedVertices(MakeHumanAttributes{});
  const BodyModel reference = MakeHumanSubjectModel(assets, vertices, "MakeHuman default subject");
  LearningRig rig;
  rig.name = "MakeHuman cmu_mb (pack regressor)";
  const BodyModelData& data = reference.Data();
  rig.skeleton.up_in_model = data.up_in_model;
  rig.skeleton.forward_in_model = data.forward_in_model;
  rig.skeleton.bone_names = data.bone_names;
  rig.skeleton.bone_parents = data.bone_parents;
  rig.skeleton.rest_rotations = data.rest_rotations;
  rig.skeleton.child_offsets = data.child_offsets;
  for (int v = 0; v < reference.NumVertices(); ++v) {
    std::vector<std::pair<int, double>> row;
    for (int k = data.weight_offsets[v]; k < data.weight_offsets[v + 1]; ++k) row.emplace_back(data.weight_bones[k], data.weight_values[k]);
    rig.initial_weights.push_back(std::move(row));
  }
  const JointRegressor& regressor = assets.Regressor();
  auto joint_row = [&](const std::string& joint) {
    const auto it = std::find(regressor.joint_names.begin(), regressor.joint_names.end(), joint);
    if (it == regressor.joint_names.end()) throw InputError("MakeHuman pack: the regressor lacks joint " + joint);
    return regressor.weights[it - regressor.joint_names.begin()];
  };
  for (const std::string& bone : data.bone_names) {
    const MakeHumanRig::Bone& spec = assets.CmuRig().bones[*assets.CmuRig().FindBone(bone)];
    rig.head_regressor.push_back(joint_row(spec.head_joint));
    rig.tail_regressor.push_back(joint_row(spec.tail_joint));
  }
  return rig;
}

std::vector<RegionError> RegionErrors(const BodyModel& model, const Eigen::VectorXd& vertex_errors_m) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> regions = {
      {"hands", {"Hand", "Finger", "Thumb"}}, {"feet", {"Foot", "Toe"}}, {"head", {"Head", "Neck"}},
      {"arms", {"Arm", "Shoulder"}},          {"legs", {"UpLeg", "Leg"}}, {"torso", {"Hips", "Back", "Spine", "HipJoint"}}};
  std::vector<RegionError> result;
  std::vector<bool> assigned(model.NumVertices(), false);
  for (const auto& [region, keys] : regions) {
    double sum = 0;
    int count = 0;
    for (int v = 0; v < model.NumVertices(); ++v) {
      if (assigned[v]) continue;
      const std::string& bone = model.Tree().Name(model.MainBones()[v]);
      if (std::none_of(keys.begin(), keys.end(), [&](const std::string& key) { return bone.find(key) != std::string::npos; })) continue;
      assigned[v] = true;
      sum += vertex_errors_m[v];
      ++count;
    }
    if (count > 0) result.push_back({region, 1000 * sum / count});
  }
  return result;
}

ScanFit FitScan(const BodyModel& model, const Eigen::Matrix3Xd& scan_m, const PoseFitOptions& options) {
  const BodyModelData& data = model.Data();
  if (scan_m.cols() != model.NumVertices()) {
    throw InputError("the scan has " + std::to_string(scan_m.cols()) + " vertices, the model " +
                     std::to_string(model.NumVertices()));
  }
  if (data.head_regressor.empty() || data.tail_regressor.empty()) {
    throw InputError("model '" + model.Name() + "' has no landmark regressors (learn it with `mocap learn`)");
  }
  if (!scan_m.allFinite()) throw InputError("the scan holds non-finite coordinates");
  ScanFit fit;
  const Eigen::Matrix3Xd heads = Regress(data.head_regressor, scan_m);
  const Eigen::Matrix3Xd tails = Regress(data.tail_regressor, scan_m);
  fit.shape = BodyShape::Mean(model);
  fit.shape.bone_lengths_m = (tails - heads).colwise().norm().transpose();
  auto make_template = [&]() {
    Eigen::VectorXd flat = Eigen::Map<const Eigen::VectorXd>(data.mean_vertices_m.data(), data.mean_vertices_m.size()) +
                           data.length_basis.cast<double>() * (fit.shape.bone_lengths_m - data.mean_bone_lengths_m);
    if (model.NumShapeComponents() > 0) flat += data.shape_basis.cast<double>() * fit.shape.shape;
    return Eigen::Matrix3Xd(Eigen::Map<const Eigen::Matrix3Xd>(flat.data(), 3, model.NumVertices()));
  };
  fit.pose = FitPoseToJoints(model, fit.shape.bone_lengths_m, heads, tails, options, nullptr);
  // Alternation: the pose by BFGS given the body, then bone lengths and shape together by linear
  // least squares given the pose's skinning transforms. The lengths are held near the regressed
  // ones by a prior (the surface alone does not see every bone, e.g. the hip offsets), the shape
  // by a weak unit-Gaussian prior.
  const Eigen::VectorXd regressed_lengths = fit.shape.bone_lengths_m;
  const int num_bones = model.NumBones();
  const int num_components = model.NumShapeComponents();
  const int unknowns = num_bones + num_components;
  const double vertices = model.NumVertices();
  for (int iteration = 0; iteration < kScanFitRounds; ++iteration) {
    FitPoseToMesh(model, fit.shape.bone_lengths_m, make_template(), scan_m, options, &fit.pose);
    const std::vector<Matrix34> transforms = SkinningTransformsOf(model, fit.shape.bone_lengths_m, fit.pose);
    Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(unknowns, unknowns);
    Eigen::VectorXd right = Eigen::VectorXd::Zero(unknowns);
    normal.diagonal().head(num_bones).setConstant(kLengthPrior * vertices);
    right.head(num_bones) = kLengthPrior * vertices * (regressed_lengths - data.mean_bone_lengths_m);
    normal.diagonal().tail(num_components).setConstant(kShapePrior * vertices);
    Eigen::MatrixXd columns(3, unknowns);
    for (int v = 0; v < model.NumVertices(); ++v) {
      Matrix34 blended = Matrix34::Zero();
      for (int k = data.weight_offsets[v]; k < data.weight_offsets[v + 1]; ++k) {
        blended += static_cast<double>(data.weight_values[k]) * transforms[data.weight_bones[k]];
      }
      const Eigen::Matrix3d linear = blended.leftCols<3>();
      columns.leftCols(num_bones) = linear * data.length_basis.middleRows(3 * v, 3).cast<double>();
      if (num_components > 0) {
        columns.rightCols(num_components) = linear * data.shape_basis.middleRows(3 * v, 3).cast<double>();
      }
      const Eigen::Vector3d target = scan_m.col(v) - blended.col(3) - linear * data.mean_vertices_m.col(v);
      normal.noalias() += columns.transpose() * columns;
      right.noalias() += columns.transpose() * target;
    }
    const Eigen::VectorXd solution = normal.ldlt().solve(right);
    fit.shape.bone_lengths_m = data.mean_bone_lengths_m + solution.head(num_bones);
    fit.shape.shape = solution.tail(num_components);
  }
  FitPoseToMesh(model, fit.shape.bone_lengths_m, make_template(), scan_m, options, &fit.pose);
  fit.fitted_m = SkinTemplate(model, fit.shape.bone_lengths_m, make_template(), fit.pose);
  fit.vertex_errors_m = (fit.fitted_m - scan_m).colwise().norm().transpose();
  fit.mean_mm = 1000 * fit.vertex_errors_m.mean();
  fit.max_mm = 1000 * fit.vertex_errors_m.maxCoeff();
  return fit;
}

BodyModel LearnBodyModel(const ScanCorpusIndex& corpus, const LearningRig& rig, const LearningOptions& options,
                         LearningReport* report) {
  if (!options.Check()) throw InputError("learn: invalid options (see above)");
  const auto start = std::chrono::steady_clock::now();
  *report = LearningReport{};
  const int num_bones = static_cast<int>(rig.skeleton.bone_names.size());
  const KinematicTree tree(rig.skeleton.bone_names, rig.skeleton.bone_parents);

  // Every check before the long work: the split, the sizes, then each scan's file.
  const int num_subjects = static_cast<int>(corpus.subjects.size());
  const int training_subjects = num_subjects - options.holdout_subjects;
  if (training_subjects < options.num_shape_components + 1) {
    throw InputError(corpus.folder.string() + ": " + std::to_string(training_subjects) +
                     " training subjects cannot give " + std::to_string(options.num_shape_components) +
                     " shape components (at least one more subject than components is needed)");
  }
  std::vector<Subject> subjects(num_subjects);
  std::vector<Scan> scans;
  std::vector<std::vector<int>> faces;
  for (int s = 0; s < num_subjects; ++s) {
    subjects[s].id = corpus.subjects[s].id;
    for (const auto& path : corpus.subjects[s].scans) {
      Mesh mesh = ReadMesh(path);
      if (mesh.vertices.cols() != rig.NumVertices()) {
        throw InputError(path.string() + ": " + std::to_string(mesh.vertices.cols()) + " vertices, the rig " +
                         rig.name + " and the other scans have " + std::to_string(rig.NumVertices()));
      }
      if (faces.empty()) faces = mesh.faces;
      subjects[s].scans.push_back(static_cast<int>(scans.size()));
      scans.push_back(Scan{s, std::move(mesh.vertices), Pose{}, {}});
    }
  }
  std::vector<int> training_scans, multi_pose_scans, holdout_scans;
  for (int s = 0; s < num_subjects; ++s) {
    for (int scan : subjects[s].scans) {
      if (s >= training_subjects) {
        holdout_scans.push_back(scan);
        continue;
      }
      training_scans.push_back(scan);
      if (subjects[s].scans.size() > 1) multi_pose_scans.push_back(scan);
    }
    if (s < training_subjects && subjects[s].scans.size() > 1) ++report->num_multi_pose_subjects;
  }
  if (multi_pose_scans.empty()) {
    throw InputError(corpus.folder.string() + ": no training subject has more than one scan; the weights need some");
  }
  report->num_subjects = training_subjects;
  report->num_scans = static_cast<int>(training_scans.size());
  report->num_multi_pose_scans = static_cast<int>(multi_pose_scans.size());
  report->num_holdout_subjects = options.holdout_subjects;
  report->num_holdout_scans = static_cast<int>(holdout_scans.size());

  auto record = [&](const std::string& name, int round, double error_m, std::chrono::steady_clock::time_point step_start) {
    report->steps.push_back({name, round, 1000 * error_m, SecondsSince(step_start)});
    spdlog::info("learn: {} (round {}): mean vertex error {:.2f} mm, {:.1f} s", name, round, 1000 * error_m,
                 SecondsSince(step_start));
  };

  // 1. Landmarks: bone lengths per subject from the regressed joints, a pose per scan.
  auto step_start = std::chrono::steady_clock::now();
  std::vector<Eigen::Matrix3Xd> heads(scans.size()), tails(scans.size());
  for (size_t i = 0; i < scans.size(); ++i) {
    heads[i] = Regress(rig.head_regressor, scans[i].vertices_m);
    tails[i] = Regress(rig.tail_regressor, scans[i].vertices_m);
  }
  for (Subject& subject : subjects) {
    subject.lengths_m = Eigen::VectorXd::Zero(num_bones);
    for (int scan : subject.scans) subject.lengths_m += (tails[scan] - heads[scan]).colwise().norm().transpose();
    subject.lengths_m /= static_cast<double>(subject.scans.size());
  }
  Eigen::VectorXd mean_lengths = Eigen::VectorXd::Zero(num_bones);
  for (int s = 0; s < training_subjects; ++s) mean_lengths += subjects[s].lengths_m / training_subjects;
  WeightRows weights = rig.initial_weights;
  for (auto& row : weights) row = CleanRow(tree, row);
  BodyModel scaffold = Scaffold(rig, weights, scans.front().vertices_m, mean_lengths, faces);
  {
    Progress progress("learn: landmarks", "scans", static_cast<int64_t>(scans.size()));
    ParallelFor(static_cast<int>(scans.size()), options.threads, [&](int i) {
      scans[i].pose = FitPoseToJoints(scaffold, subjects[scans[i].subject].lengths_m, heads[i], tails[i], options.pose, nullptr);
      progress.Advance();
    });
  }

  // Templates given the current weights and the transforms of the current poses (Eq. 19), one
  // subject at a time; `ridged`: with the ridge towards the training subjects' median of the
  // templates solved before (LearningOptions::template_ridge), so the first solve runs twice.
  auto update_transforms = [&]() {
    ParallelFor(static_cast<int>(scans.size()), options.threads, [&](int i) {
      scans[i].transforms = SkinningTransformsOf(scaffold, subjects[scans[i].subject].lengths_m, scans[i].pose);
    });
  };
  const bool with_ridge = options.template_ridge > 0;
  auto solve_templates = [&](bool ridged) {
    const Eigen::Matrix3Xd median = ridged ? MedianTemplate(subjects, training_subjects) : Eigen::Matrix3Xd();
    ParallelFor(num_subjects, options.threads, [&](int s) {
      Subject& subject = subjects[s];
      subject.template_m.resize(3, rig.NumVertices());
      for (int v = 0; v < rig.NumVertices(); ++v) {
        Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
        Eigen::Vector3d right = Eigen::Vector3d::Zero();
        for (int scan : subject.scans) {
          Matrix34 blended = Matrix34::Zero();
          for (const auto& [bone, weight] : weights[v]) blended += weight * scans[scan].transforms[bone];
          const Eigen::Matrix3d linear = blended.leftCols<3>();
          normal += linear.transpose() * linear;
          right += linear.transpose() * (scans[scan].vertices_m.col(v) - blended.col(3));
        }
        if (ridged) {
          const double ridge = options.template_ridge * static_cast<double>(subject.scans.size());
          normal.diagonal().array() += ridge;
          right += ridge * median.col(v);
        }
        subject.template_m.col(v) = normal.ldlt().solve(right);
      }
    });
  };
  update_transforms();
  solve_templates(false);
  if (with_ridge) solve_templates(true);
  record("landmarks", 0, MeanError(scaffold, subjects, scans, training_scans, options.threads), step_start);

  for (int round = 1; round <= options.rounds; ++round) {
    // (a) Weights (Eq. 17–18): per vertex, over every scan of the multi-pose subjects.
    step_start = std::chrono::steady_clock::now();
    update_transforms();
    std::vector<int> main_bone(rig.NumVertices());
    for (int v = 0; v < rig.NumVertices(); ++v) main_bone[v] = scaffold.MainBones()[v];
    WeightRows new_weights(rig.NumVertices());
    ParallelFor(rig.NumVertices(), options.threads, [&](int v) {
      const std::vector<int> bones = tree.BonesWithin(main_bone[v], BodyModel::kMaxWeightBoneDistance);
      const int n = static_cast<int>(bones.size());
      Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(n, n);
      Eigen::VectorXd right = Eigen::VectorXd::Zero(n);
      Eigen::Matrix3Xd columns(3, n);
      for (int scan : multi_pose_scans) {
        const Eigen::Vector4d point = subjects[scans[scan].subject].template_m.col(v).homogeneous();
        for (int i = 0; i < n; ++i) columns.col(i) = scans[scan].transforms[bones[i]] * point;
        normal.noalias() += columns.transpose() * columns;
        right.noalias() += columns.transpose() * scans[scan].vertices_m.col(v);
      }
      // A small ridge towards the current weights keeps bones that never move apart determined.
      Eigen::VectorXd current = Eigen::VectorXd::Zero(n);
      for (const auto& [bone, weight] : weights[v]) {
        const auto it = std::find(bones.begin(), bones.end(), bone);
        if (it != bones.end()) current[it - bones.begin()] = weight;
      }
      const double ridge = 1e-6 * normal.trace() / n;
      normal.diagonal().array() += ridge;
      right += ridge * current;
      const Eigen::VectorXd solution = SolveWeights(normal, right, options.weights);
      std::vector<std::pair<int, double>> row;
      for (int i = 0; i < n; ++i) {
        if (solution[i] != 0) row.emplace_back(bones[i], solution[i]);
      }
      new_weights[v] = row.empty() ? weights[v] : CleanRow(tree, row);
    });
    weights = std::move(new_weights);
    scaffold = Scaffold(rig, weights, scans.front().vertices_m, mean_lengths, faces);
    update_transforms();
    record("weights", round, MeanError(scaffold, subjects, scans, training_scans, options.threads), step_start);

    // (b) Templates (Eq. 19), with the transforms updated after the weights.
    step_start = std::chrono::steady_clock::now();
    solve_templates(with_ridge);
    record("templates", round, MeanError(scaffold, subjects, scans, training_scans, options.threads), step_start);

    // (c) Poses by BFGS, every scan independently.
    step_start = std::chrono::steady_clock::now();
    {
      Progress progress("learn: poses round " + std::to_string(round), "scans", static_cast<int64_t>(scans.size()));
      ParallelFor(static_cast<int>(scans.size()), options.threads, [&](int i) {
        const Subject& subject = subjects[scans[i].subject];
        FitPoseToMesh(scaffold, subject.lengths_m, subject.template_m, scans[i].vertices_m, options.pose, &scans[i].pose);
        progress.Advance();
      });
    }
    record("poses", round, MeanError(scaffold, subjects, scans, training_scans, options.threads), step_start);
  }

  // 3. B_ℓ by ridge least squares from lengths to templates (Eq. 20), then B_β by PCA of the
  // residual. Templates are aligned rest-pose meshes with the root at the origin.
  step_start = std::chrono::steady_clock::now();
  const Eigen::Index dims = 3 * static_cast<Eigen::Index>(rig.NumVertices());
  Eigen::MatrixXd templates(dims, training_subjects);
  Eigen::MatrixXd lengths(num_bones, training_subjects);
  for (int s = 0; s < training_subjects; ++s) {
    templates.col(s) = Eigen::Map<const Eigen::VectorXd>(subjects[s].template_m.data(), dims);
    lengths.col(s) = subjects[s].lengths_m;
  }
  const Eigen::VectorXd mean_template = templates.rowwise().mean();
  const Eigen::MatrixXd centred_templates = templates.colwise() - mean_template;
  const Eigen::MatrixXd centred_lengths = lengths.colwise() - mean_lengths;
  Eigen::MatrixXd gram = centred_lengths * centred_lengths.transpose();
  gram.diagonal().array() += options.length_ridge * gram.trace() / num_bones + 1e-12;
  const Eigen::MatrixXd length_basis = centred_templates * centred_lengths.transpose() * gram.inverse();
  const Eigen::MatrixXd residual = centred_templates - length_basis * centred_lengths;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(residual.transpose() * residual);
  const int components = options.num_shape_components;
  Eigen::MatrixXd shape_basis(dims, components);
  for (int k = 0; k < components; ++k) {
    const int column = training_subjects - 1 - k;  // eigenvalues ascend
    const double variance = std::max(eigen.eigenvalues()[column], 1e-30);
    // Scaled so that the training subjects' scores have unit standard deviation.
    shape_basis.col(k) = residual * eigen.eigenvectors().col(column) / std::sqrt(variance) *
                         std::sqrt(variance / std::max(1, training_subjects - 1));
  }

  // The subjects' proportions: principal components of their lengths, each scaled by its
  // standard deviation and signed so that its lengths sum to >= 0 (the first grows the body).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> length_eigen(centred_lengths * centred_lengths.transpose() /
                                                                    std::max(1, training_subjects - 1));
  // (Optional for the model: fewer when the subjects span fewer.)
  const int length_components = std::min({options.num_length_components, num_bones, training_subjects - 1});
  if (length_components < options.num_length_components) {
    spdlog::warn("learn: {} training subjects give {} length components, not {}", training_subjects, length_components,
                 options.num_length_components);
  }
  Eigen::MatrixXd length_components_m(num_bones, length_components);
  const double length_variance = std::max(length_eigen.eigenvalues().sum(), 1e-30);
  report->length_component_variance.clear();
  for (int k = 0; k < length_components; ++k) {
    const int column = num_bones - 1 - k;  // eigenvalues ascend
    const double variance = std::max(length_eigen.eigenvalues()[column], 0.0);
    Eigen::VectorXd direction = length_eigen.eigenvectors().col(column);
    if (direction.sum() < 0) direction = -direction;
    length_components_m.col(k) = direction * std::sqrt(variance);
    report->length_component_variance.push_back(variance / length_variance);
  }

  BodyModelData data = rig.skeleton;
  data.name = "learned from " + corpus.folder.filename().string() + " (" + std::to_string(training_subjects) +
              " subjects, " + std::to_string(training_scans.size()) + " scans, rig " + rig.name + ")";
  data.mean_bone_lengths_m = mean_lengths;
  data.mean_vertices_m = Eigen::Map<const Eigen::Matrix3Xd>(mean_template.data(), 3, rig.NumVertices());
  data.length_basis = length_basis.cast<float>();
  data.shape_basis = shape_basis.cast<float>();
  data.shape_stddev = Eigen::VectorXd::Ones(components);
  data.length_components_m = length_components_m;
  data.weight_offsets = {0};
  int negative = 0;
  for (const auto& row : weights) {
    for (const auto& [bone, weight] : row) {
      data.weight_bones.push_back(bone);
      data.weight_values.push_back(static_cast<float>(weight));
      if (weight < 0) ++negative;
    }
    data.weight_offsets.push_back(static_cast<int32_t>(data.weight_values.size()));
  }
  report->negative_weight_fraction = static_cast<double>(negative) / std::max<size_t>(1, data.weight_values.size());
  data.faces = faces;
  data.head_regressor = rig.head_regressor;
  data.tail_regressor = rig.tail_regressor;
  BodyModel model(std::move(data));
  report->steps.push_back({"basis", 0, 0, SecondsSince(step_start)});

  // The learned model judged like any user would: fit-scan on training and held-out scans.
  auto fit_all = [&](const std::vector<int>& which, double* mean_mm, double* max_mm, Eigen::VectorXd* vertex_sum) {
    std::vector<ScanFit> fits(which.size());
    Progress progress("learn: fit-scan", "scans", static_cast<int64_t>(which.size()));
    ParallelFor(static_cast<int>(which.size()), options.threads, [&](int i) {
      fits[i] = FitScan(model, scans[which[i]].vertices_m, options.pose);
      progress.Advance();
    });
    *mean_mm = 0;
    *max_mm = 0;
    if (vertex_sum != nullptr) *vertex_sum = Eigen::VectorXd::Zero(model.NumVertices());
    for (const ScanFit& fit : fits) {
      *mean_mm += fit.mean_mm / fits.size();
      *max_mm = std::max(*max_mm, fit.max_mm);
      if (vertex_sum != nullptr) *vertex_sum += fit.vertex_errors_m / static_cast<double>(fits.size());
    }
  };
  std::vector<int> training_sample;
  for (size_t i = 0; i < training_scans.size(); i += std::max<size_t>(1, training_scans.size() / 40)) {
    training_sample.push_back(training_scans[i]);
  }
  fit_all(training_sample, &report->training_fit_mean_mm, &report->training_fit_max_mm, nullptr);
  if (!holdout_scans.empty()) {
    Eigen::VectorXd holdout_vertices;
    fit_all(holdout_scans, &report->holdout_mean_mm, &report->holdout_max_mm, &holdout_vertices);
    report->holdout_regions = RegionErrors(model, holdout_vertices);
  }
  report->shape_basis = MeasureShapeBasisSpread(model);
  report->seconds = SecondsSince(start);
  report->peak_memory_mb = PeakMemoryMb();
  return model;
}

ShapeBasisSpread MeasureShapeBasisSpread(const BodyModel& model) {
  const Eigen::MatrixXf& basis = model.Data().shape_basis;
  ShapeBasisSpread result;
  if (basis.cols() == 0 || model.NumVertices() == 0) return result;
  std::vector<double> spread(model.NumVertices(), 0.0);
  for (int v = 0; v < model.NumVertices(); ++v) {
    for (Eigen::Index k = 0; k < basis.cols(); ++k) {
      spread[v] = std::max<double>(spread[v], 1000 * basis.block(3 * v, k, 3, 1).norm());
    }
  }
  result.worst_vertex = static_cast<int>(std::max_element(spread.begin(), spread.end()) - spread.begin());
  result.max_mm = spread[result.worst_vertex];
  const auto p99 = spread.begin() + static_cast<std::ptrdiff_t>(spread.size() * 99 / 100);
  std::nth_element(spread.begin(), p99, spread.end());
  result.p99_mm = *p99;
  return result;
}

}  // namespace mocap
