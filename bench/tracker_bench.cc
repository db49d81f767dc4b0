// Speed of one frame's pose fit, the tracker's inner loop: the shipped default body walking seen
// by the Pose2Sim rig at the working size (544×960, 4 cameras), configs/tracker.json's settings.
//   BM_PointsAndJacobian   — the sampled model points and their 3P x n Jacobian;
//   BM_SilhouetteCost/F/T  — one evaluation of the silhouette block with its Jacobian, in the
//                            rows form (F = 0) and the normal form (F = 1), on T threads (the
//                            normal form splits its work over the shared worker pool);
//   BM_PoseFit/T/L         — a whole frame's fit (every correspondence round) on T threads,
//                            with Ceres' bounds line search on (L = 1) or off (the default),
//                            from a pose a thirtieth of a second back (a tenth of the way to the
//                            benchmark frame before, in rig parameters);
//   BM_ViewFromMask/S      — one camera's view made from its full-size mask (1088×1920): S = 0
//                            the whole of it (PNG decode, halving, distance transform, contour
//                            samples), S = 1 the decode alone, S = 2 the SilhouetteView alone.
// The tracker's after-window rate on the real recording (mocap track prints it) is the figure
// this decomposes.
//
// Run: build/bench/tracker_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <filesystem>
#include <cstdio>
#include <memory>

#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/bench_scene.h"
#include "model/pose_io.h"
#include "model/rig.h"
#include "tracking/pose_fitter.h"
#include "tracking/silhouette_terms.h"
#include "tracking/tracker_options.h"

