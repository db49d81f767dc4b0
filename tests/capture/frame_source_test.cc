#include "capture/frame_source.h"

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/multi_camera_reader.h"
#include "capture/sequence.h"
#include "core/error.h"
#include "core/file_util.h"
#include "tests/capture/test_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// A frame whose content says its index: a bright square whose position moves with it.
cv::Mat NumberedFrame(int index, cv::Size size = cv::Size(96, 64)) {
  cv::Mat image(size, CV_8UC3, cv::Scalar(40, 60, 80));
  cv::rectangle(image, cv::Rect(4 + 6 * index, 20, 10, 10), cv::Scalar(255, 255, 255), cv::FILLED);
  return image;
}

// Which index a NumberedFrame shows (the column of its square).
int IndexShown(const cv::Mat& image) {
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  const cv::Rect box = cv::boundingRect(grey > 160);
  return static_cast<int>(std::lround((box.x - 4) / 6.0));
}

std::string ErrorOf(const std::function<void()>& call) {
  try {
    call();
  } catch (const InputError& error) {
    return error.what();
  }
  return "no InputError";
}

class FrameSourceTest : public testing::TestFolderTest {
 protected:
  fs::path WriteVideo(const std::string& name, int frames, double fps) const {
    const fs::path path = folder_ / "videos" / (name + ".avi");
    fs::create_directories(path.parent_path());
    cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                           cv::Size(96, 64));
    EXPECT_TRUE(writer.isOpened());
    for (int f = 0; f < frames; ++f) writer.write(NumberedFrame(f));
    return path;
  }
};

TEST_F(FrameSourceTest, VideoFramesComeInOrderWithTheirTimes) {
  const fs::path path = WriteVideo("cam01", 10, 25);
  std::unique_ptr<FrameSource> source = OpenVideoFile(path);
  EXPECT_EQ(source->Name(), "cam01");
  EXPECT_EQ(source->FrameCount(), 10);
  EXPECT_DOUBLE_EQ(source->Fps(), 25);
  EXPECT_EQ(source->FrameSize(), cv::Size(96, 64));
  EXPECT_FALSE(source->IsLive());
  for (int f = 0; f < 10; ++f) {
    const Frame frame = source->Read();
    ASSERT_EQ(frame.status, FrameStatus::kOk) << frame.reason;
    EXPECT_EQ(frame.index, f);
    EXPECT_NEAR(frame.timestamp_s, f / 25.0, 1e-9);
    EXPECT_EQ(IndexShown(frame.image), f);
  }
  EXPECT_EQ(source->Read().status, FrameStatus::kEnd);
  EXPECT_EQ(source->Read().status, FrameStatus::kEnd);
}

TEST_F(FrameSourceTest, ACorruptFrameInAVideoIsReportedAndReadingGoesOn) {
  const fs::path path = WriteVideo("cam01", 12, 25);
  // Wipe frame 5's JPEG (from its start-of-image marker to the next frame's).
  std::string bytes = ReadFileToString(path);
  std::vector<size_t> starts;
  for (size_t i = 0; i + 2 < bytes.size(); ++i) {
    if (static_cast<uchar>(bytes[i]) == 0xFF && static_cast<uchar>(bytes[i + 1]) == 0xD8 &&
        static_cast<uchar>(bytes[i + 2]) == 0xFF) {
      starts.push_back(i);
    }
  }
  ASSERT_EQ(starts.size(), 12u);
  std::fill(bytes.begin() + starts[5], bytes.begin() + starts[6] - 8, '\0');
  std::ofstream(path, std::ios::binary) << bytes;

  std::unique_ptr<FrameSource> source = OpenVideoFile(path);
  std::vector<int> ok;
  int corrupt = -1;
  for (Frame frame = source->Read(); frame.status != FrameStatus::kEnd; frame = source->Read()) {
    if (frame.status == FrameStatus::kOk) {
      EXPECT_EQ(IndexShown(frame.image), frame.index);
      ok.push_back(frame.index);
    } else {
      corrupt = frame.index;
      EXPECT_THAT(frame.reason, HasSubstr("frame 5 could not be decoded"));
    }
  }
  EXPECT_EQ(corrupt, 5);
  EXPECT_EQ(ok, (std::vector<int>{0, 1, 2, 3, 4, 6, 7, 8, 9, 10, 11}));
}

