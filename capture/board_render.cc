#include "capture/board_render.h"

#include <cmath>

#include <opencv2/aruco/charuco.hpp>

namespace mocap {

cv::Mat RenderBoardView(const CameraIntrinsics& intrinsics, const BoardSpec& board, const RigidTransformd& cam_from_board,
                        int supersampling) {
  constexpr double kBackground = 110.0, kWhite = 235.0, kBlack = 25.0;
  cv::Mat image(intrinsics.height_px, intrinsics.width_px, CV_8UC1);
  const bool distorted = intrinsics.k1 != 0.0 || intrinsics.k2 != 0.0 || intrinsics.p1 != 0.0 ||
                         intrinsics.p2 != 0.0 || intrinsics.k3 != 0.0;
  const Eigen::Matrix3d board_from_cam_rotation = cam_from_board.rotation.conjugate().toRotationMatrix();
  const Eigen::Vector3d normal_in_cam = cam_from_board.rotation * Eigen::Vector3d::UnitZ();
  const double plane_offset = normal_in_cam.dot(cam_from_board.translation);
  const double square_m = board.square_size_m;
  const int samples = std::max(1, supersampling);
  // ChArUco: OpenCV draws the board (one square of margin) and it is sampled as a texture.
  constexpr int kTexturePxPerSquare = 240;
  cv::Mat texture;
  if (board.type == BoardType::kCharuco) {
    MakeCharucoBoard(board)->draw(cv::Size((board.inner_corners_x + 3) * kTexturePxPerSquare,
                                           (board.inner_corners_y + 3) * kTexturePxPerSquare),
                                  texture, kTexturePxPerSquare, 1);
  }
  for (int v = 0; v < image.rows; ++v) {
    for (int u = 0; u < image.cols; ++u) {
      double sum = 0.0;
      for (int sv = 0; sv < samples; ++sv) {
        for (int su = 0; su < samples; ++su) {
          const Eigen::Vector2d pixel(u - 0.5 + (su + 0.5) / samples, v - 0.5 + (sv + 0.5) / samples);
          const Eigen::Vector3d ray = distorted
                                          ? BackProjectRay(intrinsics, pixel)
                                          : Eigen::Vector3d((pixel.x() - intrinsics.cx) / intrinsics.fx,
                                                            (pixel.y() - intrinsics.cy) / intrinsics.fy, 1.0);
          const double along = normal_in_cam.dot(ray);
          double value = kBackground;
          if (std::abs(along) > 1e-12 && plane_offset / along > 0.0) {
            const Eigen::Vector3d point_in_board =
                board_from_cam_rotation * (plane_offset / along * ray - cam_from_board.translation);
            // Squares indexed from the outer row and column before corner 0; a margin of one
            // square of white around them.
            const int column = static_cast<int>(std::floor(point_in_board.x() / square_m)) + 1;
            const int row = static_cast<int>(std::floor(point_in_board.y() / square_m)) + 1;
            const int columns = board.inner_corners_x + 1;
            const int rows = board.inner_corners_y + 1;
            if (!texture.empty()) {
              // Corner 0 sits two squares in from the texture's corner (margin, then a square).
              const int texture_u = static_cast<int>(std::floor((point_in_board.x() / square_m + 2) * kTexturePxPerSquare));
              const int texture_v = static_cast<int>(std::floor((point_in_board.y() / square_m + 2) * kTexturePxPerSquare));
              if (texture_u >= 0 && texture_v >= 0 && texture_u < texture.cols && texture_v < texture.rows) {
                value = texture.at<uchar>(texture_v, texture_u) > 127 ? kWhite : kBlack;
              }
            } else if (column >= -1 && column <= columns && row >= -1 && row <= rows) {
              const bool on_squares = column >= 0 && column < columns && row >= 0 && row < rows;
              value = on_squares && (column + row) % 2 == 0 ? kBlack : kWhite;
            }
          }
          sum += value;
        }
      }
      image.at<uchar>(v, u) = static_cast<uchar>(std::lround(sum / (samples * samples)));
    }
  }
  return image;
}

}  // namespace mocap
