// One camera's silhouette at the tracker's working resolution, ready for the cost functions:
// the distance (pixels) from outside the silhouette to it, for bicubic lookup, and a sample of
// the silhouette's contour for the coverage term.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>
#include <ceres/cubic_interpolation.h>
#include <opencv2/core.hpp>

#include "core/camera.h"

namespace mocap {

class SilhouetteView {
 public:
  // `mask` (CV_8U, > 127 is the person) at the camera's size; `contour_samples` contour
  // pixels are kept, spread evenly along the outlines, none on the image's border (there the
  // outline is the image's edge, not the body's).
  SilhouetteView(const Camera& camera, const cv::Mat& mask, int contour_samples);

  const Camera& GetCamera() const { return camera_; }
  const cv::Mat& Mask() const { return mask_; }
  bool Empty() const { return area_px_ == 0; }
  bool ReachesBorder() const { return reaches_border_; }
  int AreaPx() const { return area_px_; }
  const std::vector<Eigen::Vector2d>& ContourSamples() const { return samples_; }
  // The outline's unit normal at each contour sample (either sign).
  const std::vector<Eigen::Vector2d>& ContourNormals() const { return normals_; }

  // Distance in pixels from image point (x, y) to the silhouette: 0 inside, growing outside;
  // beyond the image, the distance at the border plus the distance to the border. When the
  // silhouette reaches the image's border the person goes on out of view: the distance is then
  // to the silhouette or the nearest place beyond the border, whichever is nearer (nothing
  // beyond the image is seen, so nothing there costs).
  // With its gradient (d/dx, d/dy) when the pointers are not null.
  double OutsideDistance(double x, double y, double* d_dx = nullptr, double* d_dy = nullptr) const;

 private:
  Camera camera_;
  cv::Mat mask_;
  int area_px_ = 0;
  bool reaches_border_ = false;  // the silhouette touches the image's border
  cv::Mat distance_;  // CV_32F, continuous, the camera's size
  cv::Mat flat_zero_;  // CV_8U: 255 where the lookup's 4 x 4 samples are all 0
  std::unique_ptr<ceres::Grid2D<float, 1>> grid_;
  std::unique_ptr<ceres::BiCubicInterpolator<ceres::Grid2D<float, 1>>> interpolator_;
  std::vector<Eigen::Vector2d> samples_;
  std::vector<Eigen::Vector2d> normals_;
};

}  // namespace mocap
