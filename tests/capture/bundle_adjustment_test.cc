// The extrinsic calibration on a synthetic rig: a 4 x 7 board (60 mm squares) projected into
// four known cameras of a 3 m rig at many poses with 0.3 px noise, the rig recovered by
// InitialRigPoses + AdjustRig, the world from the board laid on the floor; and the checks that
// catch a mirrored or upside-down world.
#include "capture/bundle_adjustment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include <algorithm>
#include <memory>

#include "capture/camera_rig.h"
#include "capture/world_frame.h"

namespace mocap {
namespace {

constexpr double kDegreesPerRadian = 180.0 / M_PI;

CameraIntrinsics TestIntrinsics() {
  CameraIntrinsics intrinsics;
  intrinsics.fx = 1400;
  intrinsics.fy = 1400;
  intrinsics.cx = 640;
  intrinsics.cy = 480;
  intrinsics.k1 = -0.12;
  intrinsics.k2 = 0.05;
  intrinsics.p1 = 0.001;
  intrinsics.p2 = -0.0005;
  intrinsics.width_px = 1280;
  intrinsics.height_px = 960;
  return intrinsics;
}

TEST(BoardCornerReprojectionCost, HandComputedResidual) {
  CameraIntrinsics intrinsics;
  intrinsics.fx = 1000;
  intrinsics.fy = 900;
  intrinsics.cx = 500;
  intrinsics.cy = 400;
  intrinsics.width_px = 1000;
  intrinsics.height_px = 800;
  // Camera at the rig origin; the board 2 m ahead, turned a quarter turn about z: the corner
  // (0.1, 0.2, 0) in the board lands at (-0.2, 0.1, 2) in the camera, pixel (400, 445).
  const double cam_from_rig[6] = {0, 0, 0, 0, 0, 0};
  const double rig_from_board[6] = {0, 0, M_PI / 2, 0, 0, 2};
  const BoardCornerReprojectionCost cost(intrinsics, Eigen::Vector3d(0.1, 0.2, 0), Eigen::Vector2d(401, 443));
  double residual[2];
  ASSERT_TRUE(cost(cam_from_rig, rig_from_board, residual));
  EXPECT_NEAR(residual[0], -1.0, 1e-9);
  EXPECT_NEAR(residual[1], 2.0, 1e-9);
}

TEST(BoardCornerReprojectionCost, AutodiffMatchesFiniteDifferences) {
  // Ceres' GradientChecker crashes in this Debian build (a ProbeResults layout mismatch), so the
  // autodiff Jacobians are compared with central differences of the same functor directly.
  const CameraIntrinsics intrinsics = TestIntrinsics();
  const Eigen::Vector3d corner(0.12, 0.06, 0);
  const Eigen::Vector2d observed(700, 500);
  std::unique_ptr<ceres::CostFunction> autodiff(BoardCornerReprojectionCost::Create(intrinsics, corner, observed));
  ceres::NumericDiffCostFunction<BoardCornerReprojectionCost, ceres::CENTRAL, 2, 6, 6> numeric(
      new BoardCornerReprojectionCost(intrinsics, corner, observed));
  const double cam_from_rig[6] = {0.1, -0.2, 0.05, 0.1, -0.05, 0.2};
  const double rig_from_board[6] = {0.3, 0.1, -0.4, -0.1, 0.05, 2.5};
  const double* parameters[2] = {cam_from_rig, rig_from_board};
  double residual_autodiff[2], residual_numeric[2];
  double jacobian_autodiff[2][12], jacobian_numeric[2][12];
  double* jacobians_autodiff[2] = {jacobian_autodiff[0], jacobian_autodiff[1]};
  double* jacobians_numeric[2] = {jacobian_numeric[0], jacobian_numeric[1]};
  ASSERT_TRUE(autodiff->Evaluate(parameters, residual_autodiff, jacobians_autodiff));
  ASSERT_TRUE(numeric.Evaluate(parameters, residual_numeric, jacobians_numeric));
  double largest = 0.0;
  for (int block = 0; block < 2; ++block) {
    for (int i = 0; i < 12; ++i) largest = std::max(largest, std::abs(jacobian_autodiff[block][i]));
  }
  ASSERT_GT(largest, 100.0);  // pixels per radian or metre: a real derivative, not zeros
  for (int block = 0; block < 2; ++block) {
    for (int i = 0; i < 12; ++i) {
      // Central differences (relative step 1e-6) of a smooth ~1000 px projection are accurate
      // to ~1e-5 of the largest entry; a wrong term is off by far more.
      EXPECT_NEAR(jacobian_autodiff[block][i], jacobian_numeric[block][i], 1e-5 * largest)
          << "block " << block << " entry " << i;
    }
  }
}

// A rig of four cameras on a circle of 3 m diameter at 2.2 m height looking at the middle, and
// board poses held by a person walking around in it, plus one frame of the board on the floor.
struct SyntheticRig {
  std::vector<Camera> cameras;  // cam_from_world, world Z up, floor at z = 0
  std::vector<RigidTransformd> world_from_board;
  int floor_frame = 0;
  RigBoardObservations observations;
};

SyntheticRig MakeSyntheticRig(const BoardSpec& board, double noise_px, unsigned seed) {
  SyntheticRig rig;
  std::mt19937 random(seed);
  for (int c = 0; c < 4; ++c) {
    const double angle = 2 * M_PI * c / 4 + 0.3;
    Camera camera;
    camera.name = "cam0" + std::to_string(c + 1);
    camera.intrinsics = TestIntrinsics();
    camera.cam_from_world = LookAt(Eigen::Vector3d(1.5 * std::cos(angle), 1.5 * std::sin(angle), 2.2),
                                   Eigen::Vector3d(0, 0, 0.7), Eigen::Vector3d::UnitZ());
    rig.cameras.push_back(camera);
  }
  // Frame 0: the board on the floor, printed face up (board z down), corner 0 at the origin.
  const Eigen::Vector3d board_centre(3 * board.square_size_m, 1.5 * board.square_size_m, 0);
  const RigidTransformd floor_pose(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())),
                                   Eigen::Vector3d::Zero());
  rig.world_from_board.push_back(floor_pose);
  // Held boards: facing a random direction, tilted, at 0.5 to 1.5 m height near the middle.
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int pose = 0; pose < 40; ++pose) {
    const double heading = M_PI * uniform(random);
    const Eigen::Vector3d face_direction(std::cos(heading), std::sin(heading), 0.3 * uniform(random));
    const Eigen::Vector3d centre(0.4 * uniform(random), 0.4 * uniform(random), 1.0 + 0.4 * uniform(random));
    // Board axes: z into the board (against the face direction), x roughly horizontal.
    const Eigen::Vector3d z_axis = -face_direction.normalized();
    const Eigen::Vector3d x_axis =
        (Eigen::AngleAxisd(0.4 * uniform(random), z_axis) * Eigen::Vector3d::UnitZ().cross(z_axis)).normalized();
    Eigen::Matrix3d rotation;
    rotation.col(0) = x_axis;
    rotation.col(1) = z_axis.cross(x_axis);
    rotation.col(2) = z_axis;
    rig.world_from_board.push_back(RigidTransformd::FromMatrix(rotation, centre - rotation * board_centre));
  }

  // Observations: every corner on the image, in front, the printed face towards the camera.
  std::normal_distribution<double> noise(0.0, noise_px);
  RigBoardObservations& observations = rig.observations;
  for (const Camera& camera : rig.cameras) {
    observations.cameras.push_back(camera.name);
    observations.intrinsics.push_back(camera.intrinsics);
    observations.detections.emplace_back();
  }
  for (size_t f = 0; f < rig.world_from_board.size(); ++f) {
    observations.frames.push_back("frame " + std::to_string(f));
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      const RigidTransformd cam_from_board = rig.cameras[c].cam_from_world * rig.world_from_board[f];
      const Eigen::Vector3d normal_in_cam = cam_from_board.rotation * Eigen::Vector3d::UnitZ();
      const bool facing = normal_in_cam.dot(cam_from_board.translation.normalized()) > 0.3;
      BoardDetection detection;
      bool visible = facing;
      for (const Eigen::Vector3d& corner : board.CornersInBoard()) {
        const Eigen::Vector3d corner_in_cam = cam_from_board * corner;
        const Eigen::Vector2d pixel = ProjectToImage(rig.cameras[c].intrinsics, corner_in_cam);
        visible = visible && IsInFront(corner_in_cam) && IsInImage(rig.cameras[c].intrinsics, pixel);
        detection.corners_px.push_back(pixel + Eigen::Vector2d(noise(random), noise(random)));
      }
      observations.detections[c].push_back(visible ? std::optional<BoardDetection>(detection) : std::nullopt);
    }
  }
  return rig;
}

