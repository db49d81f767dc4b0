// Agreement between cameras: a coarse visual hull of the person's region, carved from every
// camera's silhouette, keeps only what several cameras see at one place in space. It removes
// what a single camera takes for the person (a bystander, a changed background, a reflection)
// and what lies outside the region, while a part that one camera misses survives in the others.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"

namespace mocap {

struct VisualHullOptions {
  // Edge of the voxels (metres) and the region they fill: a vertical cylinder of `radius_m`
  // around the axis through `centre`, `half_height_m` above and below it.
  double voxel_m = 0.04;
  double radius_m = 1.3;
  double half_height_m = 1.4;
  // A voxel is the person's when at most this many of the cameras that see it disagree.
  int allowed_misses = 1;
  // And at least this many cameras see it inside their silhouette.
  int min_views = 2;
  bool Check() const;  // logs each violated constraint and returns false
};

class VisualHullFilter {
 public:
  // `cameras` at the size of the masks that Apply will get.
  VisualHullFilter(const std::vector<Camera>& cameras, const Eigen::Vector3d& centre_in_world,
                   const Eigen::Vector3d& world_up, const VisualHullOptions& options);

  // Each mask (CV_8U 0/255 at its camera's size; empty: the camera has no frame, it neither
  // carves nor votes) cut to the projection of the hull, grown by a voxel's footprint.
  // Returns the masks and, through `occupied`, the number of voxels of the hull.
  std::vector<cv::Mat> Apply(const std::vector<cv::Mat>& masks, int* occupied = nullptr) const;

  // Which voxels the masks agree on (1: the person's), as Apply decides it.
  std::vector<uchar> Vote(const std::vector<cv::Mat>& masks) const;
  // The image region (CV_8U 0/255) of camera `camera` covered by the voxels flagged in
  // `voxels`, grown by a voxel's footprint plus `margin_px`.
  cv::Mat Project(int camera, const std::vector<uchar>& voxels, int margin_px) const;

  int VoxelCount() const { return num_voxels_; }

 private:
  VisualHullOptions options_;
  std::vector<cv::Size> sizes_;
  int num_voxels_ = 0;
  // Per camera, per voxel: the pixel index (y · width + x) of its centre, or -1 off the image.
  std::vector<std::vector<int>> pixels_;
  // Per camera: a voxel's footprint near the region's centre (pixels), the dilation of the
  // hull's projection.
  std::vector<int> footprint_px_;
};

}  // namespace mocap
