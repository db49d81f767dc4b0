// The tracker's settings, read strictly from configs/tracker.json (every key known, each
// error naming the file and key).
#pragma once

#include <filesystem>
#include <vector>

namespace mocap {

struct TrackerOptions {
  // Silhouettes and cameras are scaled by this before fitting.
  double working_scale = 0.5;
  // Model vertices projected into every view (SpreadVertices: spread evenly over the body, at
  // least model_points_per_bone for each bone among the vertices it moves most), and
  // silhouette contour pixels per view. Every 16th vertex, as before 2026-12-22, put over half
  // the points on the head and hands (the mesh is densest there) and lost tracks at other
  // counts: summed MPJPE over the benchmark 324 / 355 / 649 mm at 800 / 900 / 700 points
  // against 263 / 265 / 269 spread with 6 a bone (4: 265 / 271 / 293, 8: 274 / 272 / 284, 12: 288
  // at 800, none: 297 / 286 / 302; scripts/run_benchmark.sh).
  int model_points = 800;
  int model_points_per_bone = 6;
  int contour_samples = 120;
  // Residual weights and robust scales (pixels at working resolution).
  double inside_weight = 1.0;
  double inside_loss_px = 15.0;
  double coverage_weight = 1.0;
  double coverage_loss_px = 8.0;
  // The coverage loss scale of the first half of the correspondence rounds (coarse to fine).
  double coverage_loss_coarse_px = 30.0;
  // Coverage correspondences only among model points whose normal makes |cos| ≤ this with the
  // viewing ray (1: all points; 0.35 keeps the outline, which measured worse on the walk).
  double coverage_outline_cosine = 1.0;
  // Coverage residuals measured only across the silhouette's outline (along its normal), not
  // as the full 2-D offset. Off: on the 8-frame ring walk of tracker_test it gave 106 mm MPJPE
  // against 29 mm for the 2-D offset (2026-12-15; sliding along the outline lets the body turn).
  bool coverage_along_normal = false;
  // Temporal prior towards the constant-velocity prediction: residual weight per radian and per
  // metre (relative to a pixel of silhouette error).
  double prior_rotation_weight = 8.0;
  double prior_translation_weight = 40.0;
  double velocity_damping = 0.7;
  // The twist prior: residual weight per radian holding each twist-prior joint of the rig
  // (configs/rigs/*.json, "twist_prior") at no turn about its bone, in every pose fit and in the
  // body fit; 0 turns it off. Off, the large man of walk_p2s_male_noisy was tracked with his
  // pelvis turned 50–110° from his chest and the thighs twisted back to the joint limit, and his
  // legs swapped as they passed (162.9 mm MPJPE; 67.7 mm with it; scripts/run_benchmark.sh,
  // 2026-12-17).
  double twist_prior_weight = 40.0;
  // The bend prior: residual weight per radian holding each bend-prior hinge of the rig (the
  // elbows) near straight, as the twist prior; 0 turns it off. Without it a lost forearm folds
  // in front of the chest, inside the torso's silhouette.
  double bend_prior_weight = 12.0;
  // Levenberg–Marquardt iterations per solve and solves per frame (the coverage term's
  // correspondences are refreshed between solves). 6 a solve since the trust region carries
  // over between solves (below): as accurate on the benchmark as 10, and a frame with no arm
  // check or recheck a fifth faster (README, "The trust region").
  int max_iterations = 6;
  int correspondence_rounds = 4;
  // Ceres' projected line search after each step of a problem with bounds (the joint limits):
  // it costs a cost and gradient evaluation per trial and ran 2–5 of them every iteration, which
  // made a frame's fit 3–5 times slower (bench/tracker_bench). Off, a step that leaves the limits
  // is projected onto them and judged by the trust region alone.
  bool bounds_line_search = false;
  // Levenberg–Marquardt's trust region radius at a fit's first solve; each later solve of the fit
  // starts where the one before it ended. Ceres' own start (1e4, a Gauss–Newton step) overshoots
  // on these costs: it had the first 3–4 steps of every solve rejected.
  double trust_region_radius = 30.0;
  // Initialisation: headings tried about the world's up axis, and iterations per heading.
  int heading_candidates = 8;
  int init_iterations = 30;
  // Each heading is also tried with the thighs in a stride (tracker.h, Stride), either one
  // forward by this angle; 0 tries standing starts only.
  double init_stride_rad = 0.35;
  // The best this many of the initial fits are refitted with each arm lowered and ranked
  // again before the window's headings are kept (at least 1).
  int init_contenders = 6;
  // Body size: on the first frame found, bone lengths are scaled uniformly (ℓ = s·ℓ̄, the
  // template following through the model's length basis) by the best of candidate scales in
  // [1 − scale_range, 1 + scale_range], refined by a parabola; 0 keeps the model's mean body.
  double scale_range = 0.2;
  int scale_candidates = 9;
  // The initial window: after the person is found, this many frames are tracked from each of up
  // to four headings that fit the first frame best (the best, and the best of each other quarter
  // turn from it: a standing body's silhouettes are nearly the same from the front and from the
  // back, and a walker's first frame may fit best turned across the walk), and the hypothesis
  // with the lowest summed cost is kept; the window's frames are written once it is decided.
  // 1 keeps the first frame's best heading at once.
  int window_frames = 15;
  // Bone lengths ℓ (left and right shared) and shape β are then fitted jointly with the poses
  // of this many frames spread over the window (0: the uniform scale only), alternating body
  // and pose steps `body_rounds` times; the priors keep each length near its start (residual
  // weight per relative change) and β near 0 (per training-subject standard deviation).
  int body_frames = 5;
  int body_rounds = 2;
  double body_length_prior_weight = 200.0;
  double body_shape_prior_weight = 3.0;
  // And neighbouring bones change length together: weight per unit difference of their
  // relative changes (body_fitter.h).
  double body_chain_prior_weight = 30.0;
  // With a model that holds its subjects' length components (BodyModelData::length_components_m),
  // the length prior holds each length near the model's mean plus a move along those components
  // (the subjects' size and proportions), whose scores cost this weight per standard deviation:
  // the silhouettes can then change a person's size and proportions the way people differ.
  // 0: the plain prior (each length near its start).
  double body_proportion_prior_weight = 1.0;
  // Every this many tracked frames, an arm is also refitted from hanging at the side, and kept
  // there when that costs less (Tracker::TryArmsLowered): the left and the right in turn for frames
  // tracked one by one, both in the initial window and on the first frame found (always).
  // 0: only on the first frame.
  int arm_check_frames = 4;
  // The arm's starts of that check: tilted outwards from hanging straight down by each of these
  // angles (LowerArms); one at 0.25 rad keeps an arm clear of the torso, a wider one lets the fit
  // reach an arm raised sideways. The first frame and the window try them all; a frame tracked
  // one by one tries one, the next check the next (one fit a check, whatever their number).
  std::vector<double> arm_abductions_rad = {0.25, 1.4};
  // A frame whose fit costs more than this many times the median of the last `recheck_frames`
  // frames' costs (the frames made final, or a window hypothesis's own) has each arm refitted
  // from every start at once: lowered at each angle above and the upper arm twisted a quarter
  // turn either way (Tracker::RecheckArms). An arm the fit lost leaves silhouette uncovered, and
  // the cost jumps. 0: off.
  double recheck_cost_ratio = 1.2;
  int recheck_frames = 10;
  // A frame whose mean silhouette IoU falls below this is reported lost; the next frame is
  // initialised afresh.
  double lost_iou = 0.45;
  // The camera check, on the first frame the person is found (3 or more views): each view is
  // held out in turn and the model fitted to the others; a view whose IoU with that model is
  // below this fraction of the others' mean IoU disagrees with them (a camera moved or rotated
  // since calibration) and is left out for the rest of the run. 0 turns the check off.
  double camera_check_ratio = 0.5;
  int threads = 0;  // 0: all cores

  bool Check() const;  // logs each violated constraint and returns false
};

// Reads a tracker config (keys as the fields above; absent keys keep their defaults).
TrackerOptions ReadTrackerOptions(const std::filesystem::path& path);

}  // namespace mocap
