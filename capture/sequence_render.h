// Rendering a synthetic multi-view sequence with ground truth: a skinned body in a motion seen
// by a calibrated rig, written as a DESIGN.md sequence folder (colour video or images per camera
// over a background plate with mild sensor noise and a soft contact shadow, exact or noisy
// masks, background plates, calibration.toml, sequence.json and groundtruth/joints.json with
// per-foot contacts).
#pragma once

#include <array>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "capture/mask_noise.h"
#include "core/calibration.h"
#include "model/body_model.h"
#include "model/pose.h"

namespace mocap {

struct SequenceRenderOptions {
  double fps = 30;
  // 0 exact masks .. 3 poor segmentation (MaskNoiseOptions::FromLevel).
  int mask_noise_level = 0;
  // Standard deviation of the per-pixel sensor noise on colour frames (8-bit units).
  double sensor_noise = 2.0;
  // Colour frames as MJPG video per camera (videos/<camera>.avi) or as PNG images
  // (images/<camera>/<frame>.png).
  bool video = true;
  uint64_t seed = 1;
  // A foot is in contact while its lowest vertex is within this height of where that foot
  // stands (foot_floor_m) and it moves slower than contact_speed horizontally.
  double contact_height_m = 0.03;
  double contact_speed_m_s = 0.5;
  // Per foot (left, right), the height of its lowest vertex where it stands still: 0 on a flat
  // floor; a retargeted clip's legs may stand a few centimetres apart (StanceFootCorrection).
  std::array<double, 2> foot_floor_m = {0, 0};
  int threads = 0;  // 0: all cores
  // Written into sequence.json "source".
  std::string description;
  bool Check() const;  // logs each violated constraint and returns false
};

struct SequenceRenderStats {
  int frames = 0;
  int cameras = 0;
  double render_ms_per_frame = 0;  // rasterising all cameras (colour, depth, mask)
  double total_seconds = 0;
  // Mean IoU of the written masks against the exact ones (1 at level 0).
  double mask_iou = 1;
  // Share of frames with each foot in contact.
  double left_contact_fraction = 0;
  double right_contact_fraction = 0;
};

// Clothes and skin for a body: a colour per face from the face's main bone (legs and hips
// trousers, torso and arms a shirt, head, hands and feet as skin and shoes).
std::vector<cv::Vec3f> BodyFaceColors(const BodyModel& model);

// A background plate seen by `camera`: a tiled floor z = 0 and textured walls far away.
cv::Mat GenerateBackground(const Camera& camera, uint64_t seed);

// Renders the body (model with `shape`) in `poses` (world, Z up, floor z = 0) through every
// camera into the folder `out`, written under `out`.partial and renamed when complete (an
// existing `out` is replaced only when `replace`). Throws InputError on a bad option, an
// existing output or a failed write.
SequenceRenderStats RenderSequence(const BodyModel& model, const BodyShape& shape, const std::vector<Pose>& poses,
                                   const Calibration& calibration, const SequenceRenderOptions& options,
                                   const std::filesystem::path& out, bool replace);

// The ground truth's foot contacts of a motion (world Z up), as RenderSequence writes them: per
// frame, "LeftFoot" and "RightFoot" are in contact while the foot's lowest vertex is within
// options.contact_height_m of its floor (options.foot_floor_m) and the slower of its ankle and ball
// moves slower than options.contact_speed_m_s horizontally (central differences at options.fps).
std::vector<std::map<std::string, bool>> FloorFootContacts(const BodyModel& model, const BodyShape& shape,
                                                           const std::vector<Pose>& poses,
                                                           const SequenceRenderOptions& options);

// Moves a motion horizontally so that its mean root position lies over `target_xy`.
void CentreMotion(const Eigen::Vector2d& target_xy, std::vector<Pose>* poses);

}  // namespace mocap
