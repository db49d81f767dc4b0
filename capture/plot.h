// Line plots and timelines drawn with OpenCV, for reports users look at (per-frame errors,
// timings, contact states).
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

// One row of a timeline: a state per x.
struct TimelineRow {
  std::string label;
  std::vector<int> states;  // 1 on (filled), 0 off (empty), −1 unknown (grey)
  cv::Scalar color_bgr = cv::Scalar(200, 80, 30);
  std::vector<bool> marked;  // optional: a red tick under the row where set (e.g. a disagreement)
};

// A timeline (CV_8UC3, `width` wide): a row of cells per TimelineRow, one cell per x (equally
// spaced; `x` labels the cells), labels on the left, x ticks below, a title above.
cv::Mat PlotTimeline(const std::vector<TimelineRow>& rows, const std::vector<double>& x, const std::string& title,
                     const std::string& x_label, int width = 1000);

}  // namespace mocap
