#include "capture/sequence_render.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "capture/image_util.h"
#include "capture/mesh_render.h"
#include "capture/sequence.h"
#include "core/error.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "model/body_state.h"
#include "model/pose_io.h"
#include "model/retarget.h"

namespace mocap {

namespace fs = std::filesystem;

namespace {

// Colours (BGR, before shading).
const cv::Vec3f kSkin(140, 165, 205);
const cv::Vec3f kShirt(70, 75, 165);
const cv::Vec3f kTrousers(115, 85, 60);
const cv::Vec3f kShoes(45, 45, 50);

bool Contains(const std::string& text, const char* part) { return text.find(part) != std::string::npos; }

cv::Vec3f ColourOfBone(const std::string& bone) {
  if (Contains(bone, "Foot") || Contains(bone, "Toe")) return kShoes;
  if (Contains(bone, "Hand") || Contains(bone, "Finger") || Contains(bone, "Thumb") || Contains(bone, "Neck") ||
      Contains(bone, "Head")) {
    return kSkin;
  }
  if (Contains(bone, "Leg") || Contains(bone, "Hip")) return kTrousers;
  return kShirt;
}

// A small deterministic hash for per-frame, per-camera seeds.
uint64_t Mix(uint64_t a, uint64_t b) {
  uint64_t x = a * 0x9E3779B97F4A7C15ull + b + 0x632BE59BD9B4E019ull;
  x ^= x >> 31;
  x *= 0xBF58476D1CE4E5B9ull;
  return x ^ (x >> 29);
}

// The soft shadow of the feet on the floor z = 0 as seen by `camera` (CV_32F, 0..1), from the
// foot vertices near the floor: each foot's floor points, filled as a convex polygon whose
// darkness fades with the foot's height, then blurred.
cv::Mat ContactShadow(const Eigen::Matrix3Xd& vertices, const std::vector<std::vector<int>>& feet, const Camera& camera) {
  constexpr double kReach = 0.08;  // metres above the floor that still shade it
  cv::Mat shadow(camera.intrinsics.height_px, camera.intrinsics.width_px, CV_32F, cv::Scalar(0));
  bool any = false;
  for (const std::vector<int>& foot : feet) {
    std::vector<cv::Point> points;
    double lowest = std::numeric_limits<double>::infinity();
    for (int v : foot) {
      const double height = vertices(2, v);
      lowest = std::min(lowest, height);
      if (height > kReach) continue;
      const Eigen::Vector3d floor_point(vertices(0, v), vertices(1, v), 0.0);
      if (!IsInFront(camera, floor_point)) continue;
      const Eigen::Vector2d pixel = ProjectWorldPoint(camera, floor_point);
      if (!pixel.allFinite() || pixel.cwiseAbs().maxCoeff() > 1e5) continue;
      points.emplace_back(static_cast<int>(std::lround(pixel.x())), static_cast<int>(std::lround(pixel.y())));
    }
    if (points.size() < 3) continue;
    std::vector<cv::Point> hull;
    cv::convexHull(points, hull);
    const double strength = std::clamp(1.0 - std::max(0.0, lowest) / kReach, 0.0, 1.0);
    cv::fillConvexPoly(shadow, hull, cv::Scalar(strength));
    any = true;
  }
  if (any) {
    const double sigma = std::max(1.0, 3.0 * camera.intrinsics.height_px / 960.0);
    cv::GaussianBlur(shadow, shadow, cv::Size(0, 0), sigma);
  }
  return shadow;
}

}  // namespace

bool SequenceRenderOptions::Check() const {
  bool ok = true;
  auto fail = [&ok](const char* what) {
    spdlog::error("render: {}", what);
    ok = false;
  };
  if (!(fps > 0)) fail("fps must be positive");
  if (mask_noise_level < 0 || mask_noise_level > 3) fail("the mask noise level must be 0, 1, 2 or 3");
  if (!(sensor_noise >= 0 && sensor_noise < 64)) fail("sensor noise must be in [0, 64)");
  if (!(contact_height_m > 0) || !(contact_speed_m_s > 0)) fail("contact thresholds must be positive");
  if (!std::isfinite(foot_floor_m[0]) || !std::isfinite(foot_floor_m[1])) fail("foot floor heights must be finite");
  if (threads < 0) fail("threads must not be negative");
  return ok;
}

std::vector<cv::Vec3f> BodyFaceColors(const BodyModel& model) {
  std::vector<cv::Vec3f> colours;
  colours.reserve(model.Data().faces.size());
  for (const std::vector<int>& face : model.Data().faces) {
    colours.push_back(ColourOfBone(model.Tree().Name(model.MainBones()[face.front()])));
  }
  return colours;
}

cv::Mat GenerateBackground(const Camera& camera, uint64_t seed) {
  constexpr double kRoomRadius = 7.0;   // walls on a cylinder around the origin
  constexpr double kCeiling = 3.2;
  constexpr double kTile = 0.5;
  const int width = camera.intrinsics.width_px;
  const int height = camera.intrinsics.height_px;
  cv::Mat plate(height, width, CV_8UC3);
  const Eigen::Vector3d centre = CameraCenterInWorld(camera);
  // Wall panels: a colour per 0.9 m of arc, drawn from the seed.
  cv::RNG panel_rng(seed);
  std::vector<cv::Vec3f> panels(64);
  for (cv::Vec3f& panel : panels) {
    panel = cv::Vec3f(static_cast<float>(panel_rng.uniform(120, 200)), static_cast<float>(panel_rng.uniform(120, 200)),
                      static_cast<float>(panel_rng.uniform(120, 200)));
  }
  const double arc_per_panel = 0.9 / kRoomRadius;
  for (int y = 0; y < height; ++y) {
    cv::Vec3b* row = plate.ptr<cv::Vec3b>(y);
    for (int x = 0; x < width; ++x) {
      const Eigen::Vector3d ray = BackProjectRayInWorld(camera, Eigen::Vector2d(x, y));
      cv::Vec3f colour(150, 150, 150);
      double t_floor = ray.z() < -1e-6 ? -centre.z() / ray.z() : std::numeric_limits<double>::infinity();
      // Distance along the ray to the wall cylinder |xy| = R.
      const double a = ray.head<2>().squaredNorm();
      const double b = 2 * centre.head<2>().dot(ray.head<2>());
      const double c = centre.head<2>().squaredNorm() - kRoomRadius * kRoomRadius;
      const double t_wall = a > 1e-12 ? (-b + std::sqrt(std::max(0.0, b * b - 4 * a * c))) / (2 * a)
                                      : std::numeric_limits<double>::infinity();
      if (t_floor < t_wall) {
        const Eigen::Vector3d p = centre + t_floor * ray;
        const bool light = (static_cast<int>(std::floor(p.x() / kTile)) + static_cast<int>(std::floor(p.y() / kTile))) % 2 == 0;
        colour = light ? cv::Vec3f(150, 155, 160) : cv::Vec3f(105, 110, 118);
      } else {
        const Eigen::Vector3d p = centre + t_wall * ray;
        if (p.z() > kCeiling) {
          colour = cv::Vec3f(215, 215, 210);
        } else {
          const double arc = std::atan2(p.y(), p.x()) + M_PI;
          const int panel = static_cast<int>(arc / arc_per_panel) % static_cast<int>(panels.size());
          colour = panels[panel] * static_cast<float>(0.75 + 0.25 * std::clamp(p.z() / kCeiling, 0.0, 1.0));
        }
      }
      row[x] = cv::Vec3b(cv::saturate_cast<uchar>(colour[0]), cv::saturate_cast<uchar>(colour[1]),
                         cv::saturate_cast<uchar>(colour[2]));
    }
  }
  // Texture: a smooth field of brightness changes and fine grain, fixed for the plate.
  cv::RNG texture_rng(Mix(seed, 7));
  cv::Mat coarse(std::max(2, height / 40), std::max(2, width / 40), CV_32F), fine(height, width, CV_32F);
  texture_rng.fill(coarse, cv::RNG::NORMAL, 0, 10);
  cv::resize(coarse, coarse, plate.size(), 0, 0, cv::INTER_CUBIC);
  texture_rng.fill(fine, cv::RNG::NORMAL, 0, 3);
  cv::Mat offset = coarse + fine, offset3;
  cv::merge(std::vector<cv::Mat>{offset, offset, offset}, offset3);
  cv::Mat plate_float;
  plate.convertTo(plate_float, CV_32FC3);
  plate_float += offset3;
  plate_float.convertTo(plate, CV_8UC3);
  return plate;
}

void CentreMotion(const Eigen::Vector2d& target_xy, std::vector<Pose>* poses) {
  if (poses->empty()) return;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Pose& pose : *poses) mean += pose.root_translation_m.head<2>();
  mean /= static_cast<double>(poses->size());
  for (Pose& pose : *poses) pose.root_translation_m.head<2>() += target_xy - mean;
}

