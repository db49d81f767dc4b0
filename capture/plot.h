// Line plots drawn with OpenCV, for reports users look at (per-frame errors, timings).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace mocap {

struct PlotSeries {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;  // NaN leaves a gap
  cv::Scalar color_bgr = cv::Scalar(200, 80, 30);
};

// A plot (CV_8UC3, width x height) of the series with axes, ticks, a title and a legend. The y
// axis starts at 0 and ends at the largest finite value (at least `min_y_max`).
cv::Mat PlotLines(const std::vector<PlotSeries>& series, const std::string& title, const std::string& x_label,
                  const std::string& y_label, int width = 900, int height = 400, double min_y_max = 1.0);

}  // namespace mocap
