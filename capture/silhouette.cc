#include "capture/silhouette.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

namespace mocap {

bool SilhouetteOptions::Check() const {
  bool ok = true;
  const auto require = [&ok](bool condition, const char* what) {
    if (!condition) {
      spdlog::error("SilhouetteOptions: {}", what);
      ok = false;
    }
  };
  require(working_scale > 0 && working_scale <= 1, "working_scale must be in (0, 1]");
  require(chroma_sigmas > 0 && chroma_floor >= 0, "chroma_sigmas must be positive and chroma_floor not negative");
  require(brightness_sigmas > 0 && brightness_floor >= 0,
          "brightness_sigmas must be positive and brightness_floor not negative");
  require(shadow_min_brightness > 0 && shadow_min_brightness < 1, "shadow_min_brightness must be in (0, 1)");
  require(plate_noise > 0 && min_noise > 0 && max_noise >= min_noise,
          "plate_noise and min_noise must be positive, max_noise at least min_noise");
  require(temporal_frames >= 0 && temporal_frames != 1 && temporal_frames != 2,
          "temporal_frames must be 0 (off) or at least 3");
  require(open_radius_px >= 0 && close_radius_px >= 0, "open_radius_px and close_radius_px must not be negative");
  require(max_hole_fraction >= 0 && max_hole_fraction < 1, "max_hole_fraction must be in [0, 1)");
  require(min_component_fraction >= 0 && min_component_fraction < 1, "min_component_fraction must be in [0, 1)");
  require(keep_fraction >= 0 && keep_fraction <= 1, "keep_fraction must be in [0, 1]");
  require(min_region_overlap >= 0 && min_region_overlap <= 1, "min_region_overlap must be in [0, 1]");
  require(region_radius_m >= 0 && region_half_height_m > 0,
          "region_radius_m must not be negative and region_half_height_m must be positive");
  require(hull_voxel_m >= 0 && hull_allowed_misses >= 0 && hull_min_views >= 1,
          "hull_voxel_m and hull_allowed_misses must not be negative, hull_min_views at least 1");
  return ok;
}

cv::Mat ForegroundMask(const cv::Mat& frame, const BackgroundModel& background, const SilhouetteOptions& options,
                       const cv::Rect& region_of_interest) {
  if (frame.type() != CV_8UC3 || frame.size() != background.colour.size()) {
    throw std::invalid_argument("ForegroundMask: frame must be CV_8UC3 of the background's size");
  }
  cv::Mat mask(frame.size(), CV_8U, cv::Scalar(0));
  const cv::Rect roi = region_of_interest.area() > 0 ? region_of_interest & cv::Rect(cv::Point(), frame.size())
                                                     : cv::Rect(cv::Point(), frame.size());
  const float chroma_sigmas = static_cast<float>(options.chroma_sigmas);
  const float chroma_floor = static_cast<float>(options.chroma_floor);
  const float brightness_sigmas = static_cast<float>(options.brightness_sigmas);
  const float brightness_floor = static_cast<float>(options.brightness_floor);
  const float shadow_min = static_cast<float>(options.shadow_min_brightness);
  for (int y = roi.y; y < roi.y + roi.height; ++y) {
    const uchar* image = frame.ptr<uchar>(y);
    const uchar* plate = background.colour.ptr<uchar>(y);
    const float* noise = background.noise.ptr<float>(y);
    uchar* out = mask.ptr<uchar>(y);
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const int e0 = image[3 * x] - plate[3 * x];
      const int e1 = image[3 * x + 1] - plate[3 * x + 1];
      const int e2 = image[3 * x + 2] - plate[3 * x + 2];
      // Both distortions are at most the colour difference itself, so a pixel that differs by
      // less than the smaller threshold is background without further work (most pixels).
      const float chroma_threshold = chroma_sigmas * noise[x] + chroma_floor;
      const float brightness_threshold = brightness_sigmas * noise[x] + brightness_floor;
      const float smaller_threshold = std::min(chroma_threshold, brightness_threshold);
      const float difference2 = static_cast<float>(e0 * e0 + e1 * e1 + e2 * e2);
      if (difference2 <= smaller_threshold * smaller_threshold) continue;
      const float i0 = image[3 * x], i1 = image[3 * x + 1], i2 = image[3 * x + 2];
      const float b0 = plate[3 * x], b1 = plate[3 * x + 1], b2 = plate[3 * x + 2];
      // Brightness distortion: the scale of the background colour closest to the pixel's.
      const float background_norm2 = b0 * b0 + b1 * b1 + b2 * b2 + 1.0f;
      const float alpha = (i0 * b0 + i1 * b1 + i2 * b2) / background_norm2;
      // Chromaticity distortion: what remains once the brightness change is taken out.
      const float d0 = i0 - alpha * b0, d1 = i1 - alpha * b1, d2 = i2 - alpha * b2;
      const float chroma2 = d0 * d0 + d1 * d1 + d2 * d2;
      const float brightness_change = (alpha - 1.0f) * std::sqrt(background_norm2);
      const bool different_colour = chroma2 > chroma_threshold * chroma_threshold;
      const bool brighter = brightness_change > brightness_threshold;
      const bool darker_than_shadow = alpha < shadow_min && -brightness_change > brightness_threshold;
      if (different_colour || brighter || darker_than_shadow) out[x] = 255;
    }
  }
  return mask;
}

