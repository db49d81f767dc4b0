// The live path (tracking/track_live.h) on recorded cameras read as a live run reads them:
// silhouettes made from the frames as they arrive, against a background taken from the first
// frames of the empty scene, or from plates matched to the first frames.
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "capture/frame_source.h"
#include "capture/sequence.h"
#include "tests/scratch_folder.h"
#include "tests/tracking/default_model.h"
#include "tests/tracking/rendered_walk.h"
#include "tracking/evaluation.h"
#include "tracking/track_live.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

TEST(TrackLiveTest, TracksCamerasFromTheirFramesWithTheEmptySceneFirst) {
  const testing::ScratchFolder folder;
  const fs::path sequence = folder / "seq";
  testing::RenderRingWalk(sequence, 10, 8);

  // Each camera as an image folder: 5 frames of the empty scene, then the rendered video's 8;
  // one frame of cam_02 is lost (tracked frame 3).
  const int empty_frames = 5;
  std::vector<std::unique_ptr<FrameSource>> sources;
  for (int c = 1; c <= 6; ++c) {
    const std::string name = "cam_0" + std::to_string(c);
    const fs::path images = folder / "images" / name;
    fs::create_directories(images);
    const cv::Mat plate = cv::imread(FindBackground(sequence, name)->string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(plate.empty());
    // The empty scene through the same codec as the frames (MJPG), as a camera delivers both.
    const fs::path empty_video = folder / (name + "_empty.avi");
    {
      cv::VideoWriter writer(empty_video.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30, plate.size());
      ASSERT_TRUE(writer.isOpened());
      for (int k = 0; k < empty_frames; ++k) writer.write(plate);
    }
    cv::VideoCapture empty(empty_video.string());
    cv::Mat decoded;
    for (int k = 0; k < empty_frames && empty.read(decoded); ++k) {
      cv::imwrite((images / FrameFileName(k, "png")).string(), decoded);
    }
    cv::VideoCapture video((sequence / "videos" / (name + ".avi")).string());
    cv::Mat image;
    for (int k = 0; video.read(image); ++k) {
      if (c == 2 && k == 3) continue;
      cv::imwrite((images / FrameFileName(empty_frames + k, "png")).string(), image);
    }
    sources.push_back(OpenImageFolder(images, 30));
  }

  LiveTrackJob job;
  job.calibration = sequence / "calibration.toml";
  job.out = folder / "track";
  job.empty_frames = empty_frames;
  SilhouetteOptions silhouettes;
  silhouettes.working_scale = 1.0;
  const SequenceTrackStats stats =
      TrackLive(job, std::move(sources), testing::DefaultModel(), testing::DefaultRig(), testing::FastTrackerOptions(), silhouettes);
  EXPECT_EQ(stats.frames, 8);
  EXPECT_EQ(stats.tracked, 8);

  std::ifstream file(job.out / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(file);
  EXPECT_EQ(summary.at("reading").size(), 6u);
  EXPECT_EQ(summary.at("reading")[1].at("frames_corrupt"), 1) << summary.at("reading").dump(1);
  ASSERT_EQ(summary.at("input_problems").size(), 1u) << summary.at("input_problems").dump(1);
  EXPECT_EQ(summary.at("input_problems")[0].at("camera"), "cam_02");
  EXPECT_EQ(summary.at("input_problems")[0].at("frame_ranges"), nlohmann::json::parse("[[3, 3]]"));

  // Measured 28.9 mm on 2026-12-15 (the same frames from exact masks: 21.4 mm, tracker_test; with the
  // empty scene as lossless PNGs against MJPG frames: 83.7 mm, the codec's noise taken for the person).
  const Evaluation evaluation = Evaluate(ReadGroundTruth(sequence), ReadTrack(job.out), {});
  std::printf("live from frames: %d scored, MPJPE %.1f mm, bone length error %.1f mm\n", evaluation.scored_frames,
              evaluation.mpjpe_mm, evaluation.bone_length_error_mm);
  EXPECT_EQ(evaluation.scored_frames, 8);
  EXPECT_LT(evaluation.mpjpe_mm, 45.0);
}

// Plates taken in other light than the frames (20 % darker) with a box in the scene since: the
// plates alone make the whole image foreground, and the first frames' median matches them.
TEST(TrackLiveTest, MatchesPlatesToTheFirstFrames) {
  const testing::ScratchFolder folder;
  const fs::path sequence = folder / "seq";
  testing::RenderRingWalk(sequence, 10, 8);
  const auto track = [&](int temporal_frames, const std::string& name) {
    std::vector<std::unique_ptr<FrameSource>> sources;
    for (int c = 1; c <= 6; ++c) {
      const std::string camera = "cam_0" + std::to_string(c);
      const fs::path images = folder / (name + "_images") / camera;
      fs::create_directories(images);
      cv::VideoCapture video((sequence / "videos" / (camera + ".avi")).string());
      cv::Mat image;
      for (int k = 0; video.read(image); ++k) {
        cv::rectangle(image, cv::Rect(4, 4, image.cols / 8, image.rows / 8), cv::Scalar(40, 160, 220), cv::FILLED);
        cv::imwrite((images / FrameFileName(k, "png")).string(), image);
      }
      sources.push_back(OpenImageFolder(images, 30));
      const cv::Mat plate = cv::imread(FindBackground(sequence, camera)->string(), cv::IMREAD_COLOR);
      fs::create_directories(folder / "plates");
      cv::imwrite((folder / "plates" / (camera + ".png")).string(), plate * 0.8);
    }
    LiveTrackJob job;
    job.calibration = sequence / "calibration.toml";
    job.out = folder / name;
    job.backgrounds = folder / "plates";
    SilhouetteOptions silhouettes;
    silhouettes.working_scale = 1.0;
    silhouettes.temporal_frames = temporal_frames;
    return TrackLive(job, std::move(sources), testing::DefaultModel(), testing::DefaultRig(), testing::FastTrackerOptions(),
                     silhouettes);
  };
  const SequenceTrackStats matched = track(25, "matched");
  EXPECT_EQ(matched.frames, 8);
  EXPECT_EQ(matched.tracked, 8);
  std::ifstream file(folder / "matched" / "summary.json");
  EXPECT_NE(nlohmann::json::parse(file).at("silhouettes").get<std::string>().find("matched to the first 8 frames"),
            std::string::npos);
  // Measured 27.9 mm on 2026-12-20 (with the plates exact and no box: 27.2 mm, the plates alone 27.0).
  const Evaluation evaluation = Evaluate(ReadGroundTruth(sequence), ReadTrack(folder / "matched"), {});
  std::printf("plates matched to the first frames: MPJPE %.1f mm\n", evaluation.mpjpe_mm);
  EXPECT_LT(evaluation.mpjpe_mm, 45.0);
  // The plates alone, for contrast: the scene's light differs from theirs everywhere, and every
  // frame is lost.
  EXPECT_EQ(track(0, "plates_alone").tracked, 0);
}

// Live groups are numbered by their capture time: a group the tracker was too slow to take
// leaves a gap, capture jitter does not, and numbers always increase.
TEST(TrackLiveTest, FramesAreNumberedByCaptureTime) {
  const double fps = 30, start = 12.5;
  std::vector<int> numbers;
  int frame = -1;
  for (double offset : {0.0, 0.034, 0.066, 0.166, 0.2, 0.2, 0.195, 1.0}) {
    frame = LiveFrameNumber(start + offset, start, fps, frame);
    numbers.push_back(frame);
  }
  EXPECT_EQ(numbers, (std::vector<int>{0, 1, 2, 5, 6, 7, 8, 30}));
}

}  // namespace
}  // namespace mocap
