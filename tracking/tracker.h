// The tracker over a sequence: finds the person on the first frame from the silhouettes alone
// (the rays through every view's silhouette centroid meet at the body; headings about the world's
// up axis are tried and the best fit kept), then follows the motion frame by frame from a
// constant-velocity prediction, and re-initialises after a frame it reports lost.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/calibration.h"
#include "model/body_model.h"
#include "model/mesh_io.h"
#include "model/rig.h"
#include "tracking/physics_prior.h"
#include "tracking/pose_fitter.h"
#include "tracking/silhouette_view.h"
#include "tracking/tracker_options.h"

namespace mocap {

struct TrackedFrame {
  int frame = 0;
  Pose pose;
  Eigen::VectorXd parameters;
  // "ok", "lost" (silhouette agreement collapsed), "no silhouette" (no usable view).
  std::string status = "ok";
  bool initialised = false;  // this frame started from the silhouettes alone
  double cost = 0;
  int iterations = 0;
  int views = 0;
  std::vector<double> silhouette_iou;  // per view used, in the given order
  std::vector<cv::Mat> model_masks;    // the fitted model's silhouette per view used
  double solve_ms = 0;
  // With the physics prior: the contacts by body part ("LeftFoot", ...) inferred at the frame
  // before this one (the window's middle: one frame of lag), with their forces, and the joint
  // torques there (τ entries 6.., rig layout). Empty without the prior or before its window.
  std::map<std::string, bool> contacts;
  std::optional<ContactFrame> physics;
  Eigen::VectorXd joint_torques;
};

class Tracker {
 public:
  Tracker(const BodyModel& model, const Rig& rig, const BodyShape& shape, const TrackerOptions& options,
          const Eigen::Vector3d& world_up);

  // Tracks one frame from its views (empty ones are skipped).
  TrackedFrame Track(int frame, const std::vector<SilhouetteView>& views);

  // Adds the physics prior (tracking/physics_prior.h) to every frame tracked from the one
  // before; it is built for the body once its size is measured. `fps` is the sequence's.
  void EnablePhysics(const PhysicsOptions& options, double fps);
  // The prior, once built; nullptr otherwise.
  const PhysicsPrior* Physics() const { return physics_.get(); }

  // The body being tracked (its bone lengths change once, when the size is measured).
  const BodyShape& Shape() const { return shape_; }
  // The uniform bone-length scale measured on the first frame found (1 until then).
  double MeasuredScale() const { return scale_; }

  // IoU of the model's silhouette (all vertices, rasterised) with each view's mask; the model's
  // masks are returned through `model_masks` when not null.
  std::vector<double> SilhouetteIoU(const Eigen::VectorXd& parameters, const std::vector<const SilhouetteView*>& views,
                                    std::vector<cv::Mat>* model_masks = nullptr);

 private:
  Eigen::VectorXd Initialise(const std::vector<const SilhouetteView*>& views, double* cost, int* iterations) const;
  // Picks the bone-length scale that fits `views` best from `parameters`; updates the body and
  // the fitter and returns the pose refitted with it.
  Eigen::VectorXd MeasureScale(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd& parameters,
                               int* iterations);

  const BodyModel& model_;
  const Rig& rig_;
  BodyShape shape_;
  TrackerOptions options_;
  Eigen::Vector3d world_up_;
  BodyShape mean_shape_;
  double scale_ = 1.0;
  bool measured_ = false;
  std::unique_ptr<PoseFitter> fitter_;
  Mesh mesh_;
  std::optional<Eigen::VectorXd> previous_, before_previous_;
  std::optional<PhysicsOptions> physics_options_;
  double fps_ = 30;
  std::unique_ptr<PhysicsPrior> physics_;
};

struct SequenceTrackStats {
  int frames = 0;
  int tracked = 0;
  int lost = 0;
  int without_silhouette = 0;
  double read_ms = 0;    // per frame: masks read and distance transforms
  double solve_ms = 0;   // per frame: fitting
  double iou_ms = 0;     // per frame: model silhouettes for the IoU check
  double write_ms = 0;   // per frame: JSON
  double seconds = 0;
};

// Tracks a sequence folder's masks (<masks_dir>/<camera>/<frame>.png, by default the
// sequence's masks/; `mocap silhouettes` makes them from video) into `out`: poses/<frame>.json
// written atomically as each frame is done, then summary.json. A camera whose masks are slightly
// smaller than its calibrated image (or uniformly scaled) is resampled to them
// (capture/calibration_check.h). With `physics`, the physics prior joins the fit and each frame
// gains "contacts" (and "dynamics": joint torques and contact forces, when physics->write_dynamics).
// With `overlay_folder`, a PNG per frame shows every view's
// silhouette (grey) with the fitted model's outline (red). Throws InputError naming the folder
// when it has no calibration or masks.
SequenceTrackStats TrackSequence(const std::filesystem::path& sequence, const std::filesystem::path& out,
                                 const BodyModel& model, const Rig& rig, const TrackerOptions& options,
                                 int first_frame, int max_frames, const std::filesystem::path& overlay_folder = {},
                                 const std::filesystem::path& masks_dir = {}, const PhysicsOptions* physics = nullptr);

}  // namespace mocap
