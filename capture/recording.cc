#include "capture/recording.h"

#include <chrono>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>
#include <spdlog/spdlog.h>

#include "capture/sequence.h"
#include "core/error.h"
#include "core/file_util.h"

namespace mocap {

namespace fs = std::filesystem;

bool RecordOptions::Check() const {
  bool ok = capture.Check() && reader.Check();
  if (frames < 0 || seconds < 0) {
    spdlog::error("RecordOptions: frames and seconds must not be negative");
    ok = false;
  }
  return ok;
}

std::vector<std::string> RecordingCameraNames(int count) {
  std::vector<std::string> names;
  for (int i = 1; i <= count; ++i) {
    char name[16];
    std::snprintf(name, sizeof(name), "cam%02d", i);
    names.push_back(name);
  }
  return names;
}

RecordStats RecordSequence(std::vector<std::unique_ptr<FrameSource>> sources, const RecordOptions& options,
                           const fs::path& out, const std::atomic<bool>& stop) {
  if (!options.Check()) throw InputError("record options: see the messages above");
  if (fs::exists(out)) throw InputError(out.string() + ": already exists (a recording never overwrites)");
  const int num_cameras = static_cast<int>(sources.size());
  const std::vector<std::string> names = RecordingCameraNames(num_cameras);
  std::error_code error;
  fs::create_directories(out / "videos", error);
  fs::create_directories(out / "timestamps", error);
  if (error) throw InputError(out.string() + ": cannot create the folder (" + error.message() + ")");

  std::vector<cv::VideoWriter> writers(num_cameras);
  std::vector<std::ofstream> timestamps(num_cameras);
  std::vector<std::string> devices;
  for (int c = 0; c < num_cameras; ++c) {
    devices.push_back(sources[c]->Name());
    const fs::path video = out / "videos" / (names[c] + ".avi");
    writers[c].open(video.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), sources[c]->Fps(),
                    sources[c]->FrameSize());
    if (!writers[c].isOpened()) throw InputError(video.string() + ": cannot open for writing");
    timestamps[c].open(out / "timestamps" / (names[c] + ".csv"));
    timestamps[c] << "frame,group,timestamp_s\n";
  }
  const double fps = sources.front()->Fps();
  SequenceInfo info;
  info.fps = fps;
  info.source = "mocap record";
  WriteSequenceInfo(info, out);

  MultiCameraReader reader(std::move(sources), options.reader);
  RecordStats stats;
  std::vector<int> written(num_cameras, 0);
  const auto start = std::chrono::steady_clock::now();
  const auto elapsed_s = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  while (!stop) {
    if (options.frames > 0 && stats.groups >= options.frames) break;
    if (options.seconds > 0 && elapsed_s() >= options.seconds) break;
    std::optional<FrameGroup> group = reader.Next();
    if (!group) break;
    for (int c = 0; c < num_cameras; ++c) {
      const Frame& frame = group->frames[c];
      if (frame.status != FrameStatus::kOk) continue;
      writers[c].write(frame.image);
      // Flushed per frame: a crash keeps every timestamp of the frames written so far.
      timestamps[c] << written[c]++ << ',' << group->index << ',' << std::to_string(frame.timestamp_s) << '\n'
                    << std::flush;
    }
    ++stats.groups;
  }
  reader.Stop();
  for (cv::VideoWriter& writer : writers) writer.release();
  stats.seconds = elapsed_s();
  stats.cameras = reader.Stats();

  nlohmann::json report = {{"groups", stats.groups}, {"seconds", stats.seconds}, {"fps", fps}};
  for (int c = 0; c < num_cameras; ++c) {
    const CameraReadStats& camera = stats.cameras[c];
    report["cameras"].push_back({{"name", names[c]},
                                 {"device", devices[c]},
                                 {"frames_written", written[c]},
                                 {"frames_dropped", camera.frames_dropped},
                                 {"groups_missing", camera.groups_missing},
                                 {"end_reason", camera.end_reason}});
  }
  WriteFileAtomically(out / "record.json", report.dump(1) + "\n");
  return stats;
}

}  // namespace mocap
