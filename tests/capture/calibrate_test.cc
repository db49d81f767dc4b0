// Board detection and intrinsic calibration on the real Pose2Sim checkerboard images (four
// cameras, seven images each, 4 x 7 inner corners, 60 mm squares), compared with the lab's own
// Qualisys calibration shipped beside them.
#include "capture/calibrate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "capture/board_render.h"

#include "core/calibration.h"
#include "core/error.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

const fs::path kCalibrationDir = fs::path(MOCAP_SOURCE_DIR) / "data" / "pose2sim" / "calibration";

BoardSpec Pose2SimBoard() { return ParseBoardSpec("checkerboard:4x7:0.060"); }

// Detections of each camera, computed once for all tests (detection is the slow part).
const CameraBoardViews& Views(const std::string& camera) {
  static std::map<std::string, CameraBoardViews> cache;
  auto found = cache.find(camera);
  if (found == cache.end()) {
    found = cache.emplace(camera, DetectBoardInFrames(kCalibrationDir / "intrinsics" / camera, camera, Pose2SimBoard())).first;
  }
  return found->second;
}

TEST(BoardSpec, ParsesTextAndRejectsBadText) {
  const BoardSpec board = ParseBoardSpec("checkerboard:4x7:0.060");
  EXPECT_EQ(board.inner_corners_y, 4);
  EXPECT_EQ(board.inner_corners_x, 7);
  EXPECT_DOUBLE_EQ(board.square_size_m, 0.060);
  EXPECT_TRUE(board.IsOriented());
  ASSERT_EQ(board.CornersInBoard().size(), 28u);
  EXPECT_DOUBLE_EQ(board.CornersInBoard()[27].x(), 6 * 0.060);
  EXPECT_DOUBLE_EQ(board.CornersInBoard()[27].y(), 3 * 0.060);
  EXPECT_THROW(ParseBoardSpec("checkerboard:4x7"), InputError);
  EXPECT_THROW(ParseBoardSpec("checkerboard:1x7:0.06"), InputError);
  EXPECT_THROW(ParseBoardSpec("checkerboard:4x7:-1"), InputError);
  EXPECT_THROW(ParseBoardSpec("charuco:5x7"), InputError);
  EXPECT_THROW(ParseBoardSpec("circles:4x7:0.06"), InputError);
}

TEST(BoardDetection, FindsTheBoardInTheRealImages) {
  int detected = 0;
  for (const std::string camera : {"cam01", "cam02", "cam03", "cam04"}) {
    const CameraBoardViews& views = Views(camera);
    EXPECT_EQ(views.frame_names.size(), 7u) << camera;
    EXPECT_EQ(views.width_px, 1088);
    EXPECT_EQ(views.height_px, 1920);
    std::printf("%s: board found in %d of %zu images; missed:", camera.c_str(), views.NumDetected(),
                views.frame_names.size());
    for (const std::string& name : views.MissedFrames()) std::printf(" %s", name.c_str());
    std::printf("\n");
    detected += views.NumDetected();
    for (const auto& detection : views.detections) {
      if (detection) {
        EXPECT_EQ(detection->corners_px.size(), 28u);
      }
    }
  }
  EXPECT_GE(detected, 24);
}

TEST(BoardDetection, NumbersCornersTheSameWayUnderAHalfTurn) {
  // The image rotated by 180 degrees shows the same board; corner 0 must stay the same physical
  // corner, i.e. land where corner 0 of the upright image lands after the rotation.
  const fs::path file = kCalibrationDir / "intrinsics" / "cam03" / "cam03_02_int.jpg";
  const cv::Mat image = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(image.empty());
  cv::Mat rotated;
  cv::rotate(image, rotated, cv::ROTATE_180);
  const auto upright = DetectBoard(image, Pose2SimBoard());
  const auto turned = DetectBoard(rotated, Pose2SimBoard());
  ASSERT_TRUE(upright && turned);
  for (int k : {0, 6, 27}) {
    const Eigen::Vector2d expected(image.cols - 1 - upright->corners_px[k].x(), image.rows - 1 - upright->corners_px[k].y());
    EXPECT_LT((turned->corners_px[k] - expected).norm(), 0.5) << "corner " << k;
  }
}

