#include "capture/calibration_check.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "tests/capture/test_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

const char kLabTomlPath[] = MOCAP_SOURCE_DIR "/data/pose2sim/calibration/Calib_qualisys.toml";

class CalibrationCheckTest : public testing::TestFolderTest {
 protected:
  // An empty file folder_/relative (matching looks at names only).
  void Touch(const std::string& relative) const { Write(relative, ""); }
};

// The Pose2Sim recording: cam01/cam02 decode 1080x1920, cam03/cam04 1088x1920; the calibration
// says 1088x1920 for all.
TEST_F(CalibrationCheckTest, SlightlySmallerVideosAreTheCalibratedImageResampled) {
  const Calibration calibration = ReadCalibrationToml(kLabTomlPath);
  const std::map<std::string, ImageSize> actual = {{"cam_01", {1080, 1920}},
                                                   {"cam_02", {1080, 1920}},
                                                   {"cam_03", {1088, 1920}},
                                                   {"cam_04", {1088, 1920}}};
  const std::vector<ImageSizeMismatch> mismatches = CheckImageSizes(calibration, actual);
  ASSERT_EQ(mismatches.size(), 2u);
  for (const ImageSizeMismatch& mismatch : mismatches) {
    EXPECT_EQ(mismatch.decision, ImageSizeDecision::kResampled) << mismatch.explanation;
    EXPECT_EQ(mismatch.calibrated, (ImageSize{1088, 1920}));
    EXPECT_EQ(mismatch.actual, (ImageSize{1080, 1920}));
  }
  EXPECT_EQ(mismatches[0].camera, "cam_01");
  EXPECT_EQ(mismatches[1].camera, "cam_02");

  // The adjusted camera sees a world point at the resampled position of the calibrated pixel:
  // x' = (x + 0.5) * 1080 / 1088 - 0.5, y unchanged.
  const Calibration adjusted = ApplyImageSizeDecisions(calibration, mismatches);
  for (const std::string name : {"cam_01", "cam_02"}) {
    const Camera& before = *calibration.Find(name);
    const Camera& after = *adjusted.Find(name);
    EXPECT_EQ(after.intrinsics.width_px, 1080);
    EXPECT_EQ(after.intrinsics.height_px, 1920);
    for (const Eigen::Vector3d& point_in_world :
         {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.5, -0.25, 0), Eigen::Vector3d(0, 0, 1.2)}) {
      const Eigen::Vector2d calibrated_px = ProjectWorldPoint(before, point_in_world);
      const Eigen::Vector2d expected_px((calibrated_px.x() + 0.5) * 1080.0 / 1088.0 - 0.5, calibrated_px.y());
      EXPECT_LT((ProjectWorldPoint(after, point_in_world) - expected_px).norm(), 1e-9);
    }
  }
  EXPECT_EQ(adjusted.Find("cam_03")->intrinsics.width_px, 1088);
}

