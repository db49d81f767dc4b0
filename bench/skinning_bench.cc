// Mesh reconstruction speed of the body model at the MakeHuman body's size (13,380 vertices,
// 31 bones, 10 shape components, up to 8 weights per vertex): full (template from ℓ and β,
// then skinning) and pose-only (fixed template), in float and double mesh arithmetic, on one
// thread. The seed reports 1.82 ms full and 1.17 ms pose-only.
//
// Run: build/bench/skinning_bench --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <random>

#include <benchmark/benchmark.h>

#include "model/body_state.h"
#include "model/synthetic_body.h"

namespace mocap {
namespace {

const BodyModel& MakeHumanSizedModel() {
  static const BodyModel model = [] {
    SyntheticBodyOptions options;
    options.vertices_per_ring = 20;
    options.num_rings = 669;  // 20 x 669 = 13,380 vertices
    options.max_weights_per_vertex = 8;
    options.num_shape_components = 10;
    options.weight_falloff_m = 0.08;  // wide falloff: most vertices carry several weights
    return MakeSyntheticBody(options);
  }();
  return model;
}

// A random pose and subject, different at every call so nothing is cached between iterations.
struct RandomBody {
  std::mt19937 random{7};
  std::normal_distribution<double> normal{0.0, 1.0};

  Pose NextPose(const BodyModel& model) {
    Pose pose = Pose::Rest(model);
    pose.root_translation_m = Eigen::Vector3d(normal(random), normal(random), 1.0);
    pose.root_rotation_rad = 0.5 * Eigen::Vector3d(normal(random), normal(random), normal(random));
    for (int bone = 0; bone < model.NumBones(); ++bone) {
      for (int axis = 0; axis < 3; ++axis) pose.bone_rotations_rad(axis, bone) = 0.3 * normal(random);
    }
    return pose;
  }

  BodyShape NextShape(const BodyModel& model) {
    BodyShape shape = BodyShape::Mean(model);
    for (int bone = 0; bone < model.NumBones(); ++bone) {
      shape.bone_lengths_m[bone] *= 1.0 + 0.05 * normal(random);
    }
    for (int k = 0; k < model.NumShapeComponents(); ++k) shape.shape[k] = normal(random);
    return shape;
  }
};

void AddModelCounters(const BodyModel& model, benchmark::State& state) {
  state.counters["vertices"] = model.NumVertices();
  state.counters["weights_per_vertex"] = static_cast<double>(model.NumWeights()) / model.NumVertices();
  state.counters["model_MB"] = model.MemoryBytes() / 1e6;
}

template <typename Scalar>
void BM_FullReconstruction(benchmark::State& state) {
  const BodyModel& model = MakeHumanSizedModel();
  BodyState<Scalar> body(model);
  RandomBody random;
  // Shapes and poses drawn ahead so the loop times reconstruction only.
  std::vector<BodyShape> shapes;
  std::vector<Pose> poses;
  for (int i = 0; i < 64; ++i) {
    shapes.push_back(random.NextShape(model));
    poses.push_back(random.NextPose(model));
  }
  size_t i = 0;
  for (auto _ : state) {
    SetShape(model, shapes[i % 64], &body);
    SetPose(model, poses[i % 64], &body);
    benchmark::DoNotOptimize(body.posed_vertices.data());
    benchmark::ClobberMemory();
    ++i;
  }
  AddModelCounters(model, state);
}

template <typename Scalar>
void BM_PoseOnly(benchmark::State& state) {
  const BodyModel& model = MakeHumanSizedModel();
  BodyState<Scalar> body(model);
  RandomBody random;
  SetShape(model, random.NextShape(model), &body);
  std::vector<Pose> poses;
  for (int i = 0; i < 64; ++i) poses.push_back(random.NextPose(model));
  size_t i = 0;
  for (auto _ : state) {
    SetPose(model, poses[i % 64], &body);
    benchmark::DoNotOptimize(body.posed_vertices.data());
    benchmark::ClobberMemory();
    ++i;
  }
  AddModelCounters(model, state);
}

BENCHMARK_TEMPLATE(BM_FullReconstruction, float)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_PoseOnly, float)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_FullReconstruction, double)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_PoseOnly, double)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mocap

BENCHMARK_MAIN();
