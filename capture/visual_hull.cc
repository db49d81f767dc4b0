#include "capture/visual_hull.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

namespace mocap {

bool VisualHullOptions::Check() const {
  bool ok = true;
  if (!(voxel_m > 0) || !(radius_m > 0) || !(half_height_m > 0)) {
    spdlog::error("VisualHullOptions: voxel_m, radius_m and half_height_m must be positive");
    ok = false;
  }
  if (allowed_misses < 0 || min_views < 1) {
    spdlog::error("VisualHullOptions: allowed_misses must not be negative and min_views must be at least 1");
    ok = false;
  }
  return ok;
}

VisualHullFilter::VisualHullFilter(const std::vector<Camera>& cameras, const Eigen::Vector3d& centre_in_world,
                                   const Eigen::Vector3d& world_up, const VisualHullOptions& options)
    : options_(options) {
  if (!options.Check()) throw std::invalid_argument("VisualHullFilter: bad options");
  const Eigen::Vector3d up = world_up.normalized();
  const Eigen::Vector3d side = up.unitOrthogonal();
  const Eigen::Vector3d other = up.cross(side);
  const int across = static_cast<int>(std::ceil(2 * options.radius_m / options.voxel_m));
  const int tall = static_cast<int>(std::ceil(2 * options.half_height_m / options.voxel_m));
  std::vector<Eigen::Vector3d> centres;
  centres.reserve(static_cast<size_t>(across) * across * tall);
  for (int k = 0; k < tall; ++k) {
    for (int j = 0; j < across; ++j) {
      for (int i = 0; i < across; ++i) {
        const double a = -options.radius_m + (i + 0.5) * options.voxel_m;
        const double b = -options.radius_m + (j + 0.5) * options.voxel_m;
        if (a * a + b * b > options.radius_m * options.radius_m) continue;
        const double h = -options.half_height_m + (k + 0.5) * options.voxel_m;
        centres.push_back(centre_in_world + a * side + b * other + h * up);
      }
    }
  }
  num_voxels_ = static_cast<int>(centres.size());
  for (const Camera& camera : cameras) {
    const int width = camera.intrinsics.width_px;
    const int height = camera.intrinsics.height_px;
    sizes_.emplace_back(width, height);
    std::vector<int> pixels(centres.size(), -1);
    // The footprint of a voxel at the region's centre, with room for nearer ones.
    const double centre_depth = (camera.cam_from_world * centre_in_world).z();
    const double footprint = centre_depth > 0.1 ? 1.5 * camera.intrinsics.fx * options.voxel_m / centre_depth : 1.0;
    for (size_t v = 0; v < centres.size(); ++v) {
      const Eigen::Vector3d point_in_cam = camera.cam_from_world * centres[v];
      if (point_in_cam.z() < 0.1) continue;
      const Eigen::Vector2d point_in_image = ProjectToImage(camera.intrinsics, point_in_cam);
      const int x = static_cast<int>(std::lround(point_in_image.x()));
      const int y = static_cast<int>(std::lround(point_in_image.y()));
      if (x < 0 || y < 0 || x >= width || y >= height) continue;
      pixels[v] = y * width + x;
    }
    pixels_.push_back(std::move(pixels));
    footprint_px_.push_back(std::max(1, static_cast<int>(std::ceil(footprint))));
  }
}

std::vector<uchar> VisualHullFilter::Vote(const std::vector<cv::Mat>& masks) const {
  if (masks.size() != sizes_.size()) throw std::invalid_argument("VisualHullFilter: one mask per camera");
  const int num_cameras = static_cast<int>(masks.size());
  for (int c = 0; c < num_cameras; ++c) {
    if (!masks[c].empty() && (masks[c].size() != sizes_[c] || masks[c].type() != CV_8U)) {
      throw std::invalid_argument("VisualHullFilter: a mask is not CV_8U at its camera's size");
    }
  }
  // A voxel stays when few of the cameras that see it disagree.
  std::vector<uchar> keep(num_voxels_, 0);
  std::vector<const uchar*> data(num_cameras, nullptr);
  for (int c = 0; c < num_cameras; ++c) {
    if (!masks[c].empty()) data[c] = masks[c].data;
  }
  for (int v = 0; v < num_voxels_; ++v) {
    int inside = 0, outside = 0;
    for (int c = 0; c < num_cameras && outside <= options_.allowed_misses; ++c) {
      const int pixel = pixels_[c][v];
      if (data[c] == nullptr || pixel < 0) continue;
      (data[c][pixel] != 0 ? inside : outside) += 1;
    }
    keep[v] = inside >= options_.min_views && outside <= options_.allowed_misses;
  }
  return keep;
}

cv::Mat VisualHullFilter::Project(int camera, const std::vector<uchar>& voxels, int margin_px) const {
  cv::Mat region(sizes_[camera], CV_8U, cv::Scalar(0));
  for (int v = 0; v < num_voxels_; ++v) {
    if (voxels[v] && pixels_[camera][v] >= 0) region.data[pixels_[camera][v]] = 255;
  }
  // Grown within the bounding box of the projected voxels (plus the growth), not the image.
  const int radius = footprint_px_[camera] + margin_px;
  cv::Rect box = cv::boundingRect(region);
  if (box.area() == 0) return region;
  box = cv::Rect(box.x - radius, box.y - radius, box.width + 2 * radius, box.height + 2 * radius) &
        cv::Rect(cv::Point(), region.size());
  cv::Mat grown = region(box);
  // A square kernel: separable, so its cost does not grow with the radius.
  cv::dilate(grown, grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * radius + 1, 2 * radius + 1)));
  return region;
}

std::vector<cv::Mat> VisualHullFilter::Apply(const std::vector<cv::Mat>& masks, int* occupied) const {
  const std::vector<uchar> keep = Vote(masks);
  const int num_cameras = static_cast<int>(masks.size());
  if (occupied != nullptr) *occupied = static_cast<int>(std::count(keep.begin(), keep.end(), 1));
  // Cut each mask to the hull's projection.
  std::vector<cv::Mat> cut(num_cameras);
  for (int c = 0; c < num_cameras; ++c) {
    if (!masks[c].empty()) cv::bitwise_and(masks[c], Project(c, keep, 0), cut[c]);
  }
  return cut;
}

}  // namespace mocap
