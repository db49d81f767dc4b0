// Overlay videos of a track over its sequence (`mocap overlay`): per camera, the colour frames
// with the fitted mesh (see-through, or its outline only), the skeleton (bone heads joined to
// their parents) and contacts (a ring at each foot in contact) drawn over them, and a mosaic of
// all views. Videos are MJPG .avi files, each written under a temporary name and renamed when
// complete. Frames are streamed: memory holds one frame per camera, whatever the length.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "model/body_model.h"
#include "model/mesh_io.h"
#include "tracking/export_track.h"

namespace mocap {

struct OverlayOptions {
  // Opacity of the mesh drawn over the frame, 0..1; 0 draws the outline only.
  double mesh_opacity = 0.45;
  // Height of one view in the mosaic (pixels); views keep their aspect ratio.
  int mosaic_tile_height_px = 480;
  // Views per mosaic row; 0 chooses about a square grid.
  int mosaic_columns = 0;
  // Crop each mosaic view to the region the body covers over the whole track (plus a margin),
  // at a 3:4 aspect; the per-camera videos are always whole frames.
  bool crop_mosaic = true;
  bool Check() const;  // logs each violated constraint and returns false
};

// What is drawn for one frame and view.
struct OverlayBody {
  const Mesh* mesh = nullptr;                // posed mesh, world (null: no pose this frame)
  const Eigen::Matrix3Xd* joints_m = nullptr;  // bone heads, world, model bone order
  std::map<std::string, bool> contacts;      // by bone name
  std::string contact_source;                // "track" or "ground truth", shown in the legend
};

// "contact (<source>): LeftFoot, ..." or "" when the body has no contact source.
std::string ContactLegend(const OverlayBody& body);

// `image` (the camera's colour frame) with the body drawn over it. Lines, dots and text are
// `pixels_per_screen_pixel` times their nominal size (at least 1), for images shown shrunk.
cv::Mat DrawOverlay(const BodyModel& model, const Camera& camera, const cv::Mat& image, const OverlayBody& body,
                    const OverlayOptions& options, double pixels_per_screen_pixel = 1.0);

struct OverlayStats {
  int frames = 0;
  int cameras = 0;
  double seconds = 0;
  std::vector<std::filesystem::path> videos;  // per camera, then the mosaic
};

// Writes <out_folder>/<camera>.avi for every camera of <sequence>/calibration.toml and
// <out_folder>/mosaic.avi, for the frames of `track` (frames the sequence does not have are an
// InputError). Contacts come from the track where it reports them, else from the sequence's
// ground truth when it has one. Mosaic frames listed in `png_frames` are also written as
// <out_folder>/mosaic_<frame>.png.
OverlayStats WriteOverlayVideos(const BodyModel& model, const ExportTrack& track, const std::filesystem::path& sequence,
                                const std::filesystem::path& out_folder, const OverlayOptions& options,
                                const std::vector<int>& png_frames);

}  // namespace mocap
