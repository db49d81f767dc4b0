#include "tracking/overlay.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "capture/contact_sheet.h"
#include "capture/image_util.h"
#include "capture/mesh_render.h"
#include "capture/sequence.h"
#include "capture/sequence_render.h"
#include "capture/calibration_check.h"
#include "core/calibration.h"
#include "core/error.h"
#include "core/log.h"
#include "core/progress.h"
#include "model/body_state.h"
#include "model/pose_io.h"

namespace mocap {

namespace fs = std::filesystem;

bool OverlayOptions::Check() const {
  bool ok = true;
  if (!(mesh_opacity >= 0 && mesh_opacity <= 1)) {
    spdlog::error("OverlayOptions: mesh_opacity must be in [0, 1]");
    ok = false;
  }
  if (mosaic_tile_height_px < 16) {
    spdlog::error("OverlayOptions: mosaic_tile_height_px must be at least 16");
    ok = false;
  }
  if (mosaic_columns < 0) {
    spdlog::error("OverlayOptions: mosaic_columns must not be negative");
    ok = false;
  }
  return ok;
}

std::string ContactLegend(const OverlayBody& body) {
  if (body.contact_source.empty()) return "";
  std::string feet;
  for (const auto& [name, in_contact] : body.contacts) {
    if (in_contact) feet += (feet.empty() ? "" : ", ") + name;
  }
  return "contact (" + body.contact_source + "): " + (feet.empty() ? "none" : feet);
}

cv::Mat DrawOverlay(const BodyModel& model, const Camera& camera, const cv::Mat& image, const OverlayBody& body,
                    const OverlayOptions& options, double pixels_per_screen_pixel) {
  cv::Mat result = image.clone();
  if (body.mesh == nullptr || body.joints_m == nullptr) {
    cv::putText(result, "no pose", cv::Point(10, result.rows - 14), cv::FONT_HERSHEY_SIMPLEX, 0.6,
                cv::Scalar(40, 40, 240), 2, cv::LINE_AA);
    return result;
  }
  // The mesh: rendered alone, blended where it covers, outlined.
  cv::Mat render(image.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat depth(image.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat mask;
  MeshRenderOptions render_options;
  render_options.color_bgr = cv::Vec3f(250, 190, 80);  // light blue, apart from skin and clothes
  RenderMesh(*body.mesh, camera, render_options, &render, &depth, &mask);
  if (options.mesh_opacity > 0) {
    cv::Mat blended;
    cv::addWeighted(result, 1.0 - options.mesh_opacity, render, options.mesh_opacity, 0.0, blended);
    blended.copyTo(result, mask);
  }
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  cv::drawContours(result, contours, -1, cv::Scalar(255, 230, 120), 1, cv::LINE_AA);

  // The skeleton: every bone head joined to its parent's, joints as dots.
  const KinematicTree& tree = model.Tree();
  const double scale = std::max(1.0, pixels_per_screen_pixel);
  auto pixel = [&](int bone) {
    const Eigen::Vector2d point_in_image = ProjectWorldPoint(camera, body.joints_m->col(bone));
    return cv::Point2d(point_in_image.x(), point_in_image.y());
  };
  auto in_front = [&](int bone) { return (camera.cam_from_world * Eigen::Vector3d(body.joints_m->col(bone))).z() > 0.05; };
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    const int parent = tree.Parent(bone);
    if (parent < 0 || !in_front(bone) || !in_front(parent)) continue;
    const bool left = tree.Name(bone).rfind("Left", 0) == 0 || tree.Name(bone).rfind("LHip", 0) == 0;
    const bool right = tree.Name(bone).rfind("Right", 0) == 0 || tree.Name(bone).rfind("RHip", 0) == 0;
    const cv::Scalar colour = left ? cv::Scalar(240, 120, 30) : right ? cv::Scalar(40, 60, 230) : cv::Scalar(60, 200, 60);
    cv::line(result, pixel(parent), pixel(bone), colour, static_cast<int>(std::lround(2 * scale)), cv::LINE_AA);
  }
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    if (in_front(bone)) cv::circle(result, pixel(bone), static_cast<int>(std::lround(2 * scale)), cv::Scalar(255, 255, 255), -1, cv::LINE_AA);
  }

  // Contacts: a ring at each foot in contact.
  for (const auto& [name, in_contact] : body.contacts) {
    const std::optional<int> bone = tree.Find(name);
    if (!bone || !in_front(*bone) || !in_contact) continue;
    cv::circle(result, pixel(*bone), static_cast<int>(std::lround(9 * scale)), cv::Scalar(60, 230, 60),
               static_cast<int>(std::lround(2 * scale)), cv::LINE_AA);
  }
  if (!body.contact_source.empty()) {
    cv::putText(result, ContactLegend(body),
                cv::Point(10, result.rows - 14), cv::FONT_HERSHEY_SIMPLEX, 0.45 * scale, cv::Scalar(60, 230, 60),
                static_cast<int>(std::lround(scale)), cv::LINE_AA);
  }
  return result;
}

namespace {

// A video writer that writes under a temporary name and renames on Finish().
class AtomicVideo {
 public:
  AtomicVideo(fs::path path, double fps, cv::Size size) : path_(std::move(path)) {
    temporary_ = path_;
    temporary_.replace_filename(path_.stem().string() + ".partial" + path_.extension().string());
    writer_.open(temporary_.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, size);
    if (!writer_.isOpened()) throw InputError(temporary_.string() + ": cannot open a video for writing");
  }
  AtomicVideo(const AtomicVideo&) = delete;
  AtomicVideo& operator=(const AtomicVideo&) = delete;
  // An unfinished video (the run failed) leaves nothing behind.
  ~AtomicVideo() {
    if (finished_) return;
    writer_.release();
    std::error_code ignored;
    fs::remove(temporary_, ignored);
  }
  void Write(const cv::Mat& image) { writer_.write(image); }
  void Finish() {
    writer_.release();
    finished_ = true;
    std::error_code error;
    fs::rename(temporary_, path_, error);
    if (error) throw InputError(path_.string() + ": cannot rename the finished video: " + error.message());
  }

