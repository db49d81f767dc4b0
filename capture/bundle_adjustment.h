// Extrinsic calibration of a rig from a board seen by several cameras at once: initial camera and
// board poses chained from single-view PnP, then a joint bundle adjustment with Ceres over every
// camera pose and board pose (intrinsics held fixed), a robust (Huber) loss, and the reference
// camera held fixed to fix the gauge (the board's known square size fixes the scale).
//
// Parameter blocks are 6-vectors [axis-angle (rad), translation (m)]: cam_from_rig per camera,
// rig_from_board per board frame. "rig" is the reference camera's frame until a world frame is
// chosen (capture/world_frame.h).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <ceres/ceres.h>

#include "capture/board_detection.h"
#include "core/camera.h"

namespace mocap {

// Reprojection error (pixels, 2 residuals) of one board corner seen by one camera, through the
// project's camera model (core/camera.h) with constant intrinsics.
struct BoardCornerReprojectionCost {
  BoardCornerReprojectionCost(const CameraIntrinsics& intrinsics, const Eigen::Vector3d& corner_in_board,
                              const Eigen::Vector2d& observed_px)
      : intrinsics_(intrinsics), corner_in_board_(corner_in_board), observed_px_(observed_px) {}

  // cam_from_rig, rig_from_board: [axis-angle (rad), translation (m)].
  template <typename T>
  bool operator()(const T* const cam_from_rig, const T* const rig_from_board, T* residual) const {
    const Vector3<T> corner_in_board = corner_in_board_.cast<T>();
    const Vector3<T> corner_in_rig =
        RotateByAxisAngle(Vector3<T>(rig_from_board[0], rig_from_board[1], rig_from_board[2]), corner_in_board) +
        Vector3<T>(rig_from_board[3], rig_from_board[4], rig_from_board[5]);
    const Vector3<T> corner_in_cam =
        RotateByAxisAngle(Vector3<T>(cam_from_rig[0], cam_from_rig[1], cam_from_rig[2]), corner_in_rig) +
        Vector3<T>(cam_from_rig[3], cam_from_rig[4], cam_from_rig[5]);
    const Eigen::Matrix<T, 2, 1> projected_px = ProjectToImage(intrinsics_, corner_in_cam);
    residual[0] = projected_px(0) - T(observed_px_(0));
    residual[1] = projected_px(1) - T(observed_px_(1));
    return true;
  }

  static ceres::CostFunction* Create(const CameraIntrinsics& intrinsics, const Eigen::Vector3d& corner_in_board,
                                     const Eigen::Vector2d& observed_px) {
    return new ceres::AutoDiffCostFunction<BoardCornerReprojectionCost, 2, 6, 6>(
        new BoardCornerReprojectionCost(intrinsics, corner_in_board, observed_px));
  }

 private:
  CameraIntrinsics intrinsics_;
  Eigen::Vector3d corner_in_board_;
  Eigen::Vector2d observed_px_;
};

// The board corners seen by the cameras of a rig, frame by frame (frames are synchronised).
struct RigBoardObservations {
  // Camera names and intrinsics, in rig order.
  std::vector<std::string> cameras;
  std::vector<CameraIntrinsics> intrinsics;
  // Frame names (e.g. image file names), shared by all cameras.
  std::vector<std::string> frames;
  // detections[camera][frame]; nullopt where that camera did not see the board.
  std::vector<std::vector<std::optional<BoardDetection>>> detections;
};

// Options of the extrinsic calibration.
struct ExtrinsicsOptions {
  // Index of the camera whose frame is the rig frame and which stays fixed.
  int reference_camera = 0;
  // Huber scale of the reprojection residual, pixels.
  double loss_scale_px = 1.0;
  // Most Levenberg-Marquardt iterations.
  int max_iterations = 200;
  bool Check() const;
};

// The rig and the boards after (or before) the adjustment, with the errors that judge it.
struct RigSolution {
  // cam_from_rig per camera; nullopt for a camera that shares no board frame with the rest.
  std::vector<std::optional<RigidTransformd>> cam_from_rig;
  // rig_from_board per frame; nullopt for frames no posed camera saw.
  std::vector<std::optional<RigidTransformd>> rig_from_board;
  // Per camera: RMS reprojection error (pixels), the same error in millimetres at the board's
  // distance (pixels times mean depth over focal length), corners used, and its worst frame.
  std::vector<double> camera_rms_px;
  std::vector<double> camera_rms_mm;
  std::vector<int> camera_corners;
  std::vector<std::string> camera_worst_frame;
  // Per camera and frame: RMS error (pixels), -1 where not observed.
  std::vector<std::vector<double>> frame_rms_px;
  // Overall RMS (pixels) and Ceres' report.
  double rms_px = 0.0;
  std::string solver_report;
  bool converged = false;
};

// Initial poses: each board pose from one view (PnP), chained over the graph of cameras that see
// the same frame, breadth first from the reference camera; per camera the median over the
// frames it shares with posed cameras.
RigSolution InitialRigPoses(const BoardSpec& board, const RigBoardObservations& observations,
                            const ExtrinsicsOptions& options = {});

// Refines `initial` by bundle adjustment; cameras and frames without a pose stay out.
RigSolution AdjustRig(const BoardSpec& board, const RigBoardObservations& observations, const RigSolution& initial,
                      const ExtrinsicsOptions& options = {});

// Recomputes the per-camera and per-frame errors of a solution.
void ComputeRigErrors(const BoardSpec& board, const RigBoardObservations& observations, RigSolution* solution);

}  // namespace mocap
