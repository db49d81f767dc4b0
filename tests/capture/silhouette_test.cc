#include "capture/silhouette.h"

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/background_model.h"
#include "capture/camera_rig.h"
#include "capture/mask_noise.h"
#include "capture/sequence.h"
#include "capture/sequence_render.h"
#include "capture/sequence_silhouettes.h"
#include "capture/visual_hull.h"
#include "core/error.h"
#include "tests/capture/test_folder.h"
#include "tests/model/test_models.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

SilhouetteOptions NoCleanUp() {
  SilhouetteOptions options;
  options.open_radius_px = 0;
  options.close_radius_px = 0;
  options.max_hole_fraction = 0;
  return options;
}

// Hand-made pixels: a shadow (the background darkened, its colour kept) stays background; a
// different colour, a much brighter pixel and one darker than any shadow are the person.
TEST(ForegroundMaskTest, ShadowsStayBackgroundColourChangesDoNot) {
  const cv::Mat plate(10, 50, CV_8UC3, cv::Scalar(100, 120, 140));
  const BackgroundModel background = BackgroundFromPlate(plate, plate.size(), 3.0);
  cv::Mat frame = plate.clone();
  frame(cv::Rect(0, 0, 10, 10)).setTo(cv::Scalar(70, 84, 98));     // 70 % brightness: a shadow
  frame(cv::Rect(10, 0, 10, 10)).setTo(cv::Scalar(100, 140, 120));  // same brightness, other colour
  frame(cv::Rect(20, 0, 10, 10)).setTo(cv::Scalar(150, 180, 210));  // 150 % brightness
  frame(cv::Rect(30, 0, 10, 10)).setTo(cv::Scalar(30, 36, 42));     // 30 %: deeper than a shadow
  frame(cv::Rect(40, 0, 10, 10)).setTo(cv::Scalar(103, 118, 142));  // noise-sized change
  const cv::Mat mask = ForegroundMask(frame, background, NoCleanUp());
  const std::vector<int> expected = {0, 255, 255, 255, 0};
  for (int block = 0; block < 5; ++block) {
    EXPECT_EQ(cv::countNonZero(mask(cv::Rect(10 * block, 0, 10, 10)) != expected[block]), 0) << "block " << block;
  }
  // Only the region of interest is tested.
  const cv::Mat partial = ForegroundMask(frame, background, NoCleanUp(), cv::Rect(0, 0, 15, 10));
  EXPECT_EQ(cv::countNonZero(partial), 5 * 10);
}

TEST(TemporalBackgroundTest, TheMedianIgnoresSomethingThatMoves) {
  std::vector<cv::Mat> frames;
  for (int f = 0; f < 7; ++f) {
    cv::Mat frame(40, 80, CV_8UC3, cv::Scalar(50, 90, 130));
    cv::rectangle(frame, cv::Rect(10 * f, 10, 12, 20), cv::Scalar(250, 20, 20), cv::FILLED);
    frames.push_back(frame);
  }
  const BackgroundModel model = TemporalBackground(frames, 2.0, 12.0);
  cv::Mat difference;
  cv::absdiff(model.colour, cv::Scalar(50, 90, 130), difference);
  double largest = 0;
  cv::minMaxLoc(difference.reshape(1), nullptr, &largest);
  EXPECT_EQ(largest, 0);
  double min_sigma = 0, max_sigma = 0;
  cv::minMaxLoc(model.noise, &min_sigma, &max_sigma);
  EXPECT_EQ(min_sigma, 2.0);
  EXPECT_LE(max_sigma, 12.0);
}

TEST(CleanSilhouetteTest, SpecklesSmallHolesAndOutsidersGoTheLargeHoleStays) {
  cv::Mat raw(200, 200, CV_8U, cv::Scalar(0));
  cv::rectangle(raw, cv::Rect(50, 40, 60, 120), cv::Scalar(255), cv::FILLED);  // the person
  cv::rectangle(raw, cv::Rect(70, 60, 3, 3), cv::Scalar(0), cv::FILLED);     // a small hole
  cv::rectangle(raw, cv::Rect(60, 100, 30, 30), cv::Scalar(0), cv::FILLED);  // a real gap
  raw.at<uchar>(10, 10) = 255;                                               // a speckle
  cv::rectangle(raw, cv::Rect(160, 40, 30, 60), cv::Scalar(255), cv::FILLED);  // someone else
  cv::Mat region(raw.size(), CV_8U, cv::Scalar(0));
  region(cv::Rect(0, 0, 140, 200)).setTo(255);
  SilhouetteOptions options;
  options.max_hole_fraction = 20.0 / raw.total();
  const cv::Mat clean = CleanSilhouette(raw, region, options);
  EXPECT_EQ(clean.at<uchar>(61, 71), 255) << "small hole filled";
  EXPECT_EQ(clean.at<uchar>(115, 75), 0) << "the large gap stays";
  EXPECT_EQ(clean.at<uchar>(10, 10), 0) << "speckle removed";
  EXPECT_EQ(cv::countNonZero(clean(cv::Rect(150, 0, 50, 200))), 0) << "outside the person's region";
  EXPECT_GT(cv::countNonZero(clean(cv::Rect(50, 40, 60, 120))), 60 * 120 - 30 * 30 - 100);
}

