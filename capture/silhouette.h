// Silhouettes from colour frames of static cameras: a per-pixel test against the background
// model that separates brightness from chromaticity (so shadows, which darken the background
// without changing its colour, stay background), then clean-up (morphology, small holes,
// connected components) that keeps the tracked person and rejects others by size and by the
// region where the person can be given the calibration. OpenCV's MOG2 is the baseline.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/video/background_segm.hpp>

#include "capture/background_model.h"
#include "core/camera.h"

namespace mocap {

struct SilhouetteOptions {
  // Size of the working images relative to the camera's (masks are made at this size, then
  // scaled back up when written).
  double working_scale = 1.0;
  // Foreground when the colour differs from the background's, after removing a change of
  // brightness, by more than this many noise sigmas plus `chroma_floor` (8-bit units).
  double chroma_sigmas = 3.0;
  double chroma_floor = 4.0;
  // Foreground when brighter than the background by more than this many noise sigmas plus
  // `brightness_floor`, or darker than `shadow_min_brightness` of it (deeper than a shadow).
  double brightness_sigmas = 5.0;
  double brightness_floor = 8.0;
  double shadow_min_brightness = 0.55;
  // Noise sigma (8-bit units) given to a background plate's pixels, and the clamp of the
  // temporal model's per-pixel sigma.
  double plate_noise = 4.0;
  double min_noise = 2.0;
  double max_noise = 12.0;
  // Frames sampled over the sequence for the temporal background (0: no temporal model).
  int temporal_frames = 25;
  // Morphology at the working size: opening radius (removes speckles) and closing radius
  // (joins a limb broken by a background of the same colour), pixels.
  int open_radius_px = 1;
  int close_radius_px = 1;
  // Holes smaller than this share of the working image are filled (the gap between an arm
  // and the torso is larger and stays).
  double max_hole_fraction = 0.0001;
  // Components smaller than this share of the image, or than `keep_fraction` of the largest
  // component kept, are dropped.
  double min_component_fraction = 0.0005;
  double keep_fraction = 0.05;
  // A component is kept only when at least this share of it lies in the person's region.
  double min_region_overlap = 0.5;
  // The person's region: a vertical cylinder (along world_up) around the point the cameras
  // look at, of this radius and extent above and below that point (metres); 0 radius: the
  // whole image.
  double region_radius_m = 1.3;
  double region_half_height_m = 1.4;
  // Agreement between cameras (capture/visual_hull.h) in that region: voxel edge (metres; 0
  // turns the check off) and how many cameras may disagree about a voxel of the person.
  // A voxel of the person is inside the silhouettes of at least `hull_min_views` cameras.
  double hull_voxel_m = 0.04;
  int hull_allowed_misses = 1;
  int hull_min_views = 3;
  bool Check() const;  // logs each violated constraint and returns false
};

// The foreground mask (CV_8U, 0/255) of a frame against its background (same size as the
// frame), before clean-up. Only pixels inside `region_of_interest` are tested (the others are
// 0); an empty rectangle tests the whole frame.
cv::Mat ForegroundMask(const cv::Mat& frame, const BackgroundModel& background, const SilhouetteOptions& options,
                       const cv::Rect& region_of_interest = cv::Rect());

// Clean-up of a raw foreground mask: opening, closing, small holes filled, components kept
// by size and by their overlap with `person_region` (CV_8U 255/0, same size; empty: anywhere).
cv::Mat CleanSilhouette(const cv::Mat& foreground, const cv::Mat& person_region, const SilhouetteOptions& options);

// The image region (CV_8U, 255 inside, of the camera's size times `scale`) covered by a
// vertical cylinder of `radius_m` around the axis through `centre_in_world` along `world_up`,
// `half_height_m` above and below the centre.
cv::Mat PersonRegion(const Camera& camera, const Eigen::Vector3d& centre_in_world, const Eigen::Vector3d& world_up,
                     double radius_m, double half_height_m, double scale);

// Distances in pixels to the silhouette from outside (0 inside) and to the background from
// inside (0 outside), CV_32F at the mask's size, for bilinear or bicubic lookup.
struct SilhouetteDistances {
  cv::Mat outside_px;
  cv::Mat inside_px;
};
// Exact Euclidean distances within the silhouette's bounding box grown by `margin_px`; beyond
// it the outside distance is `margin_px` plus the distance to that box (a lower bound of the
// true distance that still grows away from the person), which saves most of the work on
// small silhouettes. `margin_px` < 0 computes every pixel exactly. An empty mask gives
// zeros.
SilhouetteDistances DistanceTransforms(const cv::Mat& mask, int margin_px = 24);
// The outside distance alone (as in DistanceTransforms).
cv::Mat OutsideDistanceTransform(const cv::Mat& mask, int margin_px = 24);
// Exact outside distances to the silhouette or to beyond the image, whichever is nearer: the
// field for a person the image's border cuts, who may go on out of view.
cv::Mat OutsideDistanceOrBeyondImage(const cv::Mat& mask);

// The baseline: OpenCV's MOG2 trained on `training_frames` (at the working size), then frozen
// (learning rate 0) and applied to each frame, shadows counted as background, followed by the
// same clean-up.
class Mog2Silhouettes {
 public:
  Mog2Silhouettes(const std::vector<cv::Mat>& training_frames, const SilhouetteOptions& options);
  cv::Mat Apply(const cv::Mat& frame, const cv::Mat& person_region);

 private:
  SilhouetteOptions options_;
  cv::Ptr<cv::BackgroundSubtractorMOG2> subtractor_;
};

}  // namespace mocap