TEST_F(FrameSourceTest, ImageFolderGapsAndUnreadableImagesAreReportedAndReadingGoesOn) {
  const fs::path folder = folder_ / "images" / "cam02";
  fs::create_directories(folder);
  for (int f : {0, 1, 3, 5}) cv::imwrite((folder / FrameFileName(f, "png")).string(), NumberedFrame(f));
  Write("images/cam02/" + FrameFileName(4, "png"), "not a png");
  Write("images/cam02/notes.txt", "ignored");
  std::unique_ptr<FrameSource> source = OpenImageFolder(folder, 30);
  EXPECT_EQ(source->Name(), "cam02");
  EXPECT_EQ(source->FrameCount(), 6);
  const std::vector<FrameStatus> expected = {FrameStatus::kOk,      FrameStatus::kOk,      FrameStatus::kCorrupt,
                                             FrameStatus::kOk,      FrameStatus::kCorrupt, FrameStatus::kOk};
  for (int f = 0; f < 6; ++f) {
    const Frame frame = source->Read();
    EXPECT_EQ(frame.index, f);
    EXPECT_EQ(frame.status, expected[f]) << frame.reason;
    if (f == 2) {
      EXPECT_THAT(frame.reason, HasSubstr("frame 2 is missing"));
    }
    if (f == 4) {
      EXPECT_THAT(frame.reason, HasSubstr("000004.png: unreadable image"));
    }
    if (frame.status == FrameStatus::kOk) {
      EXPECT_EQ(IndexShown(frame.image), f);
    }
  }
  EXPECT_EQ(source->Read().status, FrameStatus::kEnd);
}

TEST_F(FrameSourceTest, MissingFilesFoldersAndDevicesAreNamed) {
  EXPECT_THAT(ErrorOf([&] { OpenVideoFile(folder_ / "none.mp4"); }), HasSubstr("none.mp4: no such video file"));
  Write("videos/broken.mp4", "not a video at all");
  EXPECT_THAT(ErrorOf([&] { OpenVideoFile(folder_ / "videos" / "broken.mp4"); }), HasSubstr("broken.mp4: cannot open"));
  fs::create_directories(folder_ / "images" / "empty");
  EXPECT_THAT(ErrorOf([&] { OpenImageFolder(folder_ / "images" / "empty", 30); }), HasSubstr("no frame images"));
  EXPECT_THAT(ErrorOf([&] { OpenV4L2Device("/dev/no_such_camera", V4L2Options{}); }),
              HasSubstr("/dev/no_such_camera: no such video device"));
  EXPECT_THAT(ErrorOf([&] { OpenSequenceSources(folder_, {"cam09"}, 30); }), HasSubstr("camera cam09 has no video"));
}

TEST_F(FrameSourceTest, SequenceCamerasAreFoundFromVideosAndImageFolders) {
  WriteVideo("cam01", 3, 30);
  fs::create_directories(folder_ / "images" / "cam02");
  cv::imwrite((folder_ / "images" / "cam02" / FrameFileName(0, "png")).string(), NumberedFrame(0));
  const std::vector<std::unique_ptr<FrameSource>> sources = OpenSequenceSources(folder_, {"cam02", "cam01"}, 30);
  EXPECT_EQ(sources[0]->FrameCount(), 1);
  EXPECT_EQ(sources[1]->FrameCount(), 3);
}

// The live path needs a camera: it runs where one exists and says it was skipped otherwise.
TEST(V4L2Test, ALiveCameraDeliversTimestampedFrames) {
  if (!fs::exists("/dev/video0")) GTEST_SKIP() << "no /dev/video0 on this machine: the live path was not exercised";
  V4L2Options options;
  options.width = 640;
  options.height = 480;
  std::unique_ptr<FrameSource> source = OpenV4L2Device("/dev/video0", options);
  EXPECT_TRUE(source->IsLive());
  double previous_s = -1;
  for (int f = 0; f < 5; ++f) {
    const Frame frame = source->Read();
    ASSERT_EQ(frame.status, FrameStatus::kOk) << frame.reason;
    EXPECT_EQ(frame.index, f);
    EXPECT_GT(frame.timestamp_s, previous_s);
    previous_s = frame.timestamp_s;
  }
}

// ---- Grouping, with made-up capture times (a fake clock) ----

Frame LiveFrame(int index, double timestamp_s) {
  Frame frame;
  frame.status = FrameStatus::kOk;
  frame.index = index;
  frame.timestamp_s = timestamp_s;
  return frame;
}