namespace {

cv::Mat Disc(int radius_px) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius_px + 1, 2 * radius_px + 1));
}

// Fills the holes (background regions enclosed by the mask) smaller than `max_area_px`.
void FillSmallHoles(cv::Mat* mask, double max_area_px) {
  if (max_area_px <= 0) return;
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(*mask, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);
  for (size_t i = 0; i < contours.size(); ++i) {
    // In the two-level hierarchy, contours with a parent are the holes of an outer contour.
    if (hierarchy[i][3] >= 0 && cv::contourArea(contours[i]) <= max_area_px) {
      cv::drawContours(*mask, contours, static_cast<int>(i), cv::Scalar(255), cv::FILLED);
    }
  }
}

}  // namespace

cv::Mat CleanSilhouette(const cv::Mat& foreground, const cv::Mat& person_region, const SilhouetteOptions& options) {
  cv::Mat cleaned(foreground.size(), CV_8U, cv::Scalar(0));
  // All the work happens in the foreground's bounding box, grown by the closing radius.
  const int margin = options.close_radius_px + 2;
  cv::Rect roi = cv::boundingRect(foreground);
  if (roi.area() == 0) return cleaned;
  roi = cv::Rect(roi.x - margin, roi.y - margin, roi.width + 2 * margin, roi.height + 2 * margin) &
        cv::Rect(cv::Point(), foreground.size());
  cv::Mat mask = foreground(roi).clone();
  const cv::Mat region = person_region.empty() ? cv::Mat() : person_region(roi);
  if (options.open_radius_px > 0) cv::morphologyEx(mask, mask, cv::MORPH_OPEN, Disc(options.open_radius_px));
  if (options.close_radius_px > 0) cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, Disc(options.close_radius_px));
  const double image_area = static_cast<double>(foreground.total());
  FillSmallHoles(&mask, options.max_hole_fraction * image_area);

  // Components: keep those mostly inside the person's region, then drop the small ones.
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  std::vector<int> area(count, 0);
  int largest = 0;
  for (int label = 1; label < count; ++label) {
    const int label_area = stats.at<int>(label, cv::CC_STAT_AREA);
    int inside = label_area;
    if (!region.empty()) {
      const cv::Rect box(stats.at<int>(label, cv::CC_STAT_LEFT), stats.at<int>(label, cv::CC_STAT_TOP),
                         stats.at<int>(label, cv::CC_STAT_WIDTH), stats.at<int>(label, cv::CC_STAT_HEIGHT));
      inside = 0;
      for (int y = box.y; y < box.y + box.height; ++y) {
        const int* row_labels = labels.ptr<int>(y);
        const uchar* row_region = region.ptr<uchar>(y);
        for (int x = box.x; x < box.x + box.width; ++x) inside += row_labels[x] == label && row_region[x] != 0;
      }
    }
    if (inside >= options.min_region_overlap * label_area) {
      area[label] = label_area;
      largest = std::max(largest, label_area);
    }
  }
  const double min_area = std::max(options.min_component_fraction * image_area, options.keep_fraction * largest);
  std::vector<uchar> keep(count, 0);
  for (int label = 1; label < count; ++label) keep[label] = area[label] > 0 && area[label] >= min_area ? 255 : 0;
  cv::Mat kept = cleaned(roi);
  for (int y = 0; y < mask.rows; ++y) {
    const int* row_labels = labels.ptr<int>(y);
    uchar* row = kept.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x) row[x] = keep[row_labels[x]];
  }
  return cleaned;
}