std::vector<std::map<std::string, bool>> FloorFootContacts(const BodyModel& model, const BodyShape& shape,
                                                           const std::vector<Pose>& poses,
                                                           const SequenceRenderOptions& options) {
  const int num_frames = static_cast<int>(poses.size());
  const std::vector<std::vector<int>> feet = {FootVertices(model, "Left"), FootVertices(model, "Right")};
  const std::array<const char*, 2> names = {"LeftFoot", "RightFoot"};
  std::vector<std::array<double, 2>> lowest(num_frames);
  std::vector<Eigen::Matrix3Xd> joints(num_frames);
  BodyState<double> state(model);
  SetShape(model, shape, &state);
  for (int f = 0; f < num_frames; ++f) {
    SetPose(model, poses[f], &state);
    joints[f] = JointPositions(model, shape, poses[f]);
    for (int side = 0; side < 2; ++side) {
      lowest[f][side] = LowestHeight(state.posed_vertices, feet[side]);
    }
  }
  // Contacts: low and slow. The horizontal speed of a foot is the slower of its ankle and ball.
  auto bone = [&model](const char* name) { return model.Tree().Find(name).value_or(-1); };
  const int left_foot = bone("LeftFoot"), right_foot = bone("RightFoot");
  const int left_toe = bone("LeftToeBase"), right_toe = bone("RightToeBase");
  const std::array<std::array<int, 2>, 2> foot_joints = {{{left_foot, left_toe}, {right_foot, right_toe}}};
  std::vector<std::map<std::string, bool>> contacts(num_frames);
  for (int f = 0; f < num_frames; ++f) {
    const int before = std::max(0, f - 1), after = std::min(num_frames - 1, f + 1);
    for (int side = 0; side < 2; ++side) {
      double speed = std::numeric_limits<double>::infinity();
      for (int joint : foot_joints[side]) {
        if (joint < 0) continue;
        if (after == before) {
          speed = 0;
          continue;
        }
        const Eigen::Vector2d step = joints[after].col(joint).head<2>() - joints[before].col(joint).head<2>();
        speed = std::min(speed, step.norm() * options.fps / (after - before));
      }
      contacts[f][names[side]] =
          lowest[f][side] - options.foot_floor_m[side] < options.contact_height_m && speed < options.contact_speed_m_s;
    }
  }
  return contacts;
}

