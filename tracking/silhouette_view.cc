#include "tracking/silhouette_view.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "capture/silhouette.h"

namespace mocap {

SilhouetteView::SilhouetteView(const Camera& camera, const cv::Mat& mask, int contour_samples) : camera_(camera) {
  if (mask.type() != CV_8U || mask.cols != camera.intrinsics.width_px || mask.rows != camera.intrinsics.height_px) {
    throw std::invalid_argument("SilhouetteView: the mask must be CV_8U at the camera's size");
  }
  mask_ = mask > 127;
  area_px_ = cv::countNonZero(mask_);
  const int last_row = mask_.rows - 1, last_column = mask_.cols - 1;
  reaches_border_ = cv::countNonZero(mask_.row(0)) + cv::countNonZero(mask_.row(last_row)) +
                        cv::countNonZero(mask_.col(0)) + cv::countNonZero(mask_.col(last_column)) > 0;
  // Exact everywhere: the tracker's inside term follows the gradient from far away too.
  // When the person goes on out of view, where the image says nothing, the distance is to
  // wherever the person may be: the silhouette or anywhere beyond the image.
  distance_ = reaches_border_ ? OutsideDistanceOrBeyondImage(mask_) : OutsideDistanceTransform(mask_, /*margin_px=*/-1);
  if (!distance_.isContinuous()) distance_ = distance_.clone();
  grid_ = std::make_unique<ceres::Grid2D<float, 1>>(distance_.ptr<float>(), 0, mask.rows, 0, mask.cols);
  // The bicubic lookup at (x, y) reads the 4 x 4 samples from (⌊x⌋ − 1, ⌊y⌋ − 1), the border
  // repeated beyond the image; where all are 0 it is exactly 0 with a zero gradient.
  const cv::Mat zero = distance_ == 0;
  cv::erode(zero, flat_zero_, cv::Mat::ones(4, 4, CV_8U), cv::Point(1, 1), 1, cv::BORDER_REPLICATE);
  interpolator_ = std::make_unique<ceres::BiCubicInterpolator<ceres::Grid2D<float, 1>>>(*grid_);

  if (area_px_ == 0 || contour_samples <= 0) return;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask_.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  // Where the silhouette runs along the image's border its outline is the image's edge, not the
  // body's: those pixels are not samples of the body's outline.
  const auto on_border = [&](const cv::Point& pixel) {
    return pixel.x == 0 || pixel.y == 0 || pixel.x == last_column || pixel.y == last_row;
  };
  size_t total = 0;
  for (const auto& contour : contours) total += std::count_if(contour.begin(), contour.end(), std::not_fn(on_border));
  const double step = std::max(1.0, static_cast<double>(total) / contour_samples);
  double next = 0;
  size_t index = 0;
  for (const auto& contour : contours) {
    const int size = static_cast<int>(contour.size());
    for (int k = 0; k < size; ++k) {
      if (on_border(contour[k])) continue;
      if (static_cast<double>(index++) >= next) {
        samples_.emplace_back(contour[k].x, contour[k].y);
        // The outline's normal from its tangent over a few pixels either side.
        const cv::Point tangent = contour[(k + 3) % size] - contour[(k - 3 + 3 * size) % size];
        const Eigen::Vector2d normal(-tangent.y, tangent.x);
        normals_.push_back(normal.norm() > 0 ? Eigen::Vector2d(normal.normalized()) : Eigen::Vector2d::UnitX());
        next += step;
      }
    }
  }
}

double SilhouetteView::OutsideDistance(double x, double y, double* d_dx, double* d_dy) const {
  const double max_x = mask_.cols - 1, max_y = mask_.rows - 1;
  const double clamped_x = std::clamp(x, 0.0, max_x), clamped_y = std::clamp(y, 0.0, max_y);
  double value = 0, d_row = 0, d_column = 0;
  // Most model points fall well inside the silhouette: skip the interpolation there.
  const int row = static_cast<int>(clamped_y), column = static_cast<int>(clamped_x);
  if (flat_zero_.at<uchar>(row, column) != 0) {
    // 0 with a zero gradient
  } else if (row >= 1 && row + 2 < distance_.rows && column >= 1 && column + 2 < distance_.cols) {
    // Ceres' bicubic interpolation (its splines, in its order) with the 4 x 4 samples read
    // straight from the image instead of through the grid's clamped lookups.
    using Scalar = Eigen::Matrix<double, 1, 1>;
    const float* samples = distance_.ptr<float>(row - 1) + (column - 1);
    const double along = clamped_x - column;
    Scalar f[4], d_along[4];
    for (int k = 0; k < 4; ++k, samples += distance_.cols) {
      ceres::CubicHermiteSpline<1>(Scalar(samples[0]), Scalar(samples[1]), Scalar(samples[2]), Scalar(samples[3]), along,
                                   f[k].data(), d_along[k].data());
    }
    const double down = clamped_y - row;
    ceres::CubicHermiteSpline<1>(f[0], f[1], f[2], f[3], down, &value, &d_row);
    ceres::CubicHermiteSpline<1>(d_along[0], d_along[1], d_along[2], d_along[3], down, &d_column, nullptr);
  } else {
    interpolator_->Evaluate(clamped_y, clamped_x, &value, &d_row, &d_column);  // the border repeated
  }
  // Inside the image the interpolated field's gradient (zero where it is clamped at 0); beyond
  // it, the gradient of the distance to the border, unless the person may be there.
  double gx = clamped_x == x ? d_column : 0, gy = clamped_y == y ? d_row : 0;
  if (value < 0) value = 0, gx = clamped_x == x ? 0 : gx, gy = clamped_y == y ? 0 : gy;
  const double ex = x - clamped_x, ey = y - clamped_y;
  const double beyond = (ex == 0 && ey == 0) || reaches_border_ ? 0.0 : std::hypot(ex, ey);
  if (beyond > 0) {
    gx += ex / beyond;
    gy += ey / beyond;
  }
  if (d_dx != nullptr) *d_dx = gx;
  if (d_dy != nullptr) *d_dy = gy;
  return value + beyond;
}

}  // namespace mocap
