#include "capture/bundle_adjustment.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "capture/calibrate.h"
#include "core/log.h"

namespace mocap {

bool ExtrinsicsOptions::Check() const {
  bool ok = true;
  if (reference_camera < 0) {
    spdlog::error("extrinsics: reference_camera must not be negative, got {}", reference_camera);
    ok = false;
  }
  if (!(loss_scale_px > 0.0)) {
    spdlog::error("extrinsics: loss_scale_px must be positive, got {}", loss_scale_px);
    ok = false;
  }
  if (max_iterations < 1) {
    spdlog::error("extrinsics: max_iterations must be at least 1, got {}", max_iterations);
    ok = false;
  }
  return ok;
}

namespace {

using PoseParameters = std::array<double, 6>;

PoseParameters ToParameters(const RigidTransformd& transform) {
  const Eigen::Vector3d axis_angle = transform.AxisAngle();
  return {axis_angle(0), axis_angle(1), axis_angle(2),
          transform.translation(0), transform.translation(1), transform.translation(2)};
}

RigidTransformd FromParameters(const PoseParameters& parameters) {
  return RigidTransformd::FromAxisAngle(Eigen::Vector3d(parameters[0], parameters[1], parameters[2]),
                                        Eigen::Vector3d(parameters[3], parameters[4], parameters[5]));
}

// Sum of squared reprojection errors (pixels^2) of one view under cam_from_board.
double ViewSquaredError(const CameraIntrinsics& intrinsics, const BoardSpec& board, const BoardDetection& detection,
                        const RigidTransformd& cam_from_board) {
  const std::vector<Eigen::Vector3d> corners_in_board = board.CornersInBoard(detection);
  double sum = 0.0;
  for (size_t k = 0; k < corners_in_board.size(); ++k) {
    const Eigen::Vector3d corner_in_cam = cam_from_board * corners_in_board[k];
    if (!IsInFront(corner_in_cam)) return 1e12;
    sum += (ProjectToImage(intrinsics, corner_in_cam) - detection.corners_px[k]).squaredNorm();
  }
  return sum;
}

void CheckObservations(const RigBoardObservations& observations, const ExtrinsicsOptions& options) {
  if (!options.Check()) throw std::invalid_argument("extrinsics: invalid options");
  const size_t num_cameras = observations.cameras.size();
  if (num_cameras == 0 || observations.intrinsics.size() != num_cameras || observations.detections.size() != num_cameras ||
      options.reference_camera >= static_cast<int>(num_cameras)) {
    throw std::invalid_argument("extrinsics: cameras, intrinsics and detections differ in number");
  }
  for (const auto& per_frame : observations.detections) {
    if (per_frame.size() != observations.frames.size()) throw std::invalid_argument("extrinsics: a camera's frame count differs");
  }
}

}  // namespace

RigSolution InitialRigPoses(const BoardSpec& board, const RigBoardObservations& observations,
                            const ExtrinsicsOptions& options) {
  CheckObservations(observations, options);
  const int num_cameras = static_cast<int>(observations.cameras.size());
  const int num_frames = static_cast<int>(observations.frames.size());
  // Single-view board poses.
  std::vector<std::vector<std::optional<RigidTransformd>>> cam_from_board(num_cameras,
                                                                          std::vector<std::optional<RigidTransformd>>(num_frames));
  for (int c = 0; c < num_cameras; ++c) {
    for (int f = 0; f < num_frames; ++f) {
      if (observations.detections[c][f]) {
        cam_from_board[c][f] = EstimateBoardPose(observations.intrinsics[c], board, *observations.detections[c][f]);
      }
    }
  }

  RigSolution solution;
  solution.cam_from_rig.assign(num_cameras, std::nullopt);
  solution.rig_from_board.assign(num_frames, std::nullopt);
  solution.cam_from_rig[options.reference_camera] = RigidTransformd::Identity();
  bool changed = true;
  while (changed) {
    changed = false;
    // Frames seen by a posed camera: the board pose from the camera whose view fits best.
    for (int f = 0; f < num_frames; ++f) {
      if (solution.rig_from_board[f]) continue;
      double best_error = 1e300;
      for (int c = 0; c < num_cameras; ++c) {
        if (!solution.cam_from_rig[c] || !cam_from_board[c][f]) continue;
        const double error =
            ViewSquaredError(observations.intrinsics[c], board, *observations.detections[c][f], *cam_from_board[c][f]);
        if (error < best_error) {
          best_error = error;
          solution.rig_from_board[f] = solution.cam_from_rig[c]->Inverse() * *cam_from_board[c][f];
        }
      }
      changed = changed || solution.rig_from_board[f].has_value();
    }
    // Unposed cameras that see posed boards: of the candidate poses (one per shared frame), the
    // one with the smallest error over all shared frames, which resists a bad single-view pose.
    for (int c = 0; c < num_cameras; ++c) {
      if (solution.cam_from_rig[c]) continue;
      std::vector<int> shared;
      for (int f = 0; f < num_frames; ++f) {
        if (cam_from_board[c][f] && solution.rig_from_board[f]) shared.push_back(f);
      }
      double best_error = 1e300;
      for (int candidate_frame : shared) {
        const RigidTransformd candidate =
            *cam_from_board[c][candidate_frame] * solution.rig_from_board[candidate_frame]->Inverse();
        double error = 0.0;
        for (int f : shared) {
          error += ViewSquaredError(observations.intrinsics[c], board, *observations.detections[c][f],
                                    candidate * *solution.rig_from_board[f]);
        }
        if (error < best_error) {
          best_error = error;
          solution.cam_from_rig[c] = candidate;
        }
      }
      changed = changed || solution.cam_from_rig[c].has_value();
    }
  }
  ComputeRigErrors(board, observations, &solution);
  return solution;
}

RigSolution AdjustRig(const BoardSpec& board, const RigBoardObservations& observations, const RigSolution& initial,
                      const ExtrinsicsOptions& options) {
  CheckObservations(observations, options);
  const int num_cameras = static_cast<int>(observations.cameras.size());
  const int num_frames = static_cast<int>(observations.frames.size());
  std::vector<PoseParameters> camera_parameters(num_cameras);
  std::vector<PoseParameters> board_parameters(num_frames);
  for (int c = 0; c < num_cameras; ++c) {
    if (initial.cam_from_rig[c]) camera_parameters[c] = ToParameters(*initial.cam_from_rig[c]);
  }
  for (int f = 0; f < num_frames; ++f) {
    if (initial.rig_from_board[f]) board_parameters[f] = ToParameters(*initial.rig_from_board[f]);
  }

  ceres::Problem problem;
  for (int c = 0; c < num_cameras; ++c) {
    if (!initial.cam_from_rig[c]) continue;
    for (int f = 0; f < num_frames; ++f) {
      if (!initial.rig_from_board[f] || !observations.detections[c][f]) continue;
      const BoardDetection& detection = *observations.detections[c][f];
      const std::vector<Eigen::Vector3d> corners_in_board = board.CornersInBoard(detection);
      for (size_t k = 0; k < corners_in_board.size(); ++k) {
        problem.AddResidualBlock(
            BoardCornerReprojectionCost::Create(observations.intrinsics[c], corners_in_board[k], detection.corners_px[k]),
            new ceres::HuberLoss(options.loss_scale_px), camera_parameters[c].data(), board_parameters[f].data());
      }
    }
  }
  // The reference camera fixes the gauge (position and orientation); the board's size the scale.
  if (problem.HasParameterBlock(camera_parameters[options.reference_camera].data())) {
    problem.SetParameterBlockConstant(camera_parameters[options.reference_camera].data());
  }

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_SCHUR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = 1e-12;
  solver_options.parameter_tolerance = 1e-12;
  solver_options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);

