// Silhouette noise that imitates real segmentation, for rendered sequences: the boundary eroded
// or dilated by a few pixels, holes inside, false blobs nearby, and the shadow band under the
// feet. Level 0 is exact; levels 1–3 grow from mild to poor segmentation.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace mocap {

struct MaskNoiseOptions {
  // Largest boundary shift in pixels (each frame draws one in [−max, max]; at 540×960).
  int boundary_px = 0;
  // Boundary roughness: sigma (pixels) of the blur before the mask is re-thresholded.
  double roughness_px = 0;
  // Holes inside and false blobs outside per frame (at most), and their largest radius (px).
  int holes = 0;
  int blobs = 0;
  double blob_radius_px = 0;
  // Whether the shadow band under the feet joins the mask.
  bool shadow = false;

  // The options of a noise level 0..3; throws std::invalid_argument outside that range.
  static MaskNoiseOptions FromLevel(int level);
  bool IsExact() const;
};

// The noisy version of an exact mask (CV_8U, 0/255). `shadow` (same size, 255 where the feet
// shade the floor; may be empty) joins when options.shadow. Sizes in pixels scale with the
// image height relative to 960. Deterministic for a given `seed`.
cv::Mat CorruptMask(const cv::Mat& mask, const cv::Mat& shadow, const MaskNoiseOptions& options, uint64_t seed);

// Intersection over union of two masks (> 127 is foreground); 1 when both are empty.
double MaskIoU(const cv::Mat& a, const cv::Mat& b);

}  // namespace mocap
