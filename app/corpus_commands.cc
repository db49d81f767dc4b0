#include "app/corpus_commands.h"

#include <memory>

#include "capture/image_util.h"
#include "capture/mesh_render.h"
#include "core/error.h"
#include "core/log.h"
#include "model/scan_corpus.h"

namespace mocap::app {
namespace {

// A camera in front of a Y-up body facing +Z, framing the box [lo, hi] in a tile of size_px.
Camera FrontCamera(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int width_px, int height_px) {
  Camera camera;
  camera.name = "front";
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const double distance_m = 6.0;
  const double extent_m = std::max((hi - lo).y() / height_px, (hi - lo).x() / width_px) * 1.1;
  camera.intrinsics.fx = camera.intrinsics.fy = distance_m / extent_m;
  camera.intrinsics.cx = 0.5 * (width_px - 1);
  camera.intrinsics.cy = 0.5 * (height_px - 1);
  camera.intrinsics.width_px = width_px;
  camera.intrinsics.height_px = height_px;
  // Looking along −Z: camera x = world x, camera y = world −y.
  Eigen::Matrix3d cam_from_world_rotation;
  cam_from_world_rotation << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const Eigen::Vector3d eye = centre + Eigen::Vector3d(0, 0, distance_m);
  camera.cam_from_world = RigidTransformd::FromMatrix(cam_from_world_rotation, -(cam_from_world_rotation * eye));
  return camera;
}

}  // namespace

CommandRunner DefineScanSheet(CLI::App* command) {
  struct Options {
    std::string corpus;
    std::string out;
    int subjects = 4;
    int scans = 5;
    int tile_px = 220;
  };
  auto options = std::make_shared<Options>();
  command->add_option("CORPUS", options->corpus, "Corpus folder (index.json)")->required();
  command->add_option("--out", options->out, "PNG to write")->required();
  command->add_option("--subjects", options->subjects, "Rows: subjects with several scans first")
      ->capture_default_str();
  command->add_option("--scans", options->scans, "Columns: scans per subject")->capture_default_str();
  command->add_option("--tile", options->tile_px, "Tile height in pixels")->capture_default_str();
  command->footer("Renders the first scans of the first subjects, front view, into one PNG.\n"
                  "Example: mocap scan-sheet out/corpus --out docs/corpus_sheet.png");
  return [options]() {
    if (options->subjects < 1 || options->scans < 1 || options->tile_px < 32) {
      throw InputError("scan-sheet: --subjects and --scans must be >= 1, --tile >= 32");
    }
    const ScanCorpusIndex index = ReadScanCorpusIndex(options->corpus);
    std::vector<cv::Mat> tiles;
    std::vector<std::string> labels;
    const int width_px = options->tile_px * 3 / 4;
    for (int s = 0; s < std::min<int>(options->subjects, index.subjects.size()); ++s) {
      const auto& subject = index.subjects[s];
      for (int k = 0; k < options->scans; ++k) {
        cv::Mat tile(options->tile_px, width_px, CV_8UC3, cv::Scalar(60, 60, 60));
        if (k < static_cast<int>(subject.scans.size())) {
          const Mesh mesh = ReadMesh(subject.scans[k]);
          const Eigen::Vector3d lo = mesh.vertices.rowwise().minCoeff();
          const Eigen::Vector3d hi = mesh.vertices.rowwise().maxCoeff();
          cv::Mat depth;
          RenderMesh(mesh, FrontCamera(lo, hi, width_px, options->tile_px), MeshRenderOptions{}, &tile, &depth, nullptr);
          labels.push_back(subject.id + "/" + subject.scans[k].stem().string());
        } else {
          labels.emplace_back();
        }
        tiles.push_back(tile);
      }
    }
    WritePng(TileImages(tiles, options->scans, labels), options->out);
    spdlog::info("wrote {}", options->out);
    return kExitOk;
  };
}

}  // namespace mocap::app