// The calibration of the rig in the world of `world_from_rig`.
Calibration RigCalibration(const RigBoardObservations& observations, const RigSolution& solution,
                           const RigidTransformd& world_from_rig) {
  Calibration calibration;
  for (size_t c = 0; c < observations.cameras.size(); ++c) {
    if (!solution.cam_from_rig[c]) continue;
    Camera camera;
    camera.name = observations.cameras[c];
    camera.intrinsics = observations.intrinsics[c];
    camera.cam_from_world = *solution.cam_from_rig[c] * world_from_rig.Inverse();
    calibration.cameras.push_back(camera);
  }
  return calibration;
}

class ExtrinsicsRecovery : public ::testing::TestWithParam<unsigned> {};

TEST_P(ExtrinsicsRecovery, RecoversASyntheticRigAtThreeTenthsOfAPixelNoise) {
  const BoardSpec board;  // 4 x 7, 60 mm
  const SyntheticRig rig = MakeSyntheticRig(board, 0.3, GetParam());
  const RigBoardObservations& observations = rig.observations;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    ASSERT_TRUE(observations.detections[c][rig.floor_frame]) << "the floor board must be seen by " << rig.cameras[c].name;
  }
  const RigSolution initial = InitialRigPoses(board, observations);
  const RigSolution adjusted = AdjustRig(board, observations, initial);
  ASSERT_TRUE(adjusted.converged) << adjusted.solver_report;
  ASSERT_TRUE(adjusted.rig_from_board[rig.floor_frame]);
  const RigidTransformd world_from_rig = WorldFromFloorBoard(*adjusted.rig_from_board[rig.floor_frame]);
  const Calibration calibration = RigCalibration(observations, adjusted, world_from_rig);
  ASSERT_EQ(calibration.cameras.size(), 4u);

  double worst_rotation_deg = 0.0, worst_position_mm = 0.0, worst_initial_deg = 0.0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    int views = 0;
    for (const auto& detection : observations.detections[c]) views += detection ? 1 : 0;
    const double rotation_deg =
        AngleBetween(calibration.cameras[c].cam_from_world.rotation, rig.cameras[c].cam_from_world.rotation) *
        kDegreesPerRadian;
    const double position_mm =
        1000.0 * (CameraCenterInWorld(calibration.cameras[c]) - CameraCenterInWorld(rig.cameras[c])).norm();
    const RigidTransformd initial_cam_from_world = *initial.cam_from_rig[c] * world_from_rig.Inverse();
    const double initial_deg =
        AngleBetween(initial_cam_from_world.rotation, rig.cameras[c].cam_from_world.rotation) * kDegreesPerRadian;
    std::printf("%s: %d views; rotation error %.4f deg (initial %.3f), position error %.2f mm; RMS %.3f px = %.2f mm\n",
                rig.cameras[c].name.c_str(), views, rotation_deg, initial_deg, position_mm, adjusted.camera_rms_px[c],
                adjusted.camera_rms_mm[c]);
    worst_rotation_deg = std::max(worst_rotation_deg, rotation_deg);
    worst_position_mm = std::max(worst_position_mm, position_mm);
    worst_initial_deg = std::max(worst_initial_deg, initial_deg);
    // The RMS error of a correct fit is the noise (0.3 px per coordinate, 0.42 px per corner).
    EXPECT_NEAR(adjusted.camera_rms_px[c], 0.3 * std::sqrt(2.0), 0.06);
  }
  std::printf("seed %u worst: rotation %.4f deg, position %.2f mm (initial rotation %.3f deg)\n", GetParam(),
              worst_rotation_deg, worst_position_mm, worst_initial_deg);
  EXPECT_LT(worst_rotation_deg, 0.1);
  EXPECT_LT(worst_position_mm, 5.0);

  const RigCheckResult checks = CheckRig(calibration, board, observations, adjusted, true, std::nullopt);
  EXPECT_TRUE(checks.Passed()) << (checks.problems.empty() ? "" : checks.problems.front());
}

