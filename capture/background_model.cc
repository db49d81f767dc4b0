#include "capture/background_model.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace mocap {

BackgroundModel BackgroundFromPlate(const cv::Mat& plate, cv::Size size, double noise_sigma) {
  if (plate.empty() || plate.type() != CV_8UC3) throw std::invalid_argument("BackgroundFromPlate: plate must be CV_8UC3");
  BackgroundModel model;
  if (plate.size() == size) {
    model.colour = plate.clone();
  } else {
    cv::resize(plate, model.colour, size, 0, 0, cv::INTER_AREA);
  }
  model.noise = cv::Mat(size, CV_32F, cv::Scalar(noise_sigma));
  return model;
}

BackgroundModel TemporalBackground(const std::vector<cv::Mat>& frames, double min_sigma, double max_sigma) {
  if (frames.empty()) throw std::invalid_argument("TemporalBackground: no frames");
  const cv::Size size = frames.front().size();
  for (const cv::Mat& frame : frames) {
    if (frame.size() != size || frame.type() != CV_8UC3) {
      throw std::invalid_argument("TemporalBackground: frames must be CV_8UC3 of one size");
    }
  }
  const int count = static_cast<int>(frames.size());
  BackgroundModel model;
  model.colour.create(size, CV_8UC3);
  model.noise.create(size, CV_32F);
  std::vector<uchar> values(count);
  std::vector<int> deviations(count);
  for (int y = 0; y < size.height; ++y) {
    cv::Vec3b* colour = model.colour.ptr<cv::Vec3b>(y);
    float* noise = model.noise.ptr<float>(y);
    for (int x = 0; x < size.width; ++x) {
      double sigma = 0;
      for (int channel = 0; channel < 3; ++channel) {
        for (int i = 0; i < count; ++i) values[i] = frames[i].ptr<cv::Vec3b>(y)[x][channel];
        std::nth_element(values.begin(), values.begin() + count / 2, values.end());
        const int median = values[count / 2];
        colour[x][channel] = static_cast<uchar>(median);
        for (int i = 0; i < count; ++i) deviations[i] = std::abs(frames[i].ptr<cv::Vec3b>(y)[x][channel] - median);
        std::nth_element(deviations.begin(), deviations.begin() + count / 2, deviations.end());
        sigma = std::max(sigma, 1.4826 * deviations[count / 2]);
      }
      noise[x] = static_cast<float>(std::clamp(sigma, min_sigma, max_sigma));
    }
  }
  return model;
}

BackgroundModel CombineBackgrounds(const BackgroundModel& plate, const BackgroundModel& temporal,
                                   const cv::Mat& person_region) {
  if (plate.Empty()) return temporal;
  if (temporal.Empty()) return plate;
  if (plate.colour.size() != temporal.colour.size() || person_region.size() != plate.colour.size()) {
    throw std::invalid_argument("CombineBackgrounds: sizes differ");
  }
  // One gain per channel brings the plate's exposure to the sequence's, fitted on the pixels
  // where plate and median agree to within 40 levels (both show the empty scene there).
  cv::Mat difference;
  cv::absdiff(plate.colour, temporal.colour, difference);
  std::vector<cv::Mat> channels;
  cv::split(difference, channels);
  const cv::Mat agree = cv::max(cv::max(channels[0], channels[1]), channels[2]) < 40;
  const cv::Scalar plate_mean = cv::mean(plate.colour, agree);
  const cv::Scalar temporal_mean = cv::mean(temporal.colour, agree);
  cv::Mat plate_adjusted;
  plate.colour.convertTo(plate_adjusted, CV_32FC3);
  std::vector<cv::Mat> plate_channels;
  cv::split(plate_adjusted, plate_channels);
  for (int channel = 0; channel < 3; ++channel) {
    const double gain = plate_mean[channel] > 1 ? temporal_mean[channel] / plate_mean[channel] : 1.0;
    plate_channels[channel] *= std::clamp(gain, 0.5, 2.0);
  }
  cv::merge(plate_channels, plate_adjusted);
  BackgroundModel model;
  plate_adjusted.convertTo(model.colour, CV_8UC3);
  temporal.colour.copyTo(model.colour, ~person_region);
  model.noise = temporal.noise.clone();
  plate.noise.copyTo(model.noise, person_region);
  return model;
}

}  // namespace mocap