TEST(FrameGrouperTest, LiveFramesGroupByCaptureTimeAndASlowerCameraIsMissingNotFilled) {
  // A and B at 60 fps, B 2 ms late with ±1 ms jitter; C at 30 fps. Tolerance: a third of a frame.
  FrameGrouper grouper({"A", "B", "C"}, /*by_timestamp=*/true, /*tolerance_s=*/1.0 / 180, 60);
  const double jitter_s[] = {0.0005, -0.0008, 0.001, -0.0003};
  for (int f = 0; f < 12; ++f) {
    grouper.Push(0, LiveFrame(f, 1.0 + f / 60.0));
    grouper.Push(1, LiveFrame(f, 1.0 + f / 60.0 + 0.002 + jitter_s[f % 4]));
    if (f % 2 == 0) grouper.Push(2, LiveFrame(f / 2, 1.0 + f / 60.0 + 0.001));
  }
  int groups = 0, with_c = 0;
  while (std::optional<FrameGroup> group = grouper.Pop()) {
    ASSERT_EQ(group->frames.size(), 3u);
    EXPECT_EQ(group->frames[0].status, FrameStatus::kOk);
    EXPECT_EQ(group->frames[1].status, FrameStatus::kOk);
    EXPECT_EQ(group->frames[0].index, groups);
    EXPECT_EQ(group->frames[1].index, groups) << "B's frames meet A's despite the offset";
    if (group->frames[2].status == FrameStatus::kOk) {
      ++with_c;
      EXPECT_EQ(group->frames[2].index * 2, groups);
      EXPECT_LE(std::abs(group->frames[2].timestamp_s - group->frames[0].timestamp_s), 1.0 / 180);
    } else {
      EXPECT_THAT(group->frames[2].reason, HasSubstr("no frame within the tolerance"));
    }
    ++groups;
  }
  // The last group waits for C's next frame, which has not come.
  EXPECT_EQ(groups, 11);
  EXPECT_EQ(with_c, 6);
  EXPECT_EQ(grouper.Stats()[2].groups_missing, 5);
  EXPECT_EQ(grouper.Stats()[0].frames_dropped + grouper.Stats()[1].frames_dropped, 0);
  EXPECT_EQ(grouper.Waiting(), (std::vector<int>{2}));
}

TEST(FrameGrouperTest, FilesGroupByIndexAndAShorterFileEndsItsCamera) {
  FrameGrouper grouper({"A", "B"}, /*by_timestamp=*/false, 0, 30);
  for (int f = 0; f < 5; ++f) grouper.Push(0, LiveFrame(f, f / 30.0));
  for (int f = 0; f < 3; ++f) {
    Frame frame = LiveFrame(f, f / 30.0);
    if (f == 1) {
      frame.status = FrameStatus::kCorrupt;
      frame.reason = "frame 1 could not be decoded";
    }
    grouper.Push(1, frame);
  }
  Frame end;
  end.status = FrameStatus::kEnd;
  end.reason = "end of B";
  grouper.Push(1, end);
  grouper.Push(0, end);
  std::vector<FrameStatus> b_status;
  int groups = 0;
  while (std::optional<FrameGroup> group = grouper.Pop()) {
    EXPECT_EQ(group->index, groups++);
    EXPECT_EQ(group->frames[0].status, FrameStatus::kOk);
    b_status.push_back(group->frames[1].status);
  }
  EXPECT_EQ(groups, 5);
  EXPECT_EQ(b_status, (std::vector<FrameStatus>{FrameStatus::kOk, FrameStatus::kCorrupt, FrameStatus::kOk,
                                                FrameStatus::kEnd, FrameStatus::kEnd}));
  EXPECT_EQ(grouper.Stats()[1].groups_missing, 3);
  EXPECT_EQ(grouper.Stats()[1].frames_corrupt, 1);
  EXPECT_EQ(grouper.Stats()[1].end_reason, "end of B");
  EXPECT_TRUE(grouper.Finished());
}

TEST_F(FrameSourceTest, TheReaderGroupsFilesOfDifferentLengthsOnItsThreads) {
  WriteVideo("cam01", 9, 30);
  const fs::path folder = folder_ / "images" / "cam02";
  fs::create_directories(folder);
  for (int f = 0; f < 6; ++f) cv::imwrite((folder / FrameFileName(f, "png")).string(), NumberedFrame(f));
  MultiCameraReaderOptions options;
  options.queue_frames = 2;
  MultiCameraReader reader(OpenSequenceSources(folder_, {"cam01", "cam02"}, 30), options);
  EXPECT_EQ(reader.FrameCount(), 9);
  EXPECT_FALSE(reader.IsLive());
  int groups = 0;
  while (std::optional<FrameGroup> group = reader.Next()) {
    EXPECT_EQ(group->index, groups);
    EXPECT_EQ(IndexShown(group->frames[0].image), groups);
    if (groups < 6) {
      ASSERT_EQ(group->frames[1].status, FrameStatus::kOk);
      EXPECT_EQ(IndexShown(group->frames[1].image), groups);
    } else {
      EXPECT_EQ(group->frames[1].status, FrameStatus::kEnd);
    }
    ++groups;
  }
  EXPECT_EQ(groups, 9);
  const std::vector<CameraReadStats> stats = reader.Stats();
  EXPECT_EQ(stats[0].frames_read, 9);
  EXPECT_EQ(stats[1].frames_read, 6);
  EXPECT_EQ(stats[1].groups_missing, 3);
}

}  // namespace
}  // namespace mocap
