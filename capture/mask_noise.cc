#include "capture/mask_noise.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

namespace mocap {

MaskNoiseOptions MaskNoiseOptions::FromLevel(int level) {
  MaskNoiseOptions options;
  switch (level) {
    case 0:
      return options;
    case 1:
      return MaskNoiseOptions{1, 1.0, 1, 1, 4, true};
    case 2:
      return MaskNoiseOptions{2, 2.0, 3, 2, 7, true};
    case 3:
      return MaskNoiseOptions{4, 3.0, 6, 4, 12, true};
    default:
      throw std::invalid_argument("mask noise level " + std::to_string(level) + " is outside 0..3");
  }
}

bool MaskNoiseOptions::IsExact() const {
  return boundary_px == 0 && roughness_px == 0 && holes == 0 && blobs == 0 && !shadow;
}

cv::Mat CorruptMask(const cv::Mat& mask, const cv::Mat& shadow, const MaskNoiseOptions& options, uint64_t seed) {
  cv::Mat noisy = mask.clone();
  if (options.IsExact()) return noisy;
  cv::RNG rng(seed);
  const double scale = mask.rows / 960.0;
  if (options.shadow && !shadow.empty()) cv::bitwise_or(noisy, shadow, noisy);
  const int shift = static_cast<int>(std::lround(options.boundary_px * scale * rng.uniform(-1.0, 1.0)));
  if (shift != 0) {
    const int size = 2 * std::abs(shift) + 1;
    const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(size, size));
    if (shift > 0) {
      cv::dilate(noisy, noisy, kernel);
    } else {
      cv::erode(noisy, noisy, kernel);
    }
  }
  if (options.roughness_px > 0) {
    // A blurred mask re-thresholded at a level that wanders over the image roughens the edge.
    cv::Mat blurred, wander(std::max(2, mask.rows / 64), std::max(2, mask.cols / 64), CV_32F);
    noisy.convertTo(blurred, CV_32F, 1.0 / 255);
    const double sigma = options.roughness_px * scale;
    cv::GaussianBlur(blurred, blurred, cv::Size(0, 0), sigma);
    rng.fill(wander, cv::RNG::UNIFORM, 0.3, 0.7);
    cv::resize(wander, wander, mask.size(), 0, 0, cv::INTER_CUBIC);
    cv::compare(blurred, wander, noisy, cv::CMP_GT);
  }
  std::vector<cv::Point> inside;
  cv::findNonZero(mask, inside);
  if (!inside.empty()) {
    const cv::Rect box = cv::boundingRect(inside);
    const int radius_max = std::max(2, static_cast<int>(options.blob_radius_px * scale));
    const int holes = rng.uniform(0, options.holes + 1);
    for (int i = 0; i < holes; ++i) {
      const cv::Point centre = inside[rng.uniform(0, static_cast<int>(inside.size()))];
      const cv::Size axes(rng.uniform(1, radius_max + 1), rng.uniform(1, radius_max + 1));
      cv::ellipse(noisy, centre, axes, rng.uniform(0.0, 180.0), 0, 360, cv::Scalar(0), cv::FILLED);
    }
    const int blobs = rng.uniform(0, options.blobs + 1);
    for (int i = 0; i < blobs; ++i) {
      // Near the person: within the bounding box grown by half its size.
      const cv::Point centre(box.x + rng.uniform(-box.width / 2, box.width + box.width / 2 + 1),
                             box.y + rng.uniform(-box.height / 4, box.height + box.height / 4 + 1));
      const cv::Size axes(rng.uniform(2, 2 * radius_max + 1), rng.uniform(2, 2 * radius_max + 1));
      cv::ellipse(noisy, centre, axes, rng.uniform(0.0, 180.0), 0, 360, cv::Scalar(255), cv::FILLED);
    }
  }
  return noisy;
}

double MaskIoU(const cv::Mat& a, const cv::Mat& b) {
  const cv::Mat fa = a > 127, fb = b > 127;
  const double intersection = cv::countNonZero(fa & fb);
  const double united = cv::countNonZero(fa | fb);
  return united > 0 ? intersection / united : 1.0;
}

}  // namespace mocap