namespace mocap {
namespace {

// One frame of the scene ready to fit: its silhouettes and the rig parameters of it and of the
// frame before.
struct FitScene {
  Rig rig;
  TrackerOptions options;
  std::unique_ptr<PoseFitter> fitter;
  std::vector<SilhouetteView> views;
  std::vector<const SilhouetteView*> pointers;
  Eigen::VectorXd truth, start;
};

const FitScene& TheFitScene() {
  static const FitScene& the_scene = *[] {
    const Scene& scene = TheScene();
    const std::filesystem::path configs(MOCAP_CONFIG_DIR);
    auto fit = new FitScene{Rig(scene.model, ReadRigConfig(configs / "rigs" / "cmu_mb.json")),
                            ReadTrackerOptions(configs / "tracker.json"), nullptr, {}, {}, {}, {}};
    fit->fitter = std::make_unique<PoseFitter>(scene.model, fit->rig, BodyShape::Mean(scene.model), fit->options);
    const size_t frame = scene.meshes.size() / 2;  // mid-walk, in view of every camera
    fit->views.reserve(scene.rig.cameras.size());
    for (const Camera& camera : scene.rig.cameras) {
      cv::Mat image, depth, mask;
      RenderMesh(scene.meshes[frame], camera, scene.look, &image, &depth, &mask);
      fit->views.emplace_back(camera, mask, fit->options.contour_samples);
    }
    for (const SilhouetteView& view : fit->views) fit->pointers.push_back(&view);
    fit->truth = fit->rig.FromPose(scene.poses[frame]);
    // A thirtieth of a second back: a tenth of the way to the benchmark frame before.
    fit->start = fit->truth + 0.1 * (fit->rig.FromPose(scene.poses[frame - 1]) - fit->truth);
    return fit;
  }();
  return the_scene;
}

void BM_PointsAndJacobian(benchmark::State& state) {
  const FitScene& scene = TheFitScene();
  Eigen::Matrix3Xd points;
  Eigen::MatrixXd jacobian;
  for (auto _ : state) {
    scene.fitter->PointsAndJacobian(scene.start.data(), &points, &jacobian);
    benchmark::DoNotOptimize(jacobian.data());
  }
  state.SetLabel(std::to_string(points.cols()) + " points, " + std::to_string(jacobian.cols()) + " parameters");
}
BENCHMARK(BM_PointsAndJacobian)->Unit(benchmark::kMillisecond);

void BM_SilhouetteCost(benchmark::State& state) {
  const FitScene& scene = TheFitScene();
  const SilhouetteForm form = state.range(0) == 0 ? SilhouetteForm::kRows : SilhouetteForm::kNormal;
  TrackerOptions options = scene.options;
  options.threads = static_cast<int>(state.range(1));
  Eigen::Matrix3Xd normals;
  const Eigen::Matrix3Xd points = scene.fitter->ModelPoints(scene.start, &normals);
  const PoseFitter& fitter = *scene.fitter;
  const std::unique_ptr<ceres::CostFunction> cost(MakeSilhouetteCost(
      [&fitter](const double* p, Eigen::Matrix3Xd* out, Eigen::MatrixXd* jacobian) { fitter.PointsAndJacobian(p, out, jacobian); },
      {static_cast<int>(scene.start.size())}, scene.pointers, points, normals, options, options.coverage_loss_px, form));
  std::vector<double> residuals(cost->num_residuals());
  std::vector<double> jacobian(residuals.size() * scene.start.size());
  const double* parameters[] = {scene.start.data()};
  double* jacobians[] = {jacobian.data()};
  for (auto _ : state) {
    cost->Evaluate(parameters, residuals.data(), jacobians);
    benchmark::DoNotOptimize(jacobian.data());
  }
  state.SetLabel(std::to_string(cost->num_residuals()) + " rows");
}
BENCHMARK(BM_SilhouetteCost)->Args({0, 1})->Args({1, 1})->Args({1, 2})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_PoseFit(benchmark::State& state) {
  const FitScene& scene = TheFitScene();
  TrackerOptions options = scene.options;
  options.threads = static_cast<int>(state.range(0));
  options.bounds_line_search = state.range(1) != 0;
  const PoseFitter fitter(TheScene().model, scene.rig, BodyShape::Mean(TheScene().model), options);
  PoseFitResult result;
  for (auto _ : state) {
    result = fitter.Fit(scene.pointers, scene.start, scene.start, 1.0, options.max_iterations);
    benchmark::DoNotOptimize(result.parameters.data());
  }
  // How close the fit came, to read beside its speed: its final cost and the mean joint error.
  const Eigen::Matrix3Xd fitted = JointPositions(TheScene().model, BodyShape::Mean(TheScene().model), scene.rig.ToPose(result.parameters));
  const Eigen::Matrix3Xd truth = JointPositions(TheScene().model, BodyShape::Mean(TheScene().model), scene.rig.ToPose(scene.truth));
  char label[160];
  std::snprintf(label, sizeof label, "%d iterations, cost %.4g, joint error mean %.1f mm", result.iterations, result.cost,
                1000 * (fitted - truth).colwise().norm().mean());
  state.SetLabel(label);
}
BENCHMARK(BM_PoseFit)->Args({1, 0})->Args({2, 0})->Args({1, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ViewFromMask(benchmark::State& state) {
  const FitScene& scene = TheFitScene();
  const Camera& small = scene.views[0].GetCamera();
  cv::Mat full_mask;
  cv::resize(scene.views[0].Mask(), full_mask, cv::Size(), 2, 2, cv::INTER_NEAREST);
  std::vector<uchar> png;
  cv::imencode(".png", full_mask, png);  // 8-bit, as DESIGN.md has masks
  const int stage = static_cast<int>(state.range(0));
  for (auto _ : state) {
    if (stage == 2) {
      const SilhouetteView view(small, scene.views[0].Mask(), scene.options.contour_samples);
      benchmark::DoNotOptimize(&view);
      continue;
    }
    cv::Mat mask = cv::imdecode(png, cv::IMREAD_GRAYSCALE);
    if (stage == 1) {
      benchmark::DoNotOptimize(mask.data);
      continue;
    }
    cv::resize(mask, mask, scene.views[0].Mask().size(), 0, 0, cv::INTER_AREA);
    const SilhouetteView view(small, mask, scene.options.contour_samples);
    benchmark::DoNotOptimize(&view);
  }
  state.SetLabel(std::to_string(full_mask.cols) + "x" + std::to_string(full_mask.rows) + ", PNG " +
                 std::to_string(png.size() / 1024) + " KiB");
}
BENCHMARK(BM_ViewFromMask)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mocap

BENCHMARK_MAIN();
