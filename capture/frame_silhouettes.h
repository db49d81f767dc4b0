// The silhouettes of one group of frames (a frame per camera) from ready background models:
// the colour test (or MOG2), clean-up, and agreement between cameras. Shared by the pass over
// a recorded sequence (capture/sequence_silhouettes.h) and live tracking (tracking/track_live.h).
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "capture/background_model.h"
#include "capture/frame_source.h"
#include "capture/silhouette.h"
#include "capture/visual_hull.h"
#include "core/camera.h"

namespace mocap {

// What one camera's silhouettes are made with.
struct CameraSilhouetteModel {
  cv::Size frame_size;    // the camera's frames
  cv::Size working_size;  // the masks' (frame_size times the working scale)
  Camera working_camera;  // the calibration at the working size
  cv::Mat person_region;  // CV_8U 255 where the person can be; empty: anywhere
  cv::Rect region_box;    // its bounding box (empty: the whole image)
  BackgroundModel background;
  std::unique_ptr<Mog2Silhouettes> mog2;  // the baseline instead of the colour test, when set
};

// A camera's working size and person region (a cylinder around `focus_in_world`, from
// `options`); the background is left to the caller.
CameraSilhouetteModel PrepareCameraSilhouettes(const Camera& calibrated, cv::Size frame_size,
                                               const Eigen::Vector3d& focus_in_world, const Eigen::Vector3d& world_up,
                                               const SilhouetteOptions& options);

// The agreement check between cameras (capture/visual_hull.h) for these cameras, or nullptr
// when `options` turn it off or there are fewer than 3 cameras.
std::unique_ptr<VisualHullFilter> MakeAgreementFilter(const std::vector<CameraSilhouetteModel>& cameras,
                                                      const Eigen::Vector3d& focus_in_world,
                                                      const Eigen::Vector3d& world_up, const SilhouetteOptions& options);

// The camera's person region, or the whole working image when it has none.
cv::Mat PersonRegionOrWhole(const CameraSilhouetteModel& camera);

// Where the person was in `samples` (per camera, frames at the working size taken at the same
// moments), per camera: each moment's silhouettes against that camera's `backgrounds`, cut by
// the visual hull, and the union of the hull's projections over all moments, grown by
// `margin_px`. Empty masks when the cameras agreed on too little to say.
std::vector<cv::Mat> PersonFootprints(const std::vector<std::vector<cv::Mat>>& samples,
                                      const std::vector<BackgroundModel>& backgrounds,
                                      const std::vector<CameraSilhouetteModel>& cameras, const VisualHullFilter& hull,
                                      const SilhouetteOptions& options, int margin_px);

// The frame resized to `size` (the frame itself when it has that size).
cv::Mat ToWorkingSize(const cv::Mat& image, cv::Size size);

// The masks (CV_8U 0/255 at each camera's working size) of a group's frames, cameras in
// parallel, then cut by `agreement` when not null. A camera whose frame is not kOk gets an
// empty mask.
std::vector<cv::Mat> FrameMasks(const std::vector<Frame>& frames, std::vector<CameraSilhouetteModel>* cameras,
                                const VisualHullFilter* agreement, const SilhouetteOptions& options, int threads);

}  // namespace mocap