  RigSolution solution;
  solution.cam_from_rig.assign(num_cameras, std::nullopt);
  solution.rig_from_board.assign(num_frames, std::nullopt);
  for (int c = 0; c < num_cameras; ++c) {
    if (initial.cam_from_rig[c]) solution.cam_from_rig[c] = FromParameters(camera_parameters[c]);
  }
  for (int f = 0; f < num_frames; ++f) {
    if (initial.rig_from_board[f]) solution.rig_from_board[f] = FromParameters(board_parameters[f]);
  }
  solution.solver_report = summary.BriefReport();
  solution.converged = summary.termination_type == ceres::CONVERGENCE;
  ComputeRigErrors(board, observations, &solution);
  return solution;
}

void ComputeRigErrors(const BoardSpec& board, const RigBoardObservations& observations, RigSolution* solution) {
  const int num_cameras = static_cast<int>(observations.cameras.size());
  const int num_frames = static_cast<int>(observations.frames.size());
  solution->camera_rms_px.assign(num_cameras, 0.0);
  solution->camera_rms_mm.assign(num_cameras, 0.0);
  solution->camera_corners.assign(num_cameras, 0);
  solution->camera_worst_frame.assign(num_cameras, "");
  solution->frame_rms_px.assign(num_cameras, std::vector<double>(num_frames, -1.0));
  double total_squared_px = 0.0;
  int total_corners = 0;
  for (int c = 0; c < num_cameras; ++c) {
    if (!solution->cam_from_rig[c]) continue;
    const CameraIntrinsics& intrinsics = observations.intrinsics[c];
    const double focal_px = 0.5 * (intrinsics.fx + intrinsics.fy);
    double squared_px = 0.0;
    double squared_mm = 0.0;
    double worst = -1.0;
    for (int f = 0; f < num_frames; ++f) {
      if (!solution->rig_from_board[f] || !observations.detections[c][f]) continue;
      const RigidTransformd cam_from_board = *solution->cam_from_rig[c] * *solution->rig_from_board[f];
      const std::vector<Eigen::Vector3d> corners_in_board = board.CornersInBoard(*observations.detections[c][f]);
      double frame_squared_px = 0.0;
      for (size_t k = 0; k < corners_in_board.size(); ++k) {
        const Eigen::Vector3d corner_in_cam = cam_from_board * corners_in_board[k];
        const double error_px =
            (ProjectToImage(intrinsics, corner_in_cam) - observations.detections[c][f]->corners_px[k]).norm();
        frame_squared_px += error_px * error_px;
        // The same error as a displacement at the corner's depth, millimetres.
        const double error_mm = error_px * corner_in_cam.z() / focal_px * 1000.0;
        squared_mm += error_mm * error_mm;
      }
      const int corners = static_cast<int>(corners_in_board.size());
      solution->frame_rms_px[c][f] = std::sqrt(frame_squared_px / corners);
      if (solution->frame_rms_px[c][f] > worst) {
        worst = solution->frame_rms_px[c][f];
        solution->camera_worst_frame[c] = observations.frames[f];
      }
      squared_px += frame_squared_px;
      solution->camera_corners[c] += corners;
    }
    if (solution->camera_corners[c] > 0) {
      solution->camera_rms_px[c] = std::sqrt(squared_px / solution->camera_corners[c]);
      solution->camera_rms_mm[c] = std::sqrt(squared_mm / solution->camera_corners[c]);
    }
    total_squared_px += squared_px;
    total_corners += solution->camera_corners[c];
  }
  solution->rms_px = total_corners > 0 ? std::sqrt(total_squared_px / total_corners) : 0.0;
}

}  // namespace mocap
