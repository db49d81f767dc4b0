// The tracker over a sequence of multi-view silhouettes.
//
// Finding the person: on the first frame with silhouettes, the rays through every view's
// silhouette centroid meet at the body; headings about the world's up axis are tried, each from
// standing starts and from strides, and the best few fits are refitted with the arms lowered.
// The bone lengths are scaled as a whole to fit that frame, the contenders refitted at that
// size, and the two best that face apart are kept (a standing body looks nearly the same from
// the front and the back).
//
// The initial window: both hypotheses are followed for `window_frames` frames and the one with
// the lower summed cost wins; the body (per-bone lengths ℓ and shape β, body_fitter.h) is then
// fitted jointly with the poses of frames spread over the window, held fixed afterwards, and the
// window's frames are refitted with it and become final together.
//
// Following the motion: each frame is fitted from a damped constant-velocity prediction; every
// few frames an arm is refitted from hanging at the side, and a frame whose cost jumps above the
// recent frames' has both arms refitted from every start (lowered, twisted). A frame whose
// silhouette agreement collapses is reported lost and the person is found afresh (the measured
// body is kept).
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/physics_prior.h"
#include "tracking/pose_fitter.h"
#include "tracking/silhouette_view.h"
#include "tracking/tracker_options.h"

namespace mocap {

struct TrackedFrame {
  int frame = 0;
  Pose pose;
  Eigen::VectorXd parameters;  // empty when the frame has no pose (nothing tracked yet)
  // "ok", "lost" (silhouette agreement collapsed), "no silhouette" (no usable view).
  std::string status = "ok";
  bool initialised = false;  // the person was found afresh on this frame
  bool windowed = false;     // tracked in a window (several headings, the body fitted), not on its own
  double cost = 0;
  int iterations = 0;
  int views = 0;
  std::vector<int> used_views;         // the indices (in the given order) of the views used
  std::vector<double> silhouette_iou;  // per view used, in the given order
  std::vector<cv::Mat> model_masks;    // the fitted model's silhouette per view used
  std::vector<cv::Mat> view_masks;     // every given view's mask, in the given order
  double solve_ms = 0;
  double iou_ms = 0;
  // With the physics prior: the contacts by body part ("LeftFoot", ...) inferred at the frame
  // before this one (the window's middle: one frame of lag), with their forces, and the joint
  // torques there (τ entries 6.., rig layout). Empty without the prior or before its window.
  std::map<std::string, bool> contacts;
  std::optional<ContactFrame> physics;
  Eigen::VectorXd joint_torques;
};

// `pose` with each arm listed in `arms` ("Left", "Right") lowered to the side and straightened:
// forearm and hand as at rest, the arm turned so the line from shoulder to wrist points down
// (`up` is the world's), tilted `abduction_rad` outwards so it stays clear of the body (in
// silhouettes an arm against the torso is lost in it). The turn is computed, not assumed: the
// model may rest in a T- or an A-pose, and a fixed turn from an A-pose crosses the arm in front
// of the body.
Pose LowerArms(const BodyModel& model, const BodyShape& shape, Pose pose, const Eigen::Vector3d& up,
               const std::vector<std::string>& arms, double abduction_rad = 0.25);

// `pose` with the upper arm of `side` ("Left", "Right") turned about its own length by
// `twist_rad`: the elbow stays where it is and a bent forearm swings round the upper arm. A
// silhouette seen from few sides hardly tells which way a bent forearm points, and a fit that
// folded it the wrong way stays there.
Pose TwistArm(const BodyModel& model, Pose pose, const std::string& side, double twist_rad);

// `pose` with the thighs in a walking stride: the `forward` one ("Left" or "Right") swung
// forward by `angle_rad` about its lateral axis, the other back by as much, the knees as they
// were. A start for finding the person: a straight-legged start turns a wide stride seen from
// the side into legs split sideways with the body turned across the walk.
Pose Stride(const BodyModel& model, Pose pose, const std::string& forward, double angle_rad);

// Takes the arms of `sides` ("Left", "Right": every bone from the upper arm down) out of the
// velocity PredictPose extrapolates: their parameters in `before_previous` set to `previous`'s.
// For an arm that an arm check moved to another start in the last frame: that jump is a
// correction, not motion, and carried on it would throw the arm as far again past where it is.
void StopArmMotion(const BodyModel& model, const Rig& rig, const std::vector<std::string>& sides,
                   const Eigen::VectorXd& previous, Eigen::VectorXd* before_previous);

// The damped constant-velocity prediction of a pose: `previous` plus `damping` times the
// velocity from `before_previous` (null: no motion), taken `last_step` frames before it, over
// `steps` frames (more than one when frames were dropped).
Eigen::VectorXd PredictPose(const Eigen::VectorXd& previous, const Eigen::VectorXd* before_previous, double damping,
                            int steps, int last_step);

class Tracker {
 public:
  Tracker(const BodyModel& model, const Rig& rig, const BodyShape& shape, const TrackerOptions& options,
          const Eigen::Vector3d& world_up);

