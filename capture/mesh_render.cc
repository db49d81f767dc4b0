#include "capture/mesh_render.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "capture/image_util.h"
#include "core/log.h"

namespace mocap {

bool MeshRenderOptions::Check() const {
  if (!(ambient >= 0 && ambient <= 1)) {
    spdlog::error("MeshRenderOptions: ambient must be in [0, 1]");
    return false;
  }
  return true;
}

void RenderMesh(const Mesh& mesh, const Camera& camera, const MeshRenderOptions& options, cv::Mat* image,
                cv::Mat* depth_m, cv::Mat* mask) {
  const int width = camera.intrinsics.width_px;
  const int height = camera.intrinsics.height_px;
  // Coverage only: no colour, no depth, no shading.
  const bool mask_only = image == nullptr && depth_m == nullptr;
  if ((image == nullptr) != (depth_m == nullptr) || (mask_only && mask == nullptr)) {
    throw std::invalid_argument("RenderMesh: give the image and the depth, or neither and the mask");
  }
  if (!mask_only && image->empty()) *image = cv::Mat(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
  if (!mask_only && depth_m->empty()) {
    *depth_m = cv::Mat(height, width, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  }
  if (mask != nullptr && mask->empty()) *mask = cv::Mat(height, width, CV_8U, cv::Scalar(0));
  if (!mask_only && (image->size() != cv::Size(width, height) || image->type() != CV_8UC3 ||
                     depth_m->size() != cv::Size(width, height) || depth_m->type() != CV_32F)) {
    throw std::invalid_argument("RenderMesh: image and depth must match the camera's size");
  }
  if (mask != nullptr && (mask->size() != cv::Size(width, height) || mask->type() != CV_8U)) {
    throw std::invalid_argument("RenderMesh: the mask must match the camera's size");
  }

  // Every vertex once: camera-frame position and pixel.
  const Eigen::Index num_vertices = mesh.vertices.cols();
  std::vector<Eigen::Vector3d> in_camera(num_vertices);
  std::vector<Eigen::Vector2d> in_image(num_vertices);
  for (Eigen::Index v = 0; v < num_vertices; ++v) {
    in_camera[v] = camera.cam_from_world * Eigen::Vector3d(mesh.vertices.col(v));
    in_image[v] = in_camera[v].z() > 1e-6 ? ProjectToImage(camera.intrinsics, in_camera[v]) : Eigen::Vector2d(-1e9, -1e9);
  }

  if (!options.face_colors_bgr.empty() && options.face_colors_bgr.size() != mesh.faces.size()) {
    throw std::invalid_argument("RenderMesh: face_colors_bgr must have one colour per face");
  }
  auto draw_triangle = [&](int a, int b, int c, const cv::Vec3f& base) {
    if (in_camera[a].z() <= 1e-6 || in_camera[b].z() <= 1e-6 || in_camera[c].z() <= 1e-6) return;
    const Eigen::Vector2d& pa = in_image[a];
    const Eigen::Vector2d& pb = in_image[b];
    const Eigen::Vector2d& pc = in_image[c];
    const double area = (pb - pa).x() * (pc - pa).y() - (pb - pa).y() * (pc - pa).x();
    if (std::abs(area) < 1e-12) return;
    cv::Vec3b color;
    if (!mask_only) {
      // Lambert shading by the face normal, light from the camera; both sides lit.
      const Eigen::Vector3d normal = (in_camera[b] - in_camera[a]).cross(in_camera[c] - in_camera[a]).normalized();
      const Eigen::Vector3d centre = (in_camera[a] + in_camera[b] + in_camera[c]).normalized();
      const double shade = options.ambient + (1 - options.ambient) * std::abs(normal.dot(centre));
      color = cv::Vec3b(cv::saturate_cast<uchar>(base[0] * shade), cv::saturate_cast<uchar>(base[1] * shade),
                        cv::saturate_cast<uchar>(base[2] * shade));
    }
    const int x_min = std::max(0, static_cast<int>(std::ceil(std::min({pa.x(), pb.x(), pc.x()}))));
    const int x_max = std::min(width - 1, static_cast<int>(std::floor(std::max({pa.x(), pb.x(), pc.x()}))));
    const int y_min = std::max(0, static_cast<int>(std::ceil(std::min({pa.y(), pb.y(), pc.y()}))));
    const int y_max = std::min(height - 1, static_cast<int>(std::floor(std::max({pa.y(), pb.y(), pc.y()}))));
    for (int y = y_min; y <= y_max; ++y) {
      float* depth_row = mask_only ? nullptr : depth_m->ptr<float>(y);
      cv::Vec3b* image_row = mask_only ? nullptr : image->ptr<cv::Vec3b>(y);
      uchar* mask_row = mask != nullptr ? mask->ptr<uchar>(y) : nullptr;
      for (int x = x_min; x <= x_max; ++x) {
        // Barycentric coordinates of the pixel centre.
        const double w_a = ((pb.x() - x) * (pc.y() - y) - (pb.y() - y) * (pc.x() - x)) / area;
        const double w_b = ((pc.x() - x) * (pa.y() - y) - (pc.y() - y) * (pa.x() - x)) / area;
        const double w_c = 1 - w_a - w_b;
        if (w_a < 0 || w_b < 0 || w_c < 0) continue;
        if (mask_only) {
          // Covered by any triangle in front of the camera: what the depth test leaves set too.
          mask_row[x] = 255;
          continue;
        }
        const float depth = static_cast<float>(w_a * in_camera[a].z() + w_b * in_camera[b].z() + w_c * in_camera[c].z());
        if (depth >= depth_row[x]) continue;
        depth_row[x] = depth;
        image_row[x] = color;
        if (mask_row != nullptr) mask_row[x] = 255;
      }
    }
  };
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const std::vector<int>& face = mesh.faces[f];
    const cv::Vec3f& base = options.face_colors_bgr.empty() ? options.color_bgr : options.face_colors_bgr[f];
    for (size_t k = 1; k + 1 < face.size(); ++k) draw_triangle(face[0], face[k], face[k + 1], base);
  }
}

cv::Mat RenderSideViews(const std::vector<Mesh>& meshes, const std::vector<std::string>& labels, int tile_px) {
  if (meshes.empty() || tile_px < 32) throw std::invalid_argument("RenderSideViews: no meshes or tiny tiles");
  // One scale for all: the tallest extent plus a margin, the floor 5% above the bottom.
  double top_m = 0.1;
  double half_width_m = 0.3;
  for (const Mesh& mesh : meshes) {
    top_m = std::max(top_m, mesh.vertices.row(2).maxCoeff());
    const double centre = 0.5 * (mesh.vertices.row(1).maxCoeff() + mesh.vertices.row(1).minCoeff());
    half_width_m = std::max(half_width_m, (mesh.vertices.row(1).array() - centre).abs().maxCoeff());
  }
  const int width_px = tile_px * 3 / 4;
  const double metres_per_px = std::max(1.15 * top_m / tile_px, 2.3 * half_width_m / width_px);
  const double distance_m = 20.0;
  std::vector<cv::Mat> tiles;
  for (const Mesh& mesh : meshes) {
    Camera camera;
    camera.intrinsics.fx = camera.intrinsics.fy = distance_m / metres_per_px;
    camera.intrinsics.cx = 0.5 * (width_px - 1);
    camera.intrinsics.cy = tile_px * 0.95;  // the floor's row
    camera.intrinsics.width_px = width_px;
    camera.intrinsics.height_px = tile_px;
    // Looking along −x from +x: camera x = world y, camera y = world −z, camera z = world −x.
    Eigen::Matrix3d cam_from_world;
    cam_from_world << 0, 1, 0, 0, 0, -1, -1, 0, 0;
    const double centre_y = 0.5 * (mesh.vertices.row(1).maxCoeff() + mesh.vertices.row(1).minCoeff());
    const Eigen::Vector3d eye(distance_m, centre_y, 0.0);
    camera.cam_from_world = RigidTransformd::FromMatrix(cam_from_world, -(cam_from_world * eye));
    cv::Mat tile(tile_px, width_px, CV_8UC3, cv::Scalar(60, 60, 60));
    cv::Mat depth;
    RenderMesh(mesh, camera, MeshRenderOptions{}, &tile, &depth, nullptr);
    const int floor_row = static_cast<int>(std::lround(camera.intrinsics.cy));
    cv::line(tile, cv::Point(0, floor_row), cv::Point(width_px - 1, floor_row), cv::Scalar(80, 80, 230), 1);
    tiles.push_back(tile);
  }
  return TileImages(tiles, static_cast<int>(tiles.size()), labels);
}

}  // namespace mocap