SequenceRenderStats RenderSequence(const BodyModel& model, const BodyShape& shape, const std::vector<Pose>& poses,
                                   const Calibration& calibration, const SequenceRenderOptions& options,
                                   const fs::path& out, bool replace) {
  if (!options.Check()) throw InputError("render: invalid options (see above)");
  if (poses.empty()) throw InputError("render: no frames to render");
  if (!calibration.Check()) throw InputError("render: the calibration is invalid (see above)");
  shape.CheckFor(model);
  if (fs::exists(out) && !replace) throw InputError(out.string() + ": exists (pass --force to replace it)");
  const auto start = std::chrono::steady_clock::now();
  const fs::path partial = out.string() + ".partial";
  fs::remove_all(partial);
  fs::create_directories(partial);

  const int num_cameras = static_cast<int>(calibration.cameras.size());
  const int num_frames = static_cast<int>(poses.size());
  const MaskNoiseOptions noise = MaskNoiseOptions::FromLevel(options.mask_noise_level);
  MeshRenderOptions look;
  look.face_colors_bgr = BodyFaceColors(model);
  const std::vector<std::vector<int>> feet = {FootVertices(model, "Left"), FootVertices(model, "Right")};

  WriteCalibrationToml(calibration, partial / "calibration.toml");
  std::vector<cv::Mat> plates(num_cameras);
  std::vector<cv::VideoWriter> writers(num_cameras);
  ParallelFor(num_cameras, options.threads, [&](int c) {
    const Camera& camera = calibration.cameras[c];
    plates[c] = GenerateBackground(camera, Mix(options.seed, c));
    WritePng(plates[c], BackgroundPath(partial, camera.name));
    fs::create_directories(partial / "masks" / camera.name);
    if (options.video) {
      fs::create_directories(partial / "videos");
      const fs::path path = VideoPath(partial, camera.name);
      writers[c].open(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), options.fps,
                      cv::Size(camera.intrinsics.width_px, camera.intrinsics.height_px));
      if (!writers[c].isOpened()) throw InputError(path.string() + ": cannot open an MJPG video for writing");
    } else {
      fs::create_directories(partial / "images" / camera.name);
    }
  });

  GroundTruth truth;
  truth.fps = options.fps;
  for (int b = 0; b < model.NumBones(); ++b) {
    truth.joint_names.push_back(model.Tree().Name(b));
    truth.bone_lengths_m[model.Tree().Name(b)] = shape.bone_lengths_m[b];
  }
  truth.contact_bones = {"LeftFoot", "RightFoot"};
  std::vector<double> render_ms(num_cameras, 0.0), iou_sum(num_cameras, 0.0);

  BodyState<double> state(model);
  SetShape(model, shape, &state);
  Mesh mesh{Eigen::Matrix3Xd(), model.Data().faces};
  Progress progress("render", "frames", num_frames);
  for (int f = 0; f < num_frames; ++f) {
    SetPose(model, poses[f], &state);
    mesh.vertices = state.Positions();
    truth.frames.push_back(GroundTruthFrame{f, JointPositions(model, shape, poses[f]), {}});
    ParallelFor(num_cameras, options.threads, [&](int c) {
      const Camera& camera = calibration.cameras[c];
      const cv::Mat shadow = ContactShadow(mesh.vertices, feet, camera);
      cv::Mat image, shade;
      cv::Mat one_minus = 1.0 - 0.45 * shadow;
      cv::merge(std::vector<cv::Mat>{one_minus, one_minus, one_minus}, shade);
      plates[c].convertTo(image, CV_32FC3);
      cv::multiply(image, shade, image);
      image.convertTo(image, CV_8UC3);
      cv::Mat depth, mask;
      const auto render_start = std::chrono::steady_clock::now();
      RenderMesh(mesh, camera, look, &image, &depth, &mask);
      render_ms[c] += 1000 * std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();
      const cv::Mat noisy = CorruptMask(mask, shadow > 0.25f, noise, Mix(Mix(options.seed, f), c));
      iou_sum[c] += MaskIoU(noisy, mask);
      if (options.sensor_noise > 0) {
        cv::Mat grain(image.size(), CV_16SC3);
        cv::RNG rng(Mix(Mix(options.seed, f), 1000 + c));
        rng.fill(grain, cv::RNG::NORMAL, 0, options.sensor_noise);
        cv::Mat wide;
        image.convertTo(wide, CV_16SC3);
        wide += grain;
        wide.convertTo(image, CV_8UC3);
      }
      WritePng(noisy, MaskPath(partial, camera.name, f));
      if (options.video) {
        writers[c].write(image);
      } else {
        WritePng(image, partial / "images" / camera.name / FrameFileName(f, "png"));
      }
    });
    progress.Advance(1);
  }
  for (cv::VideoWriter& writer : writers) writer.release();

  SequenceRenderStats stats;
  const std::vector<std::map<std::string, bool>> contacts = FloorFootContacts(model, shape, poses, options);
  int contact_frames[2] = {0, 0};
  for (int f = 0; f < num_frames; ++f) {
    truth.frames[f].contacts = contacts[f];
    for (int side = 0; side < 2; ++side) contact_frames[side] += contacts[f].at(truth.contact_bones[side]);
  }
  WriteGroundTruth(truth, partial);
  SequenceInfo info;
  info.fps = options.fps;
  info.num_frames = num_frames;
  info.source = options.description;
  WriteSequenceInfo(info, partial);

  if (fs::exists(out)) fs::remove_all(out);
  fs::rename(partial, out);
  stats.frames = num_frames;
  stats.cameras = num_cameras;
  double render_total = 0, iou_total = 0;
  for (int c = 0; c < num_cameras; ++c) {
    render_total += render_ms[c];
    iou_total += iou_sum[c];
  }
  stats.render_ms_per_frame = render_total / num_frames;
  stats.mask_iou = iou_total / (num_frames * num_cameras);
  stats.left_contact_fraction = static_cast<double>(contact_frames[0]) / num_frames;
  stats.right_contact_fraction = static_cast<double>(contact_frames[1]) / num_frames;
  stats.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return stats;
}

}  // namespace mocap