TEST(DistanceTransformsTest, ExactNearTheSilhouetteALowerBoundFarAway) {
  cv::Mat mask(300, 300, CV_8U, cv::Scalar(0));
  cv::circle(mask, cv::Point(100, 100), 20, cv::Scalar(255), cv::FILLED);
  const SilhouetteDistances near = DistanceTransforms(mask, 24);
  const SilhouetteDistances exact = DistanceTransforms(mask, -1);
  // 10 px outside the disc, inside the exact box: the true distance.
  EXPECT_NEAR(near.outside_px.at<float>(100, 130), 10.0f, 0.6f);
  EXPECT_NEAR(near.inside_px.at<float>(100, 100), 20.0f, 0.8f);
  EXPECT_EQ(near.outside_px.at<float>(100, 100), 0.0f);
  // Far away: at least the margin, at most the truth, and growing away from the person.
  const float far = near.outside_px.at<float>(250, 250);
  EXPECT_GE(far, 24.0f);
  EXPECT_LE(far, exact.outside_px.at<float>(250, 250) + 1e-3f);
  EXPECT_GT(near.outside_px.at<float>(280, 280), far);
  // No silhouette: zeros.
  EXPECT_EQ(cv::countNonZero(DistanceTransforms(cv::Mat(20, 20, CV_8U, cv::Scalar(0))).outside_px), 0);
}

// Three cameras see a ball; one of them also sees a blob nobody else does.
TEST(VisualHullTest, WhatOnlyOneCameraSeesIsCutWhatAllSeeStays) {
  RingRigOptions ring;
  ring.num_cameras = 3;
  ring.radius_m = 3;
  ring.width_px = 160;
  ring.height_px = 240;
  ring.horizontal_fov_deg = 50;
  const Calibration rig = RingRig(ring);
  const Eigen::Vector3d ball_in_world(0.1, -0.1, 1.0);
  std::vector<cv::Mat> masks;
  for (const Camera& camera : rig.cameras) {
    cv::Mat mask(240, 160, CV_8U, cv::Scalar(0));
    const Eigen::Vector2d centre = ProjectWorldPoint(camera, ball_in_world);
    const double radius_px = camera.intrinsics.fx * 0.25 / (camera.cam_from_world * ball_in_world).z();
    cv::circle(mask, cv::Point(static_cast<int>(centre.x()), static_cast<int>(centre.y())),
               static_cast<int>(radius_px), cv::Scalar(255), cv::FILLED);
    masks.push_back(mask);
  }
  const cv::Mat ball0 = masks[0].clone();
  cv::rectangle(masks[0], cv::Rect(5, 5, 25, 40), cv::Scalar(255), cv::FILLED);
  VisualHullOptions options;
  options.voxel_m = 0.04;
  options.allowed_misses = 0;
  options.min_views = 3;
  const VisualHullFilter hull(rig.cameras, RigFocus(rig), Eigen::Vector3d::UnitZ(), options);
  int occupied = 0;
  const std::vector<cv::Mat> cut = hull.Apply(masks, &occupied);
  EXPECT_GT(occupied, 100);
  EXPECT_EQ(cv::countNonZero(cut[0](cv::Rect(5, 5, 25, 40))), 0) << "the blob only camera 0 saw is cut";
  EXPECT_GT(MaskIoU(cut[0], ball0), 0.97);
  EXPECT_GT(MaskIoU(cut[1], masks[1]), 0.97);
  // A camera without a frame neither carves nor votes: the others alone still keep the ball.
  options.min_views = 2;
  const VisualHullFilter lenient(rig.cameras, RigFocus(rig), Eigen::Vector3d::UnitZ(), options);
  const std::vector<cv::Mat> without_one = lenient.Apply({cv::Mat(), masks[1], masks[2]});
  EXPECT_TRUE(without_one[0].empty());
  EXPECT_GT(MaskIoU(without_one[1], masks[1]), 0.97);
}

