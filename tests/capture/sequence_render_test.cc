#include "capture/sequence_render.h"

#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "capture/camera_rig.h"
#include "capture/mask_noise.h"
#include "capture/mesh_render.h"
#include "capture/sequence.h"
#include "core/error.h"
#include "model/body_state.h"
#include "model/pose_io.h"
#include "../model/test_models.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

// A standing pose in the Z-up world: the Y-up model turned by +90° about x, hips 1 m up.
Pose Standing(const BodyModel& model, double x_m) {
  Pose pose = Pose::Rest(model);
  pose.root_rotation_rad = Eigen::Vector3d(M_PI / 2, 0, 0);
  pose.root_translation_m = Eigen::Vector3d(x_m, 0, 0.95);
  return pose;
}

Mesh PosedMesh(const BodyModel& model, const Pose& pose) {
  BodyState<double> state(model);
  SetShape(model, BodyShape::Mean(model), &state);
  SetPose(model, pose, &state);
  return Mesh{state.Positions(), model.Data().faces};
}

Calibration SmallRing(int cameras) {
  RingRigOptions ring;
  ring.num_cameras = cameras;
  ring.radius_m = 3;
  ring.width_px = 120;
  ring.height_px = 200;
  ring.horizontal_fov_deg = 50;
  return RingRig(ring);
}

TEST(CameraRigTest, RingCamerasLookAtTheTargetAndFocusIsFound) {
  const Calibration rig = SmallRing(5);
  ASSERT_EQ(rig.cameras.size(), 5u);
  for (const Camera& camera : rig.cameras) {
    const Eigen::Vector2d pixel = ProjectWorldPoint(camera, Eigen::Vector3d(0, 0, 1.0));
    EXPECT_NEAR(pixel.x(), 59.5, 1e-9);
    EXPECT_NEAR(pixel.y(), 99.5, 1e-9);
    EXPECT_NEAR(CameraCenterInWorld(camera).head<2>().norm(), 3.0, 1e-12);
    // Image rows go down: a point above the target projects higher up (smaller y).
    EXPECT_LT(ProjectWorldPoint(camera, Eigen::Vector3d(0, 0, 1.5)).y(), pixel.y());
  }
  EXPECT_LT((RigFocus(rig) - Eigen::Vector3d(0, 0, 1.0)).norm(), 1e-9);
}

TEST(CameraRigTest, ScaledCalibrationProjectsToScaledPixels) {
  const Calibration rig = SmallRing(3);
  const Calibration half = ScaleCalibration(rig, 0.5);
  EXPECT_EQ(half.cameras[0].intrinsics.width_px, 60);
  const Eigen::Vector3d point(0.3, -0.2, 1.4);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const Eigen::Vector2d full = ProjectWorldPoint(rig.cameras[c], point);
    const Eigen::Vector2d scaled = ProjectWorldPoint(half.cameras[c], point);
    EXPECT_LT((scaled - ((full.array() + 0.5) * 0.5 - 0.5).matrix()).norm(), 1e-9);
  }
  EXPECT_THROW(ScaleCalibration(rig, 0), std::invalid_argument);
}

