#include "capture/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <opencv2/imgproc.hpp>

namespace mocap {
namespace {

// A "nice" tick step (1, 2 or 5 times a power of ten) for about `count` ticks over `range`.
double TickStep(double range, int count) {
  const double raw = range / std::max(1, count);
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double factor : {1.0, 2.0, 5.0, 10.0}) {
    if (factor * power >= raw) return factor * power;
  }
  return 10 * power;
}

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g", value);
  return text;
}

}  // namespace

cv::Mat PlotLines(const std::vector<PlotSeries>& series, const std::string& title, const std::string& x_label,
                  const std::string& y_label, int width, int height, double min_y_max) {
  cv::Mat plot(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 70, right = 20, top = 40, bottom = 50;
  const cv::Rect area(left, top, width - left - right, height - top - bottom);
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min, y_max = min_y_max;
  for (const PlotSeries& s : series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      x_min = std::min(x_min, s.x[i]);
      x_max = std::max(x_max, s.x[i]);
      if (std::isfinite(s.y[i])) y_max = std::max(y_max, s.y[i]);
    }
  }
  if (!std::isfinite(x_min)) x_min = 0, x_max = 1;
  if (x_max <= x_min) x_max = x_min + 1;
  y_max *= 1.05;
  auto to_pixel = [&](double x, double y) {
    return cv::Point(area.x + static_cast<int>(std::lround((x - x_min) / (x_max - x_min) * area.width)),
                     area.y + area.height - static_cast<int>(std::lround(y / y_max * area.height)));
  };
  const cv::Scalar ink(40, 40, 40), grid(225, 225, 225);
  const double y_step = TickStep(y_max, 5), x_step = TickStep(x_max - x_min, 8);
  for (double y = 0; y <= y_max; y += y_step) {
    cv::line(plot, to_pixel(x_min, y), to_pixel(x_max, y), grid, 1);
    cv::putText(plot, Number(y), to_pixel(x_min, y) + cv::Point(-60, 5), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1,
                cv::LINE_AA);
  }
  for (double x = std::ceil(x_min / x_step) * x_step; x <= x_max; x += x_step) {
    cv::line(plot, to_pixel(x, 0), to_pixel(x, y_max), grid, 1);
    cv::putText(plot, Number(x), to_pixel(x, 0) + cv::Point(-10, 20), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1,
                cv::LINE_AA);
  }
  cv::rectangle(plot, area, ink, 1);
  for (const PlotSeries& s : series) {
    for (size_t i = 1; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.y[i - 1]) || !std::isfinite(s.y[i])) continue;
      cv::line(plot, to_pixel(s.x[i - 1], s.y[i - 1]), to_pixel(s.x[i], s.y[i]), s.color_bgr, 2, cv::LINE_AA);
    }
  }
  cv::putText(plot, title, cv::Point(left, 25), cv::FONT_HERSHEY_SIMPLEX, 0.6, ink, 1, cv::LINE_AA);
  cv::putText(plot, x_label, cv::Point(area.x + area.width / 2 - 30, height - 12), cv::FONT_HERSHEY_SIMPLEX, 0.5, ink,
              1, cv::LINE_AA);
  cv::putText(plot, y_label, cv::Point(5, 25), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1, cv::LINE_AA);
  int legend_y = top + 20;
  for (const PlotSeries& s : series) {
    const cv::Point at(area.x + area.width - 200, legend_y);
    cv::line(plot, at, at + cv::Point(25, 0), s.color_bgr, 2, cv::LINE_AA);
    cv::putText(plot, s.label, at + cv::Point(32, 5), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1, cv::LINE_AA);
    legend_y += 20;
  }
  return plot;
}

cv::Mat PlotTimeline(const std::vector<TimelineRow>& rows, const std::vector<double>& x, const std::string& title,
                     const std::string& x_label, int width) {
  const int left = 170, right = 20, top = 40, bottom = 45, row_height = 22, row_gap = 12;
  const int height = top + bottom + static_cast<int>(rows.size()) * (row_height + row_gap);
  cv::Mat plot(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar ink(40, 40, 40), grey(200, 200, 200), red(40, 40, 220);
  const int cells = static_cast<int>(x.size());
  const double cell = cells > 0 ? static_cast<double>(width - left - right) / cells : 0;
  auto cell_left = [&](int i) { return left + static_cast<int>(std::lround(i * cell)); };
  for (size_t r = 0; r < rows.size(); ++r) {
    const TimelineRow& row = rows[r];
    const int y = top + static_cast<int>(r) * (row_height + row_gap);
    cv::putText(plot, row.label, cv::Point(8, y + row_height - 6), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1, cv::LINE_AA);
    for (int i = 0; i < cells && i < static_cast<int>(row.states.size()); ++i) {
      const cv::Rect box(cell_left(i), y, std::max(1, cell_left(i + 1) - cell_left(i) - 1), row_height);
      if (row.states[i] > 0) cv::rectangle(plot, box, row.color_bgr, cv::FILLED);
      if (row.states[i] < 0) cv::rectangle(plot, box, grey, cv::FILLED);
      if (i < static_cast<int>(row.marked.size()) && row.marked[i]) {
        cv::rectangle(plot, cv::Rect(box.x, y + row_height + 2, box.width, 5), red, cv::FILLED);
      }
    }
    cv::rectangle(plot, cv::Rect(left, y, cell_left(cells) - left, row_height), ink, 1);
  }
  if (cells > 0) {
    const double step = TickStep(x.back() - x.front() + 1, 10);
    for (int i = 0; i < cells; ++i) {
      if (std::fmod(x[i], step) != 0) continue;
      const int at = cell_left(i) + static_cast<int>(cell / 2);
      cv::line(plot, cv::Point(at, height - bottom), cv::Point(at, height - bottom + 5), ink, 1);
      cv::putText(plot, Number(x[i]), cv::Point(at - 10, height - bottom + 20), cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1,
                  cv::LINE_AA);
    }
  }
  cv::putText(plot, title, cv::Point(8, 25), cv::FONT_HERSHEY_SIMPLEX, 0.55, ink, 1, cv::LINE_AA);
  cv::putText(plot, x_label, cv::Point(left + (width - left - right) / 2 - 20, height - 6), cv::FONT_HERSHEY_SIMPLEX, 0.5,
              ink, 1, cv::LINE_AA);
  return plot;
}

}  // namespace mocap