// Three noise draws and board walks: the bounds hold for each, not for one lucky seed.
INSTANTIATE_TEST_SUITE_P(Seeds, ExtrinsicsRecovery, ::testing::Values(7u, 8u, 9u));

// Surveyed points (the rig's floor corners and a pole), seen by every camera without noise.
std::vector<WorldPoint> SurveyedPoints(const std::vector<Camera>& cameras, const Eigen::Matrix3d& survey_from_world) {
  std::vector<WorldPoint> points;
  const std::vector<Eigen::Vector3d> positions = {{0.5, 0.5, 0}, {-0.5, 0.5, 0}, {-0.5, -0.5, 0}, {0.5, -0.5, 0}, {0, 0, 1.5}};
  for (size_t i = 0; i < positions.size(); ++i) {
    WorldPoint point;
    point.name = "P" + std::to_string(i);
    point.point_in_world = survey_from_world * positions[i];
    for (const Camera& camera : cameras) point.point_in_image[camera.name] = ProjectWorldPoint(camera, positions[i]);
    points.push_back(point);
  }
  return points;
}

TEST(WorldFrame, SurveyedPointsGiveTheWorldAndCatchAMirrorAndAnUpsideDownWorld) {
  const BoardSpec board;
  const SyntheticRig rig = MakeSyntheticRig(board, 0.3, 11);
  const RigSolution adjusted = AdjustRig(board, rig.observations, InitialRigPoses(board, rig.observations));
  const Calibration in_rig = RigCalibration(rig.observations, adjusted, RigidTransformd::Identity());

  // The true world: the fit reproduces it and the checks pass.
  const auto aligned = AlignToWorldPoints(in_rig.cameras, SurveyedPoints(rig.cameras, Eigen::Matrix3d::Identity()));
  ASSERT_TRUE(aligned);
  EXPECT_FALSE(aligned->mirrored);
  EXPECT_LT(aligned->rms_mm, 3.0);
  const Calibration in_world = RigCalibration(rig.observations, adjusted, aligned->world_from_rig);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    EXPECT_LT((CameraCenterInWorld(in_world.cameras[c]) - CameraCenterInWorld(rig.cameras[c])).norm(), 0.01);
  }
  EXPECT_TRUE(CheckRig(in_world, board, rig.observations, adjusted, true, aligned).Passed());

  // A survey with the y axis flipped (a left-handed world): detected as a mirror.
  const auto mirrored =
      AlignToWorldPoints(in_rig.cameras, SurveyedPoints(rig.cameras, Eigen::Vector3d(1, -1, 1).asDiagonal()));
  ASSERT_TRUE(mirrored);
  EXPECT_TRUE(mirrored->mirrored);
  EXPECT_GT(mirrored->rms_mm, 100.0);
  const RigCheckResult mirror_checks = CheckRig(RigCalibration(rig.observations, adjusted, mirrored->world_from_rig), board,
                                                rig.observations, adjusted, true, mirrored);
  ASSERT_FALSE(mirror_checks.Passed());
  EXPECT_NE(mirror_checks.problems.front().find("mirror"), std::string::npos) << mirror_checks.problems.front();

  // A survey with Z down (half a turn about x, still right-handed): every camera below the floor.
  const auto upside_down =
      AlignToWorldPoints(in_rig.cameras, SurveyedPoints(rig.cameras, Eigen::Vector3d(1, -1, -1).asDiagonal()));
  ASSERT_TRUE(upside_down);
  EXPECT_FALSE(upside_down->mirrored);
  const RigCheckResult upside_down_checks =
      CheckRig(RigCalibration(rig.observations, adjusted, upside_down->world_from_rig), board, rig.observations, adjusted,
               true, upside_down);
  EXPECT_EQ(upside_down_checks.problems.size(), 4u);
  for (const std::string& problem : upside_down_checks.problems) EXPECT_NE(problem.find("below the floor"), std::string::npos);
}