// The evidence for that decision, on the shipped data: the calibration session's 1088-wide
// still of cam01 matches the 1080-wide video's median frame better scaled than cut.
TEST_F(CalibrationCheckTest, Pose2SimStillMatchesTheVideoScaledNotCut) {
  const fs::path sequence = fs::path(MOCAP_SOURCE_DIR) / "data" / "pose2sim" / "balancing";
  cv::VideoCapture video((sequence / "videos" / "cam01.mp4").string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(video.isOpened());
  std::vector<cv::Mat> frames;
  cv::Mat frame;
  for (int f = 0; video.read(frame); ++f) {
    if (f % 12 == 0) {
      cv::Mat grey;
      cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
      frames.push_back(grey);
    }
  }
  ASSERT_GE(frames.size(), 5u);
  cv::Mat median(frames[0].size(), CV_8U);
  std::vector<uchar> values(frames.size());
  for (int y = 0; y < median.rows; ++y) {
    for (int x = 0; x < median.cols; ++x) {
      for (size_t i = 0; i < frames.size(); ++i) values[i] = frames[i].at<uchar>(y, x);
      std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
      median.at<uchar>(y, x) = values[values.size() / 2];
    }
  }
  const cv::Mat still = cv::imread((sequence / "background" / "cam01.jpg").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(still.cols, 1088);
  ASSERT_EQ(median.cols, 1080);
  // Normalised correlation of horizontal gradients over the upper part (the static room).
  const auto gradient = [](const cv::Mat& image) {
    cv::Mat smooth, dx;
    cv::GaussianBlur(image, smooth, cv::Size(0, 0), 1.5);
    cv::Sobel(smooth, dx, CV_32F, 1, 0);
    return cv::Mat(dx(cv::Rect(0, 0, dx.cols, 700)));
  };
  const cv::Mat reference = gradient(median);
  const auto correlation = [&](const cv::Mat& candidate) {
    const cv::Mat g = gradient(candidate);
    return g.dot(reference) / std::sqrt(g.dot(g) * reference.dot(reference));
  };
  cv::Mat scaled;
  cv::resize(still, scaled, median.size(), 0, 0, cv::INTER_AREA);
  const double scaled_score = correlation(scaled);
  double best_cut = 0;
  for (int left = 0; left <= 8; ++left) best_cut = std::max(best_cut, correlation(still(cv::Rect(left, 0, 1080, 1920))));
  EXPECT_GT(scaled_score, best_cut + 0.03) << "scaled " << scaled_score << ", best cut " << best_cut;
}

TEST_F(CalibrationCheckTest, ScaledVideosAreResampledOtherDisagreementsReported) {
  const Calibration calibration = ReadCalibrationToml(kLabTomlPath);
  // Half size (uniformly resampled), portrait turned landscape, and a slightly taller one.
  const std::vector<ImageSizeMismatch> mismatches = CheckImageSizes(
      calibration, {{"cam_01", {544, 960}}, {"cam_02", {1920, 1088}}, {"cam_03", {1088, 1936 - 8}}});
  ASSERT_EQ(mismatches.size(), 3u);
  EXPECT_EQ(mismatches[0].decision, ImageSizeDecision::kResampled);
  EXPECT_EQ(mismatches[1].decision, ImageSizeDecision::kUnresolved);
  EXPECT_THAT(mismatches[1].explanation, HasSubstr("calibrated 1088x1920, video 1920x1088"));
  EXPECT_EQ(mismatches[2].decision, ImageSizeDecision::kResampled);
  const Calibration adjusted = ApplyImageSizeDecisions(calibration, mismatches);
  EXPECT_EQ(adjusted.Find("cam_01")->intrinsics.width_px, 544);  // half size: uniformly resampled
  EXPECT_EQ(adjusted.Find("cam_03")->intrinsics.height_px, 1928);
  EXPECT_THROW(CheckImageSizes(calibration, {{"cam01", {1080, 1920}}}), std::invalid_argument);
}

TEST_F(CalibrationCheckTest, MatchesPose2SimNamesAndReportsTheLeftovers) {
  Calibration calibration = ReadCalibrationToml(kLabTomlPath);  // cam_01 .. cam_04
  calibration.cameras[3].name = "cam_05";
  Touch("videos/cam01.mp4");
  Touch("videos/cam02.mp4");
  Touch("videos/cam03.avi");
  Touch("videos/witness.mp4");
  Touch("videos/notes.txt");
  const CameraSourceMatch match = MatchCamerasToVideos(calibration, folder_);
  ASSERT_EQ(match.matched.size(), 3u);
  EXPECT_EQ(match.matched[0].camera, "cam_01");
  EXPECT_EQ(match.matched[0].source, "cam01");
  EXPECT_EQ(match.matched[2].path, folder_ / "videos" / "cam03.avi");
  // One camera and one video left: they are not paired, since other names did match.
  EXPECT_THAT(match.cameras_without_source, ElementsAre("cam_05"));
  EXPECT_THAT(match.sources_without_camera, ElementsAre("witness"));
  EXPECT_TRUE(match.warnings.empty());
}

TEST_F(CalibrationCheckTest, PairsBySortedOrderOnlyWhenNoNameMatches) {
  Calibration calibration = ReadCalibrationToml(kLabTomlPath);
  calibration.cameras.resize(2);
  calibration.cameras[0].name = "right";
  calibration.cameras[1].name = "left";
  Touch("videos/a.mp4");
  fs::create_directories(folder_ / "images" / "b");
  CameraSourceMatch match = MatchCamerasToVideos(calibration, folder_);
  ASSERT_EQ(match.matched.size(), 2u);
  EXPECT_EQ(match.matched[0].camera, "right");
  EXPECT_EQ(match.matched[0].source, "b");  // sorted: left -> a, right -> b
  EXPECT_EQ(match.matched[0].path, folder_ / "images" / "b");
  EXPECT_EQ(match.matched[1].source, "a");
  EXPECT_EQ(match.warnings.size(), 2u);
  // Counts differ: nothing is paired, all are reported.
  Touch("videos/c.mp4");
  match = MatchCamerasToVideos(calibration, folder_);
  EXPECT_TRUE(match.matched.empty());
  EXPECT_THAT(match.cameras_without_source, ElementsAre("right", "left"));
  EXPECT_THAT(match.sources_without_camera, ElementsAre("a", "b", "c"));
}

TEST_F(CalibrationCheckTest, ReadsTheFrameSizeOfVideosAndImageFolders) {
  const fs::path video = folder_ / "small.avi";
  {
    cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10,
                           cv::Size(72, 40));
    ASSERT_TRUE(writer.isOpened());
    for (int i = 0; i < 2; ++i) writer << cv::Mat(40, 72, CV_8UC3, cv::Scalar(10 * i, 0, 0));
  }
  EXPECT_EQ(SourceImageSize(video), (ImageSize{72, 40}));
  fs::create_directories(folder_ / "images" / "cam");
  cv::imwrite((folder_ / "images" / "cam" / "000000.png").string(), cv::Mat(24, 30, CV_8UC1));
  EXPECT_EQ(SourceImageSize(folder_ / "images" / "cam"), (ImageSize{30, 24}));
  std::ofstream(folder_ / "broken.mp4") << "not a video";
  EXPECT_THROW(SourceImageSize(folder_ / "broken.mp4"), InputError);
}

}  // namespace
}  // namespace mocap