  // Tracks one frame from its views (one per camera, same order every frame; empty ones are
  // skipped) and returns the frames that became final, in frame order: none while an initial
  // window is being decided, then the whole window; otherwise the frame itself.
  std::vector<TrackedFrame> Track(int frame, std::vector<SilhouetteView> views);
  // Makes the frames still held (a window cut short by the end of the sequence) final.
  std::vector<TrackedFrame> Finish();

  // Adds the physics prior (tracking/physics_prior.h) to every frame followed after the initial
  // window; it is built for the body once that is measured. `fps` is the sequence's.
  void EnablePhysics(const PhysicsOptions& options, double fps);
  // The prior, once built; nullptr otherwise.
  const PhysicsPrior* Physics() const { return physics_.get(); }

  // A view left out for good because its silhouettes disagree with the others': fitted to the
  // others, the model covers it far worse than it covers them (a camera moved or rotated since
  // its calibration). Checked on the first frame the person is found on with 3 or more views,
  // again after each view left out.
  struct LeftOutView {
    int view = 0;                 // index in the order Track() is given views
    double held_out_iou = 0;      // its IoU with the model fitted to the other views
    double others_iou = 0;        // the mean IoU of that model with the other views
    int frame = 0;                // the frame it was found on
  };
  const std::vector<LeftOutView>& LeftOutViews() const { return left_out_; }

  // A decided window's hypotheses (HeadingPerQuarter): the way each faced on the window's first
  // frame (horizontal, unit) and its cost summed over the window; the cheapest was kept.
  struct WindowHypothesis {
    Eigen::Vector3d facing = Eigen::Vector3d::Zero();
    double cost = 0;
    bool chosen = false;
  };
  struct WindowDecision {
    int first_frame = 0;
    int frames = 0;
    std::vector<WindowHypothesis> hypotheses;
  };
  // Every window decided so far (the first, and one per re-initialisation), in order.
  const std::vector<WindowDecision>& WindowDecisions() const { return window_decisions_; }

  // The body being tracked: the model's mean until measured.
  const BodyShape& Shape() const { return shape_; }
  // The uniform bone-length scale measured on the first frame found (1 until then).
  double MeasuredScale() const { return scale_; }
  // Whether per-bone lengths and shape were fitted over a window (false: uniform scale only).
  bool BodyFitted() const { return body_fitted_; }

  // IoU of the model's silhouette (all vertices, rasterised) with each view's mask; the model's
  // masks are returned through `model_masks` when not null.
  std::vector<double> SilhouetteIoU(const Eigen::VectorXd& parameters, const std::vector<const SilhouetteView*>& views,
                                    std::vector<cv::Mat>* model_masks = nullptr) const;

 private:
  // A frame waiting for its window to be decided.
  struct HeldFrame {
    int frame = 0;
    std::vector<SilhouetteView> views;
    double solve_ms = 0;
  };
  // One way the window may have gone: a pose per held frame.
  struct Hypothesis {
    std::vector<Eigen::VectorXd> parameters;
    std::vector<double> costs;
    std::vector<int> iterations;
    double total_cost = 0;
  };