TEST(Intrinsics, AgreeWithTheLabCalibration) {
  const Calibration lab = ReadCalibrationToml(kCalibrationDir / "Calib_qualisys.toml");
  for (int c = 0; c < 4; ++c) {
    const std::string camera = "cam0" + std::to_string(c + 1);
    const IntrinsicsResult result = CalibrateIntrinsics(Pose2SimBoard(), Views(camera));
    const CameraIntrinsics& ours = result.intrinsics;
    const CameraIntrinsics& theirs = lab.cameras[c].intrinsics;
    std::printf(
        "%s: %zu views, coverage %.2f, RMS %.3f px | fx %.1f (lab %.1f, %+.2f %%) fy %.1f (lab %.1f, %+.2f %%) | "
        "cx %.1f +- %.1f (lab %.1f) cy %.1f +- %.1f (lab %.1f) | k1 %.4f k2 %.4f p1 %.5f p2 %.5f (lab %.6f %.6f %.6f "
        "%.6f)\n",
        camera.c_str(), result.used_frames.size(), result.coverage, result.rms_px, ours.fx, theirs.fx,
        100 * (ours.fx / theirs.fx - 1), ours.fy, theirs.fy, 100 * (ours.fy / theirs.fy - 1), ours.cx, result.stddev_px[2],
        theirs.cx, ours.cy, result.stddev_px[3], theirs.cy, ours.k1, ours.k2, ours.p1, ours.p2, theirs.k1, theirs.k2, theirs.p1, theirs.p2);
    EXPECT_LT(std::abs(ours.fx / theirs.fx - 1), 0.01) << camera;
    EXPECT_LT(std::abs(ours.fy / theirs.fy - 1), 0.01) << camera;
    // Measured 0.20 to 0.25 px; the margin allows other OpenCV builds.
    EXPECT_LT(result.rms_px, 0.35) << camera;
    // What the differences mean for reprojection: where the two models put the same ray, over a
    // grid of the image (the lab's distortion is read from its TOML, see the note in the report).
    double sum_px = 0.0, max_px = 0.0;
    double sum_distortion_px = 0.0, max_distortion_px = 0.0;
    int count = 0;
    for (double u = 0; u <= ours.width_px - 1; u += ours.width_px / 8.0) {
      for (double v = 0; v <= ours.height_px - 1; v += ours.height_px / 8.0) {
        const Eigen::Vector3d ray = BackProjectRay(ours, Eigen::Vector2d(u, v));
        const double difference_px = (ProjectToImage(theirs, ray) - Eigen::Vector2d(u, v)).norm();
        // Distortion alone: the lab's focal length and principal point with our coefficients.
        CameraIntrinsics lab_with_our_distortion = theirs;
        lab_with_our_distortion.k1 = ours.k1;
        lab_with_our_distortion.k2 = ours.k2;
        lab_with_our_distortion.p1 = ours.p1;
        lab_with_our_distortion.p2 = ours.p2;
        lab_with_our_distortion.k3 = ours.k3;
        const Eigen::Vector3d lab_ray = BackProjectRay(theirs, Eigen::Vector2d(u, v));
        const double distortion_px = (ProjectToImage(lab_with_our_distortion, lab_ray) - Eigen::Vector2d(u, v)).norm();
        sum_distortion_px += distortion_px;
        max_distortion_px = std::max(max_distortion_px, distortion_px);
        sum_px += difference_px;
        max_px = std::max(max_px, difference_px);
        ++count;
      }
    }
    std::printf("  %s: same ray, ours vs lab: mean %.1f px, max %.1f px; distortion alone: mean %.1f px, max %.1f px\n",
                camera.c_str(), sum_px / count, max_px, sum_distortion_px / count, max_distortion_px);
  }
}

TEST(BoardDetection, ReadsEveryNthFrameOfAVideoAndNamesTheMisses) {
  // Six rendered frames, the board tilted differently in each and out of view in the fourth.
  CameraIntrinsics intrinsics;
  intrinsics.fx = intrinsics.fy = 600;
  intrinsics.cx = 319.5;
  intrinsics.cy = 239.5;
  intrinsics.width_px = 640;
  intrinsics.height_px = 480;
  const testing::ScratchFolder folder;
  const fs::path video = folder / "board.avi";
  cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(640, 480), false);
  ASSERT_TRUE(writer.isOpened());
  std::vector<Eigen::Vector2d> first_corner_px;
  for (int frame = 0; frame < 6; ++frame) {
    const Eigen::Vector3d offset(frame == 3 ? 2.0 : -0.2 + 0.02 * frame, -0.1, 1.0);
    const RigidTransformd cam_from_board(
        Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * frame - 0.25, Eigen::Vector3d(0.3, 1, 0.1).normalized())), offset);
    first_corner_px.push_back(ProjectToImage(intrinsics, Eigen::Vector3d(cam_from_board * Eigen::Vector3d::Zero())));
    writer.write(RenderBoardView(intrinsics, Pose2SimBoard(), cam_from_board));
  }
  writer.release();
  FrameReadOptions options;
  options.video_step = 3;
  const CameraBoardViews views = DetectBoardInFrames(video, "video_cam", Pose2SimBoard(), options);
  ASSERT_EQ(views.frame_names.size(), 2u);  // frames 0 and 3
  EXPECT_EQ(views.frame_names[1], "frame 000003");
  ASSERT_TRUE(views.detections[0]);
  EXPECT_FALSE(views.detections[1]);
  // Corner 0 where it was drawn (MJPG compression and rendering blur: well under a pixel).
  EXPECT_LT((views.detections[0]->corners_px[0] - first_corner_px[0]).norm(), 0.3);
}

