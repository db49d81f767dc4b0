// Contact sheets of a sequence folder: a few frames of every camera with the silhouette's
// outline drawn over the colour image, for users (and reviewers) to look at.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "capture/frame_source.h"

namespace mocap {

// Reads one camera's colour frames in increasing frame order through its FrameSource
// (videos/<camera>.* decoded forward, never seeking back, or images/<camera>/), holding one
// frame at a time.
class ColourFrameReader {
 public:
  // Throws InputError naming the camera and folder when it has neither a video nor images, or
  // the video cannot be opened.
  ColourFrameReader(const std::filesystem::path& sequence, const std::string& camera);
  ~ColourFrameReader();
  ColourFrameReader(const ColourFrameReader&) = delete;
  ColourFrameReader& operator=(const ColourFrameReader&) = delete;

  // Frame `frame` (not before the previous one read). Throws InputError naming the file when
  // neither a video nor an image exists or the frame cannot be decoded.
  cv::Mat Read(int frame);

 private:
  std::string camera_;
  std::unique_ptr<FrameSource> source_;
  Frame frame_;  // the last frame read from the source
};

// Reads the colour frames `frames` of `camera` from videos/<camera>.* or images/<camera>/.
// Throws InputError naming the file when neither exists or a frame cannot be decoded.
std::vector<cv::Mat> ReadColourFrames(const std::filesystem::path& sequence, const std::string& camera,
                                      const std::vector<int>& frames);

// A grid (a row per camera, a column per frame) of colour frames scaled to `tile_height_px`,
// each with the outline of <masks_dir>/<camera>/<frame>.png in green when it exists
// (`masks_dir` empty: the sequence's masks/).
cv::Mat SequenceContactSheet(const std::filesystem::path& sequence, const std::vector<std::string>& cameras,
                             const std::vector<int>& frames, int tile_height_px,
                             const std::filesystem::path& masks_dir = {});

}  // namespace mocap