Calibration TestRing() {
  RingRigOptions ring;
  ring.num_cameras = 4;
  ring.radius_m = 3.5;
  ring.width_px = 540;
  ring.height_px = 960;
  ring.horizontal_fov_deg = 40;
  return RingRig(ring);
}

class SequenceSilhouetteTest : public testing::TestFolderTest {
 protected:
  // A rendered walk across the ring: MJPG video, sensor noise, contact shadows, exact masks.
  fs::path Render(double sensor_noise) const {
    const BodyModel& model = testing::SmallBody();
    std::vector<Pose> poses;
    for (int f = 0; f < 8; ++f) {
      Pose pose = Pose::Rest(model);
      pose.root_rotation_rad = Eigen::Vector3d(M_PI / 2, 0, 0.1 * f);
      pose.root_translation_m = Eigen::Vector3d(-0.7 + 0.2 * f, 0.1 * f - 0.35, 0.95);
      poses.push_back(pose);
    }
    SequenceRenderOptions options;
    options.sensor_noise = sensor_noise;
    options.threads = 2;
    const fs::path out = folder_ / "walk";
    RenderSequence(model, BodyShape::Mean(model), poses, TestRing(), options, out, true);
    return out;
  }
};

// The issue's targets are measured on the standard renders by scripts/silhouette_benchmark.sh;
// these bounds sit just under what this small body gives, to catch a regression.
TEST_F(SequenceSilhouetteTest, RenderedSilhouettesAreRecoveredAndBeatMog2) {
  const fs::path sequence = Render(2.0);
  SequenceSilhouetteOptions options;
  options.threads = 2;
  const SequenceSilhouetteStats ours = ExtractSequenceSilhouettes(sequence, options, folder_ / "ours", sequence / "masks");
  EXPECT_EQ(ours.frames, 8);
  ASSERT_EQ(ours.cameras.size(), 4u);
  for (const CameraSilhouetteStats& camera : ours.cameras) {
    EXPECT_EQ(camera.frames, 8);
    EXPECT_EQ(camera.iou_frames, 8);
    EXPECT_EQ(camera.background, "plate+temporal");
  }
  EXPECT_GT(ours.mean_iou, 0.92);
  EXPECT_TRUE(fs::exists(MaskFile(folder_ / "ours", "cam_03", 7)));

  options.method = SilhouetteMethod::kMog2;
  const SequenceSilhouetteStats mog2 = ExtractSequenceSilhouettes(sequence, options, folder_ / "mog2", sequence / "masks");
  std::printf("IoU ours %.4f mog2 %.4f\n", ours.mean_iou, mog2.mean_iou);
  EXPECT_GT(mog2.mean_iou, 0.85);
  EXPECT_GT(ours.mean_iou, mog2.mean_iou);
}

TEST_F(SequenceSilhouetteTest, StrongerSensorNoiseStillGivesTheSilhouettes) {
  const fs::path sequence = Render(6.0);
  SequenceSilhouetteOptions options;
  options.threads = 2;
  options.use_plates = false;  // the temporal model alone
  const SequenceSilhouetteStats stats = ExtractSequenceSilhouettes(sequence, options, folder_ / "masks2", sequence / "masks");
  EXPECT_EQ(stats.cameras[0].background, "temporal");
  std::printf("IoU temporal only, noise 6: %.4f\n", stats.mean_iou);
  EXPECT_GT(stats.mean_iou, 0.87);
}

TEST_F(SequenceSilhouetteTest, BadSequencesAndConfigsAreNamed) {
  SequenceSilhouetteOptions options;
  try {
    ExtractSequenceSilhouettes(folder_, options, folder_ / "out", {});
    ADD_FAILURE() << "no error for a folder without calibration";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("calibration.toml"));
  }
  const fs::path config = Write("silhouettes.json", R"({"chroma_sigma": 3})");
  try {
    ReadSilhouetteOptions(config);
    ADD_FAILURE() << "no error for an unknown key";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("chroma_sigma"));
  }
  EXPECT_THROW(ParseSilhouetteMethod("knn", "--method"), InputError);
}

}  // namespace
}  // namespace mocap