 private:
  fs::path path_, temporary_;
  cv::VideoWriter writer_;
  bool finished_ = false;
};

// The extent of a body's projection in one camera's image, grown over frames.
struct ImageExtent {
  double low_x = std::numeric_limits<double>::infinity(), low_y = low_x, high_x = -low_x, high_y = -low_x;

  void Add(const Camera& camera, const Mesh& mesh) {
    for (Eigen::Index v = 0; v < mesh.vertices.cols(); v += 7) {
      const Eigen::Vector3d vertex_in_world = mesh.vertices.col(v);
      if ((camera.cam_from_world * vertex_in_world).z() < 0.05) continue;
      const Eigen::Vector2d point_in_image = ProjectWorldPoint(camera, vertex_in_world);
      low_x = std::min(low_x, point_in_image.x());
      high_x = std::max(high_x, point_in_image.x());
      low_y = std::min(low_y, point_in_image.y());
      high_y = std::max(high_y, point_in_image.y());
    }
  }

  // The extent grown by a margin and to a 3:4 (width:height) aspect, inside an image of
  // `image_size`; the whole image when nothing was added.
  cv::Rect Region(cv::Size image_size) const {
    if (!(high_x > low_x && high_y > low_y)) return cv::Rect(cv::Point(0, 0), image_size);
    double height = 1.25 * (high_y - low_y), width = 1.25 * (high_x - low_x);
    height = std::max(height, width * 4.0 / 3.0);
    width = height * 3.0 / 4.0;
    width = std::min(width, static_cast<double>(image_size.width));
    height = std::min(height, static_cast<double>(image_size.height));
    const double left = std::clamp(0.5 * (low_x + high_x) - 0.5 * width, 0.0, image_size.width - width);
    const double top = std::clamp(0.5 * (low_y + high_y) - 0.5 * height, 0.0, image_size.height - height);
    return cv::Rect(static_cast<int>(left), static_cast<int>(top), static_cast<int>(width), static_cast<int>(height)) &
           cv::Rect(cv::Point(0, 0), image_size);
  }
};

}  // namespace

OverlayStats WriteOverlayVideos(const BodyModel& model, const ExportTrack& track, const fs::path& sequence,
                                const fs::path& out_folder, const OverlayOptions& options,
                                const std::vector<int>& png_frames) {
  if (!options.Check()) throw InputError("overlay: invalid options (see above)");
  const auto start = std::chrono::steady_clock::now();
  // The cameras with frames, their sizes made to agree with the videos.
  const Calibration calibration = OpenSequenceCameras(sequence).calibration;
  const SequenceInfo info = ReadSequenceInfo(sequence);
  fs::create_directories(out_folder);

  // Contacts: the track's, else the ground truth's.
  bool track_contacts = false;
  for (const ExportFrame& frame : track.frames) track_contacts = track_contacts || !frame.contacts.empty();
  std::map<int, std::map<std::string, bool>> truth_contacts;
  if (!track_contacts && fs::exists(sequence / "groundtruth" / "joints.json")) {
    for (const GroundTruthFrame& frame : ReadGroundTruth(sequence).frames) truth_contacts[frame.frame] = frame.contacts;
  }

  // The body of a frame, posed into `mesh` and `joints`.
  BodyState<double> state(model);
  Mesh mesh;
  mesh.faces = model.Data().faces;
  Eigen::Matrix3Xd joints;
  auto pose_body = [&](const ExportFrame& frame) {
    SetShape(model, frame.shape, &state);
    SetPose(model, frame.pose, &state);
    mesh.vertices = state.Positions();
    joints = JointPositions(model, frame.shape, frame.pose);
  };
  const int num_cameras = static_cast<int>(calibration.cameras.size());
  std::vector<cv::Size> image_sizes;
  for (const Camera& camera : calibration.cameras) {
    image_sizes.emplace_back(camera.intrinsics.width_px, camera.intrinsics.height_px);
  }

  // First pass: where each camera sees the body over the whole track (the mosaic's crop).
  std::vector<cv::Rect> regions;
  std::vector<ImageExtent> extents(num_cameras);
  if (options.crop_mosaic) {
    for (const ExportFrame& frame : track.frames) {
      if (!frame.has_pose) continue;
      pose_body(frame);
      for (int c = 0; c < num_cameras; ++c) extents[c].Add(calibration.cameras[c], mesh);
    }
  }
  for (int c = 0; c < num_cameras; ++c) {
    regions.push_back(options.crop_mosaic ? extents[c].Region(image_sizes[c]) : cv::Rect(cv::Point(0, 0), image_sizes[c]));
  }

  // Second pass, frame by frame (one frame per camera in memory): draw every view, write it to
  // its camera's video and as a tile of the mosaic.
  std::vector<std::unique_ptr<ColourFrameReader>> readers;
  std::vector<std::unique_ptr<AtomicVideo>> videos;
  std::vector<std::string> labels;
  for (int c = 0; c < num_cameras; ++c) {
    const Camera& camera = calibration.cameras[c];
    readers.push_back(std::make_unique<ColourFrameReader>(sequence, camera.name));
    videos.push_back(std::make_unique<AtomicVideo>(out_folder / (camera.name + ".avi"), info.fps, image_sizes[c]));
    labels.push_back(camera.name);
  }
  const int columns = options.mosaic_columns > 0
                          ? options.mosaic_columns
                          : static_cast<int>(std::ceil(std::sqrt(static_cast<double>(num_cameras) * 1.5)));
  const std::set<int> png_set(png_frames.begin(), png_frames.end());
  std::unique_ptr<AtomicVideo> mosaic_video;
  const fs::path mosaic_path = out_folder / "mosaic.avi";
  OverlayStats stats;
  stats.frames = static_cast<int>(track.frames.size());
  stats.cameras = num_cameras;
  Progress progress("overlay", "frames", stats.frames);
  for (const ExportFrame& frame : track.frames) {
    OverlayBody body;
    if (frame.has_pose) {
      pose_body(frame);
      body.mesh = &mesh;
      body.joints_m = &joints;
    }
    if (track_contacts) {
      body.contacts = frame.contacts;
      body.contact_source = "track";
    } else if (truth_contacts.count(frame.frame) > 0) {
      body.contacts = truth_contacts[frame.frame];
      body.contact_source = "ground truth";
    }
    std::vector<cv::Mat> tiles;
    for (int c = 0; c < num_cameras; ++c) {
      const cv::Mat image = readers[c]->Read(frame.frame);
      if (image.size() != image_sizes[c]) {
        throw InputError(sequence.string() + ": camera " + labels[c] + " frame " + std::to_string(frame.frame) + " is " +
                         std::to_string(image.cols) + "x" + std::to_string(image.rows) + ", the calibration says " +
                         std::to_string(image_sizes[c].width) + "x" + std::to_string(image_sizes[c].height));
      }
      const double tile_scale = static_cast<double>(options.mosaic_tile_height_px) / regions[c].height;
      const cv::Mat overlay = DrawOverlay(model, calibration.cameras[c], image, body, options, 1.0 / tile_scale);
      videos[c]->Write(overlay);
      cv::Mat tile;
      cv::resize(overlay(regions[c]), tile, cv::Size(), tile_scale, tile_scale, tile_scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
      // Views of different sizes are brought to the first one's size for the grid.
      if (!tiles.empty() && tile.size() != tiles.front().size()) cv::resize(tile, tile, tiles.front().size());
      tiles.push_back(tile);
    }
    std::vector<std::string> frame_labels = labels;
    frame_labels[0] += "  frame " + std::to_string(frame.frame) + "  " + frame.status;
    if (frame_labels.size() > 1) frame_labels[1] += "  " + ContactLegend(body);
    const cv::Mat mosaic = TileImages(tiles, columns, frame_labels);
    if (!mosaic_video) mosaic_video = std::make_unique<AtomicVideo>(mosaic_path, info.fps, mosaic.size());
    mosaic_video->Write(mosaic);
    if (png_set.count(frame.frame) > 0) WritePng(mosaic, out_folder / ("mosaic_" + FrameFileName(frame.frame, "png")));
    progress.Advance(1);
  }
  progress.Finish();
  for (int c = 0; c < num_cameras; ++c) {
    videos[c]->Finish();
    stats.videos.push_back(out_folder / (labels[c] + ".avi"));
  }
  if (mosaic_video) mosaic_video->Finish();
  stats.videos.push_back(mosaic_path);
  for (int frame : png_frames) {
    if (std::none_of(track.frames.begin(), track.frames.end(), [&](const ExportFrame& f) { return f.frame == frame; })) {
      spdlog::warn("overlay: --png frame {} is not in the track; no picture written", frame);
    }
  }
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return stats;
}

}  // namespace mocap