TEST(Charuco, DetectsRenderedViewsInTheBoardFrameAndCalibratesFromThem) {
  const BoardSpec board = ParseBoardSpec("charuco:5x7:0.04:0.03:DICT_4X4_50");
  ASSERT_EQ(board.type, BoardType::kCharuco);
  EXPECT_EQ(board.NumCorners(), 24);
  EXPECT_EQ(board.ToString(), "charuco:5x7:0.04:0.03:DICT_4X4_50");
  EXPECT_THROW(ParseBoardSpec("charuco:5x7:0.04:0.05"), InputError);  // marker larger than square
  EXPECT_THROW(ParseBoardSpec("charuco:5x7:0.04:0.03:DICT_9X9_1"), InputError);

  CameraIntrinsics truth;
  truth.fx = truth.fy = 800;
  truth.cx = 405;
  truth.cy = 295;
  truth.width_px = 800;
  truth.height_px = 600;
  CameraBoardViews views;
  views.camera = "charuco_cam";
  views.width_px = truth.width_px;
  views.height_px = truth.height_px;
  double worst_corner_px = 0.0;
  int partial_views = 0;
  for (int view = 0; view < 8; ++view) {
    // Tilted views across the image; the last two leave part of the board outside it.
    const double angle = 0.35 * std::sin(1.3 * view + 0.4);
    const Eigen::Vector3d axis(std::cos(0.9 * view), std::sin(0.9 * view), 0.2);
    const Eigen::Vector3d offset(-0.12 + 0.05 * (view % 3) + (view >= 6 ? 0.33 : 0.0), -0.08 + 0.04 * (view % 2),
                                 0.55 + 0.05 * (view % 4));
    const RigidTransformd cam_from_board(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized())), offset);
    const cv::Mat image = RenderBoardView(truth, board, cam_from_board);
    const auto detection = DetectBoard(image, board);
    ASSERT_TRUE(detection) << "view " << view;
    ASSERT_EQ(detection->corner_ids.size(), detection->corners_px.size());
    if (static_cast<int>(detection->corner_ids.size()) < board.NumCorners()) ++partial_views;
    // Each corner where its id says it is: the board frame agrees with OpenCV's numbering.
    const std::vector<Eigen::Vector3d> corners = board.CornersInBoard(*detection);
    for (size_t k = 0; k < corners.size(); ++k) {
      const Eigen::Vector2d expected = ProjectToImage(truth, Eigen::Vector3d(cam_from_board * corners[k]));
      worst_corner_px = std::max(worst_corner_px, (detection->corners_px[k] - expected).norm());
    }
    views.frame_names.push_back("view " + std::to_string(view));
    views.detections.push_back(detection);
  }
  std::printf("ChArUco: worst corner %.3f px from its projection; %d partial views\n", worst_corner_px, partial_views);
  // Measured 0.40 px (1.2 px before the re-refinement that undoes OpenCV 4.6's half-pixel shift).
  EXPECT_LT(worst_corner_px, 0.6);
  EXPECT_GE(partial_views, 1);
  const IntrinsicsResult result = CalibrateIntrinsics(board, views);
  std::printf("ChArUco intrinsics: RMS %.3f px, fx %.1f fy %.1f cx %.1f cy %.1f (truth 800 800 405 295)\n", result.rms_px,
              result.intrinsics.fx, result.intrinsics.fy, result.intrinsics.cx, result.intrinsics.cy);
  // Measured fx 803.0, cx 400.0, RMS 0.19 px from eight views.
  EXPECT_LT(std::abs(result.intrinsics.fx / truth.fx - 1), 0.01);
  EXPECT_LT(std::abs(result.intrinsics.cx - truth.cx), 8.0);
  EXPECT_LT(result.rms_px, 0.4);
}

TEST(Intrinsics, TooFewViewsIsAnInputErrorNamingTheCamera) {
  CameraBoardViews views = Views("cam02");
  views.detections.resize(2);
  views.frame_names.resize(2);
  try {
    CalibrateIntrinsics(Pose2SimBoard(), views);
    FAIL() << "expected an InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("cam02"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace mocap
