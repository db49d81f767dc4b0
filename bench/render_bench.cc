// Rendering speed for synthetic sequences: the shipped default body (13,380 vertices, 26,756
// triangles) walking, seen by the Pose2Sim rig scaled to 544×960; one frame is all 4 cameras.
// Target: a 4-camera frame in ≤ 50 ms.
//
// Run: build/bench/render_bench --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <filesystem>

#include <benchmark/benchmark.h>

#include "bench/bench_scene.h"
#include "capture/mask_noise.h"
#include "capture/mesh_render.h"
#include "core/parallel.h"

namespace mocap {
namespace {

// Colour, depth and mask of all cameras (state.range(1) 1: the mask alone, as the tracker's IoU
// check draws it); state.range(0) threads over cameras.
void BM_RenderFourCameras(benchmark::State& state) {
  const Scene& scene = TheScene();
  const int threads = static_cast<int>(state.range(0));
  const bool mask_only = state.range(1) != 0;
  const int cameras = static_cast<int>(scene.rig.cameras.size());
  size_t frame = 0;
  for (auto _ : state) {
    const Mesh& mesh = scene.meshes[frame++ % scene.meshes.size()];
    ParallelFor(cameras, threads, [&](int c) {
      cv::Mat image, depth, mask;
      RenderMesh(mesh, scene.rig.cameras[c], scene.look, mask_only ? nullptr : &image, mask_only ? nullptr : &depth, &mask);
      benchmark::DoNotOptimize(mask.data);
    });
  }
  state.SetLabel(std::to_string(cameras) + " cameras " + std::to_string(scene.rig.cameras[0].intrinsics.width_px) + "x" +
                 std::to_string(scene.rig.cameras[0].intrinsics.height_px) + (mask_only ? ", mask only" : ""));
}
BENCHMARK(BM_RenderFourCameras)
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({1, 1})
    ->Args({2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Mask noise at level 2 on one 544×960 mask.
void BM_MaskNoiseLevel2(benchmark::State& state) {
  const Scene& scene = TheScene();
  cv::Mat image, depth, mask;
  RenderMesh(scene.meshes[0], scene.rig.cameras[0], scene.look, &image, &depth, &mask);
  uint64_t seed = 0;
  for (auto _ : state) {
    cv::Mat noisy = CorruptMask(mask, cv::Mat(), MaskNoiseOptions::FromLevel(2), seed++);
    benchmark::DoNotOptimize(noisy.data);
  }
}
BENCHMARK(BM_MaskNoiseLevel2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mocap

BENCHMARK_MAIN();