  // The contenders for the first frame's pose, cheapest first: the best init_contenders fits
  // over headings and starts, each refitted with the arms lowered, and for each other quarter
  // turn from the cheapest's heading (about half a turn away, or across to either side) that
  // none of them faces, the best fit that does.
  std::vector<PoseFitResult> Initialise(const std::vector<const SilhouetteView*>& views, int* iterations) const;
  // Of `contenders`, the cheapest and the cheapest of each other quarter turn from its heading:
  // the window's hypotheses. A standing body's silhouettes are nearly the same from the front
  // and from the back, and a walker's first frame is often fitted cheaper turned across the
  // walk with the legs split sideways; the window's motion tells them apart.
  std::vector<PoseFitResult> HeadingPerQuarter(std::vector<PoseFitResult> contenders) const;
  // Refits `fit` with each arm in turn lowered to the side and straightened (LowerArms, once per
  // angle of options.arm_abductions_rad), keeping what costs least: a silhouette hardly tells an
  // arm hanging at the side from one raised or crossed in front of the body, and a fit that
  // reached the second stays there. The refits use
  // the fit's prior (null: none) and extra residuals; fit->iterations counts theirs too.
  // `sides`: the arms tried ("Left", "Right"), in that order; `abductions_rad`: the angles tried
  // (empty: all of options.arm_abductions_rad).
  // Returns the sides whose refit was kept.
  std::vector<std::string> TryArmsLowered(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd* prior,
                                          int max_iterations, const ExtraResiduals& extra, PoseFitResult* fit,
                                          const std::vector<std::string>& sides = {"Left", "Right"},
                                          const std::vector<double>& abductions_rad = {}) const;
  // Fits from each of `starts` (on `threads` threads) with `prior` (null: none) and `extra`,
  // and keeps the cheapest when it costs less than *fit (of equal costs the first); adds their
  // iterations to *iterations; returns whether one was kept. `what` names them in the debug log.
  bool RefitFromStarts(const std::vector<const SilhouetteView*>& views, const std::vector<Eigen::VectorXd>& starts,
                       const Eigen::VectorXd* prior, int max_iterations, const ExtraResiduals& extra, int threads,
                       const std::string& what, PoseFitResult* fit, int* iterations) const;
  // The views of a frame the fit uses: not empty, not left out.
  std::vector<const SilhouetteView*> Usable(const std::vector<SilhouetteView>& views, std::vector<int>* indices = nullptr) const;
  // Leave-one-out over the usable views from `parameters`: of the views whose silhouettes
  // disagree with the others' (LeftOutView), the worst; none when as many disagree as agree.
  std::optional<LeftOutView> DisagreeingView(int frame, const std::vector<SilhouetteView>& views,
                                             const Eigen::VectorXd& parameters, int* iterations);
  // Picks the bone-length scale that fits `views` best from `parameters`; updates the body and
  // the fitter and returns the pose refitted with it.
  Eigen::VectorXd MeasureScale(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd& parameters,
                               int* iterations);
  // PredictPose with the tracker's velocity damping.
  Eigen::VectorXd Predict(const Eigen::VectorXd& previous, const Eigen::VectorXd* before_previous, int steps = 1,
                          int last_step = 1) const;
  // Starts a window on a frame where the person is found.
  void StartWindow(int frame, std::vector<SilhouetteView> views);
  // Follows every hypothesis into the next held frame.
  void ExtendWindow(int frame, std::vector<SilhouetteView> views);
  // Chooses the hypothesis, fits the body, refits the held frames and makes them final.
  std::vector<TrackedFrame> DecideWindow();
  // The frame's final record: IoU against every used view, lost when it collapsed; updates the
  // motion history.
  TrackedFrame Finalise(int frame, const std::vector<SilhouetteView>& views, const Eigen::VectorXd& parameters,
                        double cost, int iterations, double solve_ms, bool initialised);

  // Keeps the costs of the last recheck_frames frames made final and not lost (Finalise); a
  // frame tracked one by one whose cost stays jumped after its arm recheck starts them afresh.
  void RememberCost(double cost);
  // Whether `cost` exceeds recheck_cost_ratio times the median of the last recheck_frames of
  // `recent_costs` (false when off or there are none).
  bool CostJumped(const std::vector<double>& recent_costs, double cost) const;
  // Each arm in turn refitted from every start at once, keeping what costs least: lowered at
  // each of arm_abductions_rad (LowerArms) and the upper arm twisted a quarter turn either way
  // (TwistArm). The refits use `prediction` as their prior and `extra`; fit->iterations counts
  // theirs too. Returns the sides whose refit was kept.
  std::vector<std::string> RecheckArms(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd& prediction,
                                       const ExtraResiduals& extra, PoseFitResult* fit) const;

  const BodyModel& model_;
  const Rig& rig_;
  BodyShape shape_;
  TrackerOptions options_;
  std::vector<int> point_vertices_;  // the model points of every fitter (SpreadVertices, sampled once)
  Eigen::Vector3d world_up_;
  BodyShape mean_shape_;
  double scale_ = 1.0;
  bool scaled_ = false;
  bool body_fitted_ = false;
  bool cameras_checked_ = false;
  std::vector<LeftOutView> left_out_;
  std::vector<WindowDecision> window_decisions_;
  std::unique_ptr<PoseFitter> fitter_;
  std::optional<Eigen::VectorXd> previous_, before_previous_;
  int previous_frame_ = 0, before_previous_frame_ = 0;  // their frame numbers (live runs skip dropped frames)
  int frames_since_arm_check_ = 0;                        // tracked frames since the last arm check
  int arm_checks_ = 0;                                    // arm checks of frames tracked one by one
  std::vector<double> recent_costs_;                      // RememberCost
  std::vector<HeldFrame> held_;
  std::vector<Hypothesis> hypotheses_;
  std::optional<PhysicsOptions> physics_options_;
  double fps_ = 30;
  std::unique_ptr<PhysicsPrior> physics_;
};

}  // namespace mocap
