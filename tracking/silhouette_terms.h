// The silhouette terms every fit of the tracker shares, for any parameter block that moves the
// sampled model points (a frame's pose, or a subject's bone lengths and shape):
//   inside   — each sampled model point, projected, must fall inside the silhouette: its
//              residual is the outside distance transform there (robust: Huber);
//   coverage — each silhouette contour sample must be reached by the projected model: its
//              residual is the offset to the nearest projected model point (optionally only
//              points on the model's own outline in that view); correspondences are chosen when
//              the term is made and refreshed by making it again (robust: Cauchy).
//
// All of a parameter block's silhouette residuals are one Ceres residual block, so the points
// and their Jacobian (3 x n per point, shared by every view) are computed once per evaluation.
// An evaluation takes under a millisecond; its views and then its points are split in two
// pieces run on the shared worker pool (core/worker_pool.h: threads kept, since starting a
// thread for each evaluation cost more than it saved, 26 against 33 ms a frame on the real
// recording), each piece summing into its own totals, added in piece order, so that the result
// does not depend on options.threads. By default the block hands Ceres its Gauss-Newton
// model in n + 1 rows instead of one row per residual (SilhouetteForm::kNormal). The robust losses are applied inside it by
// reparametrising each residual r as r̃ = √ρ(|r|²) · r/|r| (Jacobian by the chain rule), which
// keeps the cost ½Σρ and its gradient exact.
#pragma once

#include <functional>
#include <vector>

#include <Eigen/Core>
#include <ceres/ceres.h>

#include "tracking/silhouette_view.h"
#include "tracking/tracker_options.h"

namespace mocap {

// Points (3 x P) of a parameter vector and, when `jacobian` is not null, their derivatives
// (3P x n, point-major).
using PointFunction = std::function<void(const double* parameters, Eigen::Matrix3Xd* points, Eigen::MatrixXd* jacobian)>;

// For each contour sample of each view, the nearest projected point among those whose normal
// makes |cos| ≤ outline_cosine with the viewing ray (1: every point); the views on up to
// `threads` threads of the shared worker pool (0: all).
std::vector<std::vector<int>> Correspondences(const std::vector<const SilhouetteView*>& views,
                                              const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& normals,
                                              double outline_cosine, int threads = 1);

// How the block presents its residuals to Ceres.
//   kRows   — one row per residual (about 1,000 per view): the textbook form, whose Jacobian is
//             the derivative of its residuals (what gradient checks test).
//   kNormal — the same least-squares model in n + 1 rows: with JᵀJ = RᵀR (R square) and
//             z = R⁻ᵀ Jᵀr, the rows are [z; |r|² − |z|²]^½ with Jacobian [R; 0], so
//             |z + Rδ|² + |r|² − |z|² = |r + Jδ|² for every step δ. Cost, gradient, JᵀJ and
//             hence every Ceres step are those of kRows, but JᵀJ is formed per model point
//             (Σ J_iᵀ M_i J_i, M_i the 3 x 3 sum over the point's residuals) instead of per row,
//             and Ceres handles n + 1 rows instead of thousands. Its Jacobian is not the
//             derivative of its residual vector (only of the cost).
enum class SilhouetteForm { kRows, kNormal };

// The residual block of both terms over parameter blocks of `block_sizes` whose points
// `function` gives (it takes the blocks side by side, its Jacobian's columns in that order), for `views` (not owned: they must outlive it), with coverage correspondences taken at
// `points` / `normals` (the points at the current parameters) and the coverage loss scale
// `coverage_loss_px`.
ceres::CostFunction* MakeSilhouetteCost(PointFunction function, std::vector<int> block_sizes,
                                        const std::vector<const SilhouetteView*>& views, const Eigen::Matrix3Xd& points,
                                        const Eigen::Matrix3Xd& normals, const TrackerOptions& options,
                                        double coverage_loss_px,
                                        SilhouetteForm form = SilhouetteForm::kNormal);

}  // namespace mocap
