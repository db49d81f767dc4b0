// Silhouette speed: the default body rendered over generated background plates (sensor noise
// added) for the 4 cameras of the Pose2Sim rig at 544×960; each camera's background model is its
// plate. One frame is all 4 cameras: the colour test, clean-up, the agreement between cameras
// (visual hull, 4 cm voxels), and the inside/outside
// distance transforms at the tracker's working size (half). Target: ≤ 10 ms a frame on 2 cores.
//
// Run: build/bench/silhouette_bench --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include "bench/bench_scene.h"
#include "capture/silhouette.h"
#include "capture/visual_hull.h"
#include "core/parallel.h"

namespace mocap {
namespace {

struct SilhouetteScene {
  std::vector<BackgroundModel> backgrounds;
  std::vector<cv::Mat> regions;
  std::vector<cv::Rect> boxes;  // bounding boxes of the regions
  std::vector<std::vector<cv::Mat>> frames;  // [frame][camera]
  SilhouetteOptions options;
  std::unique_ptr<VisualHullFilter> hull;
};

const SilhouetteScene& TheSilhouetteScene() {
  static const SilhouetteScene the_scene = [] {
    const Scene& scene = TheScene();
    SilhouetteScene silhouettes;
    silhouettes.options.max_hole_fraction = 0.0001;
    const Eigen::Vector3d focus = RigFocus(scene.rig);
    cv::RNG rng(1);
    for (size_t c = 0; c < scene.rig.cameras.size(); ++c) {
      const Camera& camera = scene.rig.cameras[c];
      const cv::Mat plate = GenerateBackground(camera, c + 1);
      silhouettes.backgrounds.push_back(BackgroundFromPlate(plate, plate.size(), 4.0));
      silhouettes.regions.push_back(PersonRegion(camera, focus, Eigen::Vector3d::UnitZ(), 1.3, 1.4, 1.0));
      silhouettes.boxes.push_back(cv::boundingRect(silhouettes.regions.back()));
    }
    silhouettes.hull = std::make_unique<VisualHullFilter>(scene.rig.cameras, focus, Eigen::Vector3d::UnitZ(),
                                                          VisualHullOptions{0.04, 1.3, 1.4, 1, 3});
    for (const Mesh& mesh : scene.meshes) {
      std::vector<cv::Mat> views;
      for (size_t c = 0; c < scene.rig.cameras.size(); ++c) {
        cv::Mat image, depth, mask;
        RenderMesh(mesh, scene.rig.cameras[c], scene.look, &image, &depth, &mask);
        cv::Mat frame = silhouettes.backgrounds[c].colour.clone();
        image.copyTo(frame, mask);
        cv::Mat noise(frame.size(), CV_16SC3);
        rng.fill(noise, cv::RNG::NORMAL, 0, 2);
        cv::Mat noisy;
        cv::add(frame, noise, noisy, cv::noArray(), CV_8UC3);
        views.push_back(noisy);
      }
      silhouettes.frames.push_back(std::move(views));
    }
    return silhouettes;
  }();
  return the_scene;
}

void BM_ForegroundMask(benchmark::State& state) {
  const SilhouetteScene& scene = TheSilhouetteScene();
  for (auto _ : state) {
    cv::Mat mask = ForegroundMask(scene.frames[0][0], scene.backgrounds[0], scene.options, scene.boxes[0]);
    benchmark::DoNotOptimize(mask.data);
  }
}
BENCHMARK(BM_ForegroundMask)->Unit(benchmark::kMillisecond);

void BM_CleanSilhouette(benchmark::State& state) {
  const SilhouetteScene& scene = TheSilhouetteScene();
  const cv::Mat raw = ForegroundMask(scene.frames[0][0], scene.backgrounds[0], scene.options, scene.boxes[0]);
  for (auto _ : state) {
    cv::Mat mask = CleanSilhouette(raw, scene.regions[0], scene.options);
    benchmark::DoNotOptimize(mask.data);
  }
}
BENCHMARK(BM_CleanSilhouette)->Unit(benchmark::kMillisecond);

void BM_DistanceTransformsHalfSize(benchmark::State& state) {
  const SilhouetteScene& scene = TheSilhouetteScene();
  const cv::Mat mask = CleanSilhouette(ForegroundMask(scene.frames[0][0], scene.backgrounds[0], scene.options, scene.boxes[0]),
                                       scene.regions[0], scene.options);
  for (auto _ : state) {
    cv::Mat small;
    cv::resize(mask, small, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    SilhouetteDistances distances = DistanceTransforms(small);
    benchmark::DoNotOptimize(distances.outside_px.data);
  }
}
BENCHMARK(BM_DistanceTransformsHalfSize)->Unit(benchmark::kMillisecond);

// The agreement check over the 4 cameras' masks.
void BM_VisualHullFourCameras(benchmark::State& state) {
  const SilhouetteScene& scene = TheSilhouetteScene();
  std::vector<cv::Mat> masks;
  for (size_t c = 0; c < scene.backgrounds.size(); ++c) {
    masks.push_back(CleanSilhouette(ForegroundMask(scene.frames[0][c], scene.backgrounds[c], scene.options, scene.boxes[c]),
                                    scene.regions[c], scene.options));
  }
  for (auto _ : state) {
    std::vector<cv::Mat> cut = scene.hull->Apply(masks);
    benchmark::DoNotOptimize(cut[0].data);
  }
}
BENCHMARK(BM_VisualHullFourCameras)->Unit(benchmark::kMillisecond);

// The whole per-frame silhouette stage (colour test, clean-up, agreement, distance transforms); state.range(0) threads over cameras.
void BM_SilhouettesFourCameras(benchmark::State& state) {
  const SilhouetteScene& scene = TheSilhouetteScene();
  const int threads = static_cast<int>(state.range(0));
  const int cameras = static_cast<int>(scene.backgrounds.size());
  size_t frame = 0;
  for (auto _ : state) {
    const std::vector<cv::Mat>& views = scene.frames[frame++ % scene.frames.size()];
    std::vector<cv::Mat> masks(cameras);
    ParallelFor(cameras, threads, [&](int c) {
      masks[c] = CleanSilhouette(ForegroundMask(views[c], scene.backgrounds[c], scene.options, scene.boxes[c]),
                                 scene.regions[c], scene.options);
    });
    masks = scene.hull->Apply(masks);
    ParallelFor(cameras, threads, [&](int c) {
      cv::Mat small;
      cv::resize(masks[c], small, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      SilhouetteDistances distances = DistanceTransforms(small);
      benchmark::DoNotOptimize(distances.inside_px.data);
    });
  }
  state.SetLabel("4 cameras 544x960");
}
BENCHMARK(BM_SilhouettesFourCameras)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mocap

BENCHMARK_MAIN();
