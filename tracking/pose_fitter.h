// One frame's pose from multi-view silhouettes: a Ceres problem over the rig's parameters
// (root translation and rotation, joint rotations within their limits) with the silhouette
// terms of silhouette_terms.h (inside and coverage, every view; coverage correspondences
// refreshed between solves) and a temporal prior: the parameters stay near a prediction
// (constant velocity), weighted per radian and per metre; and the joint prior (NewJointPrior)
// on the rig's twist-prior and bend-prior joints.
// Bone lengths and shape are held fixed here (the body the fitter was made with).
//
// Derivatives are analytic and shared: one pass per parameter vector differentiates every
// bone's skinning transform (central differences of forward kinematics, 2 passes per
// parameter over 31 bones) and chains them to every sampled point (3 x n per point, the points
// in two halves on the shared worker pool with options.threads); the silhouette block then only
// chains each residual's pixel derivative.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/silhouette_view.h"
#include "tracking/tracker_options.h"

namespace ceres {
class CostFunction;
class Problem;
}

namespace mocap {

// Adds more terms on the frame's parameters (rig.NumParameters() values) to a problem the
// fitter built, e.g. the physics prior (tracking/physics_prior.h); called for every problem.
using ExtraResiduals = std::function<void(ceres::Problem* problem, double* parameters)>;

// The joint prior over a frame's parameters: r = twist_prior_weight · (twist component) for each
// of rig.TwistParameters() and r = bend_prior_weight · (hinge angle − its neutral angle,
// Rig::NeutralParameters) for each of rig.BendParameters(); null when it holds nothing. The
// caller owns it (or hands it to a problem).
ceres::CostFunction* NewJointPrior(const Rig& rig, const TrackerOptions& options);

struct PoseFitResult {
  Eigen::VectorXd parameters;
  double cost = 0;      // final Ceres cost (½ Σ r²)
  int iterations = 0;   // over all solves
  int rejected_steps = 0;  // of those, the steps the trust region turned down
  bool converged = false;
};

// `count` vertices (all when fewer) spread over the model's mean template by farthest-point
// sampling, each next the vertex farthest from those picked: first up to `per_bone` for each
// bone among the vertices it moves most (fewer when the bones' shares would exceed `count`),
// then the rest over the whole body; in index order.
// Even over the surface, a hand (its bones together) would get 2 % of the points; the share
// per bone keeps the small parts that place a limb in view.
std::vector<int> SpreadVertices(const BodyModel& model, int count, int per_bone);

class PoseFitter {
 public:
  // The model points: SpreadVertices(model, options.model_points, options.model_points_per_bone).
  PoseFitter(const BodyModel& model, const Rig& rig, const BodyShape& shape, const TrackerOptions& options);
  // The model points given (vertex indices; e.g. another fitter's PointVertices(), which saves
  // sampling them again).
  PoseFitter(const BodyModel& model, const Rig& rig, const BodyShape& shape, const TrackerOptions& options,
             const std::vector<int>& point_vertices);

  // Fits from `start`; `prior` (same size) is the prediction the prior pulls towards, and
  // `prior_scale` scales the prior's weights (0 turns it off). Empty views are skipped.
  // `extra` adds terms to every problem (none when empty).
  PoseFitResult Fit(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd& start,
                    const Eigen::VectorXd& prior, double prior_scale, int max_iterations,
                    const ExtraResiduals& extra = {}) const;

  // The sampled model points (3 x P, world) for rig parameters, and their unit normals.
  Eigen::Matrix3Xd ModelPoints(const Eigen::VectorXd& parameters, Eigen::Matrix3Xd* normals = nullptr) const;
  // The cost the fitter minimises at `parameters` (robust losses applied, the joint prior but no
  // temporal prior), with correspondences taken at `correspondences_at` (default: `parameters`);
  // its gradient through `gradient` when not null.
  double Cost(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd& parameters,
              Eigen::VectorXd* gradient = nullptr, const Eigen::VectorXd* correspondences_at = nullptr) const;

  const Rig& GetRig() const { return rig_; }
  const std::vector<int>& PointVertices() const { return point_vertices_; }

  // The sampled points (3 x P) and, when `jacobian` is not null, their derivatives with respect
  // to the parameters (3P x n, point-major).
  void PointsAndJacobian(const double* parameters, Eigen::Matrix3Xd* points, Eigen::MatrixXd* jacobian) const;

 private:
  // The skinning transforms at `parameters`; also the bones' world transforms and the expanded
  // rotations (3 per bone, the root's entry the root rotation) where the pointers are not null.
  void SkinningTransformsAt(const double* parameters, Eigen::Matrix<double, 3, 4>* transforms,
                            std::vector<RigidTransformd>* world_from_bone, std::vector<double>* rotations) const;

  // A parameter that turns a bone: a ball's axis-angle component (0–2) or a hinge's angle (-1).
  struct RotationParameter {
    int parameter;
    int bone;
    int component;
  };

  const BodyModel& model_;
  const Rig& rig_;
  BodyShape shape_;
  TrackerOptions options_;
  std::vector<RigidTransformd> rest_;   // model_from_bone_rest for the shape's lengths
  std::vector<int> point_vertices_;
  Eigen::Matrix3Xd point_templates_;  // template positions of the sampled vertices
  Eigen::Matrix3Xd point_normals_;    // their normals on the template
  // A rotation parameter that moves a sampled point: through the point's skinning entries in
  // `entries` (a bit per entry of its weights), whose weights sum to `weight`; `whole` when
  // through every entry (the point turns as one).
  struct PointMover {
    int parameter;  // index into rotation_parameters_
    uint64_t entries;
    double weight;
    bool whole;
  };
  std::vector<RotationParameter> rotation_parameters_;
  std::vector<int> mover_offsets_;  // point i: point_movers_[mover_offsets_[i], mover_offsets_[i + 1])
  std::vector<PointMover> point_movers_;
  std::vector<double> point_weights_;  // each point's sum of weights
};

}  // namespace mocap