cv::Mat PersonRegion(const Camera& camera, const Eigen::Vector3d& centre_in_world, const Eigen::Vector3d& world_up,
                     double radius_m, double half_height_m, double scale) {
  const cv::Size size(static_cast<int>(std::lround(camera.intrinsics.width_px * scale)),
                      static_cast<int>(std::lround(camera.intrinsics.height_px * scale)));
  cv::Mat region(size, CV_8U, cv::Scalar(0));
  const Eigen::Vector3d up = world_up.normalized();
  const Eigen::Vector3d side = up.unitOrthogonal();
  const Eigen::Vector3d other = up.cross(side);
  std::vector<cv::Point> points;
  constexpr int kAngles = 48;
  constexpr int kLevels = 9;
  for (int level = 0; level < kLevels; ++level) {
    const double height_m = -half_height_m + 2 * half_height_m * level / (kLevels - 1);
    for (int a = 0; a < kAngles; ++a) {
      const double angle = 2 * M_PI * a / kAngles;
      const Eigen::Vector3d point_in_world =
          centre_in_world + height_m * up + radius_m * (std::cos(angle) * side + std::sin(angle) * other);
      const Eigen::Vector3d point_in_cam = camera.cam_from_world * point_in_world;
      // A camera inside or too close to the cylinder sees it everywhere.
      if (point_in_cam.z() < 0.05) {
        region.setTo(255);
        return region;
      }
      const Eigen::Vector2d point_in_image = ProjectToImage(camera.intrinsics, point_in_cam) * scale;
      points.emplace_back(static_cast<int>(std::clamp(point_in_image.x(), -1e5, 1e5)),
                          static_cast<int>(std::clamp(point_in_image.y(), -1e5, 1e5)));
    }
  }
  std::vector<cv::Point> hull;
  cv::convexHull(points, hull);
  cv::fillConvexPoly(region, hull, cv::Scalar(255));
  return region;
}

namespace {

// The region of `mask` where distances are computed exactly (see DistanceTransforms).
cv::Rect ExactDistanceBox(const cv::Mat& inside, int margin_px) {
  const cv::Rect whole(cv::Point(), inside.size());
  const cv::Rect box = cv::boundingRect(inside);
  if (box.area() == 0) return box;  // no silhouette: nothing to measure from
  if (margin_px < 0) return whole;
  return cv::Rect(box.x - margin_px, box.y - margin_px, box.width + 2 * margin_px, box.height + 2 * margin_px) & whole;
}

cv::Mat OutsideDistanceIn(const cv::Mat& inside, const cv::Rect& box, int margin_px) {
  cv::Mat outside(inside.size(), CV_32F, cv::Scalar(0));
  if (box.area() == 0) return outside;
  cv::Mat exact = outside(box);
  cv::distanceTransform(~inside(box), exact, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  if (box.size() == inside.size()) return outside;
  const float margin = static_cast<float>(margin_px);
  for (int y = 0; y < outside.rows; ++y) {
    const float dy = static_cast<float>(std::max({0, box.y - y, y - (box.y + box.height - 1)}));
    float* row = outside.ptr<float>(y);
    for (int x = 0; x < outside.cols; ++x) {
      const float dx = static_cast<float>(std::max({0, box.x - x, x - (box.x + box.width - 1)}));
      if (dx > 0 || dy > 0) row[x] = margin + std::sqrt(dx * dx + dy * dy);
    }
  }
  return outside;
}

}  // namespace

SilhouetteDistances DistanceTransforms(const cv::Mat& mask, int margin_px) {
  SilhouetteDistances distances;
  const cv::Mat inside = mask > 127;
  const cv::Rect box = ExactDistanceBox(inside, margin_px);
  distances.outside_px = OutsideDistanceIn(inside, box, margin_px);
  distances.inside_px = cv::Mat(mask.size(), CV_32F, cv::Scalar(0));
  if (box.area() > 0) {
    cv::Mat exact = distances.inside_px(box);
    cv::distanceTransform(inside(box), exact, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  }
  return distances;
}

cv::Mat OutsideDistanceTransform(const cv::Mat& mask, int margin_px) {
  const cv::Mat inside = mask > 127;
  return OutsideDistanceIn(inside, ExactDistanceBox(inside, margin_px), margin_px);
}

cv::Mat OutsideDistanceOrBeyondImage(const cv::Mat& mask) {
  // One pixel of person all round: the distance to it is the distance to beyond the image.
  cv::Mat padded;
  cv::copyMakeBorder(mask > 127, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  const cv::Mat outside = OutsideDistanceIn(padded, cv::Rect(0, 0, padded.cols, padded.rows), -1);
  return outside(cv::Rect(1, 1, mask.cols, mask.rows)).clone();
}

Mog2Silhouettes::Mog2Silhouettes(const std::vector<cv::Mat>& training_frames, const SilhouetteOptions& options)
    : options_(options) {
  subtractor_ = cv::createBackgroundSubtractorMOG2(std::max<int>(1, static_cast<int>(training_frames.size())), 16.0,
                                                   /*detectShadows=*/true);
  cv::Mat ignored;
  for (const cv::Mat& frame : training_frames) subtractor_->apply(frame, ignored, -1);
}

cv::Mat Mog2Silhouettes::Apply(const cv::Mat& frame, const cv::Mat& person_region) {
  cv::Mat foreground;
  subtractor_->apply(frame, foreground, 0.0);
  // MOG2 marks shadows 127, the person 255.
  return CleanSilhouette(foreground == 255, person_region, options_);
}

}  // namespace mocap
