// A small software rasteriser: flat-shaded triangles with a z-buffer, seen through the
// project's camera model, into OpenCV images. Masks are exact coverage of the projected
// triangles (pixel centres inside a triangle), so they can serve as ground-truth silhouettes.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "model/mesh_io.h"

namespace mocap {

struct MeshRenderOptions {
  // Surface colour (BGR, 0..255) before shading.
  cv::Vec3f color_bgr = cv::Vec3f(170, 190, 220);
  // Per face colours (BGR) in the mesh's face order, overriding color_bgr; empty: none.
  std::vector<cv::Vec3f> face_colors_bgr;
  // Fraction of light that reaches faces turned away from the light.
  double ambient = 0.25;
  bool Check() const;  // logs each violated constraint and returns false
};

// Draws `mesh` (world coordinates, metres) as seen by `camera` into `image` (CV_8UC3, the
// camera's size; drawn over what it holds), keeping `depth_m` (CV_32F, +inf where empty; may be
// reused across meshes) and setting `mask` (CV_8U, 255 where covered) when not null. The light
// comes from the camera. Vertices are projected with distortion; triangles are filled linearly
// between their projected corners. With `image` and `depth_m` both null only `mask` is drawn
// (coverage, the same pixels; no shading or depth test): the tracker's IoU check needs no more.
void RenderMesh(const Mesh& mesh, const Camera& camera, const MeshRenderOptions& options, cv::Mat* image,
                cv::Mat* depth_m, cv::Mat* mask);

// A row of tiles (height `tile_px`), one per mesh, each mesh (world coordinates, Z up) seen
// from the side (from +x, looking along −x) with a shared scale and the floor z = 0 drawn.
cv::Mat RenderSideViews(const std::vector<Mesh>& meshes, const std::vector<std::string>& labels, int tile_px);

}  // namespace mocap