TEST(Extrinsics, ACameraSharingNoFrameGetsNoPoseAndFailsTheChecks) {
  const BoardSpec board;
  SyntheticRig rig = MakeSyntheticRig(board, 0.3, 7);
  // cam04 sees the board only in frames no other camera sees.
  RigBoardObservations& observations = rig.observations;
  for (size_t f = 0; f < observations.frames.size(); ++f) {
    bool others = false;
    for (int c = 0; c < 3; ++c) others = others || observations.detections[c][f].has_value();
    if (others) observations.detections[3][f].reset();
  }
  const RigSolution adjusted = AdjustRig(board, observations, InitialRigPoses(board, observations));
  EXPECT_FALSE(adjusted.cam_from_rig[3]);
  const RigCheckResult checks = CheckRig(RigCalibration(observations, adjusted, RigidTransformd::Identity()), board,
                                         observations, adjusted, false, std::nullopt);
  ASSERT_FALSE(checks.Passed());
  EXPECT_NE(checks.problems.front().find("cam04"), std::string::npos);
}

TEST(Extrinsics, AFrameWithOutlierCornersIsNamed) {
  const BoardSpec board;
  SyntheticRig rig = MakeSyntheticRig(board, 0.3, 7);
  // Shift every corner of cam02's first held-board view by 6 px, as a wrong detection would.
  int shifted_frame = -1;
  for (size_t f = 1; f < rig.observations.frames.size() && shifted_frame < 0; ++f) {
    if (rig.observations.detections[1][f]) shifted_frame = static_cast<int>(f);
  }
  ASSERT_GE(shifted_frame, 0);
  for (Eigen::Vector2d& corner : rig.observations.detections[1][shifted_frame]->corners_px) corner.x() += 6.0 * (corner.y() > 480 ? 1 : -1);
  const RigSolution adjusted = AdjustRig(board, rig.observations, InitialRigPoses(board, rig.observations));
  RigCheckOptions options;
  options.max_camera_rms_px = 0.5;
  const RigCheckResult checks = CheckRig(RigCalibration(rig.observations, adjusted, RigidTransformd::Identity()), board,
                                         rig.observations, adjusted, false, std::nullopt, options);
  ASSERT_FALSE(checks.Passed());
  EXPECT_NE(checks.problems.front().find("cam02"), std::string::npos) << checks.problems.front();
  EXPECT_NE(checks.problems.front().find(rig.observations.frames[shifted_frame] + " ("), std::string::npos)
      << checks.problems.front();
}

}  // namespace
}  // namespace mocap
