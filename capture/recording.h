// Recording live cameras into a DESIGN.md sequence folder: an MJPG video per camera
// (videos/<camera>.avi), each frame's capture time (timestamps/<camera>.csv: frame, group,
// timestamp_s), sequence.json, and record.json with what was dropped or lost per camera.
#pragma once

#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include "capture/frame_source.h"
#include "capture/multi_camera_reader.h"

namespace mocap {

struct RecordOptions {
  V4L2Options capture;
  // Stop after this many frame groups or seconds (0: until stopped).
  int frames = 0;
  double seconds = 0;
  MultiCameraReaderOptions reader;
  bool Check() const;  // logs each violated constraint and returns false
};

struct RecordStats {
  int groups = 0;  // frame groups written
  double seconds = 0;
  std::vector<CameraReadStats> cameras;
};

// The camera names a recording gives its devices: cam01, cam02, ... in the order given.
std::vector<std::string> RecordingCameraNames(int count);

// Records the sources (already opened, e.g. with OpenV4L2Device) grouped by capture time into
// the folder `out`, which must not exist. A group with a camera missing writes no frame for
// it (the gap is in its timestamps file and record.json). Stops at the limits of `options`,
// when `stop` becomes true (e.g. on Ctrl-C), or when every camera has ended; what was written
// until then stays valid. Throws InputError when `out` exists or cannot be written.
RecordStats RecordSequence(std::vector<std::unique_ptr<FrameSource>> sources, const RecordOptions& options,
                           const std::filesystem::path& out, const std::atomic<bool>& stop);

}  // namespace mocap
