// The subject's body measured from several frames: bone lengths ℓ and shape scores β that make
// the model fit every frame's silhouettes (the silhouette terms of silhouette_terms.h), jointly
// with the frames' poses. It alternates a body step (ℓ and β over all frames, poses held) with a
// pose step (each frame's pose, body held), as the seed's learner alternates its unknowns.
//
// Left and right bones share one length (a person's limbs differ by millimetres, far below what
// silhouettes resolve), and weak priors keep every length near its starting value and β near 0
// (in units of the training subjects' spread), so bones the silhouettes barely see (fingers)
// stay where they were. Where the model holds its subjects' length components, the lengths are
// held instead near the model's mean moved along them (size and proportions as people differ),
// at a small cost per standard deviation (TrackerOptions::body_proportion_prior_weight): a start
// that is the mean body scaled has the mean's proportions, and a short woman's or a tall man's
// differ from them.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/silhouette_view.h"
#include "tracking/tracker_options.h"

namespace mocap {

struct BodyFitFrame {
  std::vector<const SilhouetteView*> views;  // non-empty views
  Eigen::VectorXd parameters;                // the frame's rig parameters (start)
};

struct BodyFitResult {
  BodyShape shape;
  std::vector<Eigen::VectorXd> parameters;  // per frame, refitted with the body
  double cost = 0;                          // silhouette cost summed over frames, at the end
  int iterations = 0;
};

// The length groups: bones that share one length (a bone and its mirror twin), as bone indices.
std::vector<std::vector<int>> SymmetricLengthGroups(const BodyModel& model);

// The points the body step differentiates: the sampled vertices (`vertices`) of frame pose
// `parameters` for the body x = [group lengths (G), β (K)]; with `jacobian`, d points / d x
// (3P x (G + K)). Exposed for the gradient test.
void BodyPointsAndJacobian(const BodyModel& model, const Rig& rig, const std::vector<std::vector<int>>& groups,
                           const std::vector<int>& vertices, const Eigen::VectorXd& parameters, const double* body,
                           Eigen::Matrix3Xd* points, Eigen::MatrixXd* jacobian);

// Fits the body from `start` (and each frame's pose from its parameters).
BodyFitResult FitBody(const BodyModel& model, const Rig& rig, const BodyShape& start,
                      const std::vector<BodyFitFrame>& frames, const TrackerOptions& options);

}  // namespace mocap
