#include "capture/frame_silhouettes.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "capture/camera_rig.h"
#include "core/parallel.h"

namespace mocap {

CameraSilhouetteModel PrepareCameraSilhouettes(const Camera& calibrated, cv::Size frame_size,
                                               const Eigen::Vector3d& focus_in_world, const Eigen::Vector3d& world_up,
                                               const SilhouetteOptions& options) {
  CameraSilhouetteModel camera;
  camera.frame_size = frame_size;
  camera.working_size = cv::Size(std::max(1, static_cast<int>(std::lround(frame_size.width * options.working_scale))),
                                 std::max(1, static_cast<int>(std::lround(frame_size.height * options.working_scale))));
  camera.working_camera = ResizeCameraImage(calibrated, camera.working_size.width, camera.working_size.height);
  if (options.region_radius_m > 0) {
    camera.person_region = PersonRegion(calibrated, focus_in_world, world_up, options.region_radius_m,
                                        options.region_half_height_m, options.working_scale);
    if (camera.person_region.size() != camera.working_size) {
      cv::resize(camera.person_region, camera.person_region, camera.working_size, 0, 0, cv::INTER_NEAREST);
    }
  }
  if (!camera.person_region.empty()) camera.region_box = cv::boundingRect(camera.person_region);
  return camera;
}

std::unique_ptr<VisualHullFilter> MakeAgreementFilter(const std::vector<CameraSilhouetteModel>& cameras,
                                                      const Eigen::Vector3d& focus_in_world,
                                                      const Eigen::Vector3d& world_up, const SilhouetteOptions& options) {
  const int num_cameras = static_cast<int>(cameras.size());
  if (options.hull_voxel_m <= 0 || options.region_radius_m <= 0 || num_cameras < 3) return nullptr;
  VisualHullOptions hull_options;
  hull_options.voxel_m = options.hull_voxel_m;
  hull_options.radius_m = options.region_radius_m;
  hull_options.half_height_m = options.region_half_height_m;
  hull_options.allowed_misses = options.hull_allowed_misses;
  hull_options.min_views = std::min(options.hull_min_views, num_cameras);
  std::vector<Camera> working_cameras;
  for (const CameraSilhouetteModel& camera : cameras) working_cameras.push_back(camera.working_camera);
  return std::make_unique<VisualHullFilter>(working_cameras, focus_in_world, world_up, hull_options);
}

cv::Mat PersonRegionOrWhole(const CameraSilhouetteModel& camera) {
  return !camera.person_region.empty() ? camera.person_region : cv::Mat(camera.working_size, CV_8U, cv::Scalar(255));
}

std::vector<cv::Mat> PersonFootprints(const std::vector<std::vector<cv::Mat>>& samples,
                                      const std::vector<BackgroundModel>& backgrounds,
                                      const std::vector<CameraSilhouetteModel>& cameras, const VisualHullFilter& hull,
                                      const SilhouetteOptions& options, int margin_px) {
  size_t moments = samples.empty() ? 0 : samples.front().size();
  for (const std::vector<cv::Mat>& camera : samples) moments = std::min(moments, camera.size());
  std::vector<uchar> visited(hull.VoxelCount(), 0);
  for (size_t s = 0; s < moments; ++s) {
    std::vector<cv::Mat> masks;
    for (size_t c = 0; c < samples.size(); ++c) {
      masks.push_back(CleanSilhouette(ForegroundMask(samples[c][s], backgrounds[c], options, cameras[c].region_box),
                                      cameras[c].person_region, options));
    }
    const std::vector<uchar> occupied = hull.Vote(masks);
    for (size_t v = 0; v < visited.size(); ++v) visited[v] |= occupied[v];
  }
  std::vector<cv::Mat> footprints(samples.size());
  if (std::count(visited.begin(), visited.end(), 1) < 50) return footprints;
  for (size_t c = 0; c < samples.size(); ++c) footprints[c] = hull.Project(static_cast<int>(c), visited, margin_px);
  return footprints;
}

cv::Mat ToWorkingSize(const cv::Mat& image, cv::Size size) {
  if (image.size() == size) return image;
  cv::Mat resized;
  cv::resize(image, resized, size, 0, 0, cv::INTER_AREA);
  return resized;
}

std::vector<cv::Mat> FrameMasks(const std::vector<Frame>& frames, std::vector<CameraSilhouetteModel>* cameras,
                                const VisualHullFilter* agreement, const SilhouetteOptions& options, int threads) {
  std::vector<cv::Mat> masks(cameras->size());
  ParallelFor(static_cast<int>(cameras->size()), threads, [&](int c) {
    const Frame& frame = frames[c];
    if (frame.status != FrameStatus::kOk) return;
    CameraSilhouetteModel& camera = (*cameras)[c];
    const cv::Mat image = ToWorkingSize(frame.image, camera.working_size);
    masks[c] = camera.mog2 ? camera.mog2->Apply(image, camera.person_region)
                           : CleanSilhouette(ForegroundMask(image, camera.background, options, camera.region_box),
                                             camera.person_region, options);
  });
  if (agreement != nullptr) masks = agreement->Apply(masks);
  return masks;
}

}  // namespace mocap
