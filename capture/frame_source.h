// Where a camera's frames come from: a video file, a folder of images, or a live V4L2 device,
// behind one interface. Each frame carries its index and its capture time; a frame that cannot
// be decoded is delivered as such (status and reason), so a reader can record the gap and go on.
#pragma once

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

namespace mocap {

enum class FrameStatus {
  kOk,       // `image` holds the frame
  kCorrupt,  // the frame exists but could not be decoded; `image` is empty, `reason` says why
  kEnd,      // no more frames (end of file, or the device stopped); `reason` says why for devices
};

struct Frame {
  FrameStatus status = FrameStatus::kEnd;
  // Position in the source: 0, 1, 2, ... for files; the count of frames grabbed for devices.
  int index = 0;
  // Capture time in seconds: index / fps for files, the clock at grab time for devices.
  double timestamp_s = 0;
  cv::Mat image;  // CV_8UC3, BGR
  std::string reason;
};

// A source of one camera's frames. Not thread-safe: one thread reads a source.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The camera's name (the video file's or image folder's stem, or the device path).
  virtual const std::string& Name() const = 0;
  // The next frame; after a kEnd frame every call returns kEnd again.
  virtual Frame Read() = 0;
  // Frames in the source when known, else -1 (live devices).
  virtual int FrameCount() const = 0;
  // Nominal frame rate (frames per second); 0 when unknown.
  virtual double Fps() const = 0;
  // Frame size in pixels (width, height).
  virtual cv::Size FrameSize() const = 0;
  // True for live devices: frames are grouped by timestamp, and a slow consumer drops frames.
  virtual bool IsLive() const = 0;
};

// Seconds on a monotonic clock; replaceable so tests can drive live sources with a fake clock.
using Clock = std::function<double()>;
Clock SteadyClock();

// A video file read through OpenCV's FFmpeg back end. A frame that fails to decode while the
// file says more frames follow is returned as kCorrupt and reading goes on with the next one.
// Throws InputError naming the file when it is missing or cannot be opened.
std::unique_ptr<FrameSource> OpenVideoFile(const std::filesystem::path& path, double fps_if_unknown = 30);

// A folder of <frame:06d>.<png|jpg> images; a missing number is a gap (kCorrupt, "missing"),
// an unreadable image kCorrupt with the file named. Throws InputError when the folder holds no
// frame images.
std::unique_ptr<FrameSource> OpenImageFolder(const std::filesystem::path& folder, double fps);

struct V4L2Options {
  int width = 1280;
  int height = 720;
  double fps = 30;
  // Request MJPG from the device (most USB cameras reach their full rate only in MJPG).
  bool mjpg = true;
  // Driver buffers: small, so a frame is not stale when it is read.
  int buffers = 2;
  bool Check() const;  // logs each violated constraint and returns false
};

// A live V4L2 device (e.g. /dev/video0) through OpenCV's V4L2 back end (named explicitly:
// Debian's OpenCV would otherwise try GStreamer first). Each frame is stamped with `clock` when
// it is grabbed. Throws InputError naming the device when it does not exist or cannot be opened.
std::unique_ptr<FrameSource> OpenV4L2Device(const std::string& device, const V4L2Options& options,
                                            Clock clock = SteadyClock());

// A video file, or a folder of frame images when `path` is a folder.
std::unique_ptr<FrameSource> OpenFrameSource(const std::filesystem::path& path, double fps);

// The sources of a sequence folder's cameras: videos/<camera>.* when present, else
// images/<camera>/. Throws InputError naming the camera and the folder when neither exists.
std::vector<std::unique_ptr<FrameSource>> OpenSequenceSources(const std::filesystem::path& sequence,
                                                              const std::vector<std::string>& cameras,
                                                              double fps);

}  // namespace mocap