// The rasterised mask against an independent one: each projected triangle filled by OpenCV.
TEST(MeshRenderTest, MaskAgreesWithDirectProjectionOfTheMesh) {
  const BodyModel& model = testing::SmallBody();
  RingRigOptions ring;
  ring.num_cameras = 3;
  ring.radius_m = 3;
  const Calibration rig = RingRig(ring);
  const Mesh mesh = PosedMesh(model, Standing(model, 0.2));
  for (const Camera& camera : rig.cameras) {
    cv::Mat image, depth, mask;
    RenderMesh(mesh, camera, MeshRenderOptions{}, &image, &depth, &mask);
    cv::Mat direct(mask.size(), CV_8U, cv::Scalar(0));
    constexpr int kShift = 4;  // sub-pixel bits for fillConvexPoly
    auto corner = [&](int v) {
      const Eigen::Vector2d pixel = ProjectWorldPoint(camera, Eigen::Vector3d(mesh.vertices.col(v)));
      return cv::Point(static_cast<int>(std::lround(pixel.x() * (1 << kShift))),
                       static_cast<int>(std::lround(pixel.y() * (1 << kShift))));
    };
    for (const std::vector<int>& face : mesh.faces) {
      for (size_t k = 1; k + 1 < face.size(); ++k) {
        const std::vector<cv::Point> triangle = {corner(face[0]), corner(face[k]), corner(face[k + 1])};
        cv::fillConvexPoly(direct, triangle, cv::Scalar(255), cv::LINE_8, kShift);
      }
    }
    const int area = cv::countNonZero(mask);
    ASSERT_GT(area, 2000);
    // OpenCV fills every pixel a triangle touches, the rasteriser those whose centre it covers:
    // they differ by about a pixel around the outline and agree elsewhere.
    EXPECT_GT(MaskIoU(mask, direct), 0.93) << camera.name;
    cv::Mat eroded_direct;
    cv::erode(direct, eroded_direct, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
    // What remains are sub-pixel gaps between the procedural body's separate limb tubes, which
    // the conservative fill closes: a handful of pixels.
    EXPECT_LT(cv::countNonZero(eroded_direct & ~mask), area / 200) << camera.name;
    // Nearest depth in front of the camera where covered.
    double lowest = 0;
    cv::minMaxLoc(depth, &lowest);
    EXPECT_GT(lowest, 2.0);
    // The mask alone (no image, no depth): the same pixels.
    cv::Mat alone;
    RenderMesh(mesh, camera, MeshRenderOptions{}, nullptr, nullptr, &alone);
    EXPECT_EQ(cv::countNonZero(alone != mask), 0) << camera.name;
  }
  cv::Mat image, mask;
  EXPECT_THROW(RenderMesh(mesh, rig.cameras[0], MeshRenderOptions{}, &image, nullptr, &mask), std::invalid_argument);
  EXPECT_THROW(RenderMesh(mesh, rig.cameras[0], MeshRenderOptions{}, nullptr, nullptr, nullptr), std::invalid_argument);
  cv::Mat small(4, 4, CV_8U, cv::Scalar(0));
  EXPECT_THROW(RenderMesh(mesh, rig.cameras[0], MeshRenderOptions{}, nullptr, nullptr, &small), std::invalid_argument);
}

TEST(MaskNoiseTest, LevelZeroIsExactAndNoiseGrowsWithLevel) {
  cv::Mat mask(960, 540, CV_8U, cv::Scalar(0));
  cv::ellipse(mask, cv::Point(270, 480), cv::Size(60, 300), 0, 0, 360, cv::Scalar(255), cv::FILLED);
  const cv::Mat none;
  EXPECT_EQ(cv::countNonZero(CorruptMask(mask, none, MaskNoiseOptions::FromLevel(0), 3) != mask), 0);
  double previous = 1.0;
  for (int level = 1; level <= 3; ++level) {
    double iou = 0;
    for (uint64_t seed = 0; seed < 20; ++seed) iou += MaskIoU(CorruptMask(mask, none, MaskNoiseOptions::FromLevel(level), seed), mask);
    iou /= 20;
    EXPECT_LT(iou, previous) << "level " << level;
    EXPECT_GT(iou, 0.75) << "level " << level;
    previous = iou;
  }
  const cv::Mat a = CorruptMask(mask, none, MaskNoiseOptions::FromLevel(2), 11);
  const cv::Mat b = CorruptMask(mask, none, MaskNoiseOptions::FromLevel(2), 11);
  EXPECT_EQ(cv::countNonZero(a != b), 0);
  EXPECT_THROW(MaskNoiseOptions::FromLevel(4), std::invalid_argument);
}

class RenderSequenceTest : public ::testing::Test {
 protected:
  const testing::ScratchFolder scratch_;
  const fs::path folder_ = scratch_.Path();
};

TEST_F(RenderSequenceTest, WritesTheSequenceLayoutWithGroundTruth) {
  const BodyModel& model = testing::SmallBody();
  std::vector<Pose> poses;
  for (int f = 0; f < 5; ++f) poses.push_back(Standing(model, 0.02 * f));
  const Calibration rig = SmallRing(2);
  SequenceRenderOptions options;
  options.fps = 25;
  options.threads = 2;
  const fs::path out = folder_ / "seq";
  const SequenceRenderStats stats = RenderSequence(model, BodyShape::Mean(model), poses, rig, options, out, false);
  EXPECT_EQ(stats.frames, 5);
  EXPECT_DOUBLE_EQ(stats.mask_iou, 1.0);
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  EXPECT_EQ(ReadCalibrationToml(out / "calibration.toml").cameras.size(), 2u);
  EXPECT_DOUBLE_EQ(ReadSequenceInfo(out).fps, 25);

  const GroundTruth truth = ReadGroundTruth(out);
  ASSERT_EQ(truth.frames.size(), 5u);
  ASSERT_EQ(truth.joint_names.size(), static_cast<size_t>(model.NumBones()));
  const Eigen::Matrix3Xd joints = JointPositions(model, BodyShape::Mean(model), poses[3]);
  EXPECT_LT((truth.frames[3].joints_m - joints).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(truth.frames[3].contacts.size(), 2u);

  for (const Camera& camera : rig.cameras) {
    // The written mask is the exact render of that frame.
    cv::Mat image, depth, mask;
    RenderMesh(PosedMesh(model, poses[4]), camera, MeshRenderOptions{}, &image, &depth, &mask);
    const cv::Mat written = cv::imread(MaskPath(out, camera.name, 4).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(written.empty());
    EXPECT_EQ(cv::countNonZero(written != mask), 0);
    EXPECT_TRUE(fs::exists(BackgroundPath(out, camera.name)));
    cv::VideoCapture video(VideoPath(out, camera.name).string(), cv::CAP_FFMPEG);
    ASSERT_TRUE(video.isOpened());
    int frames = 0;
    cv::Mat frame;
    while (video.read(frame)) ++frames;
    EXPECT_EQ(frames, 5);
  }
  // An existing output stays unless replacing is asked for.
  EXPECT_THROW(RenderSequence(model, BodyShape::Mean(model), poses, rig, options, out, false), InputError);
  options.video = false;
  RenderSequence(model, BodyShape::Mean(model), poses, rig, options, out, true);
  EXPECT_TRUE(fs::exists(out / "images" / "cam_01" / "000004.png"));
  EXPECT_FALSE(fs::exists(out / "videos"));
}

TEST_F(RenderSequenceTest, GroundTruthReaderNamesTheProblem) {
  fs::create_directories(folder_ / "groundtruth");
  const fs::path path = folder_ / "groundtruth" / "joints.json";
  std::ofstream(path) << R"({"fps": 30, "joint_names": ["Hips", "LeftUpLeg"], "frames": [{"frame": 0, "joints": [[0, 0, 1]]}]})";
  try {
    ReadGroundTruth(folder_);
    FAIL() << "expected an InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("frames[0]"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("joints.json"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace mocap
