// What each static camera sees without the person: from an empty-scene plate, from a temporal
// model over the sequence (the per-pixel median ignores a person who moves), or both.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace mocap {

struct BackgroundModel {
  cv::Mat colour;    // CV_8UC3 (BGR) at the working size
  cv::Mat noise;     // CV_32F, per-pixel noise sigma (8-bit units) of the background's colour
  bool Empty() const { return colour.empty(); }
};

// A plate taken with the scene empty, resized to `size`; every pixel gets `noise_sigma`.
BackgroundModel BackgroundFromPlate(const cv::Mat& plate, cv::Size size, double noise_sigma);

// The per-pixel median of `frames` (CV_8UC3, all of `size` already), and a per-pixel noise
// sigma from the median absolute deviation (1.4826 MAD), clamped to [min_sigma, max_sigma].
// A person covering a pixel in fewer than half the frames does not enter it.
BackgroundModel TemporalBackground(const std::vector<cv::Mat>& frames, double min_sigma, double max_sigma);

// Both together: the plate's colour is matched to the temporal model by one gain per channel
// (fitted where the two agree), then the plate is used inside `person_region` (CV_8U, 255
// where the tracked person can be: a person who stands still there would enter the median)
// and the temporal model elsewhere (it holds what changed since the plate was taken, and
// removes people drawn into or standing in the plate away from the person's region).
BackgroundModel CombineBackgrounds(const BackgroundModel& plate, const BackgroundModel& temporal,
                                   const cv::Mat& person_region);

}  // namespace mocap
