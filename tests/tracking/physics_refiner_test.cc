#include "tracking/physics_refiner.h"

#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "model/retarget.h"
#include "tests/tracking/physics_test_body.h"

namespace mocap {
namespace {

using testing::DefaultModel;
using testing::FreeBody;
using testing::FreeRig;
using testing::kSource;

constexpr double kFps = 30;

// World positions of every bone head, 3 x bones.
Eigen::Matrix3Xd Heads(const Eigen::VectorXd& q) {
  std::vector<RigidTransformd> world_from_bone(FreeBody().links.size());
  BodyTransforms(FreeBody(), q.data(), world_from_bone.data());
  Eigen::Matrix3Xd heads(3, static_cast<Eigen::Index>(world_from_bone.size()));
  for (size_t b = 0; b < world_from_bone.size(); ++b) heads.col(static_cast<Eigen::Index>(b)) = world_from_bone[b].translation;
  return heads;
}

struct TrajectoryScore {
  double joint_error_mm = 0;  // mean distance of the heads from the truth's
  double jitter_m_s3 = 0;     // mean |third difference| of the heads, per s³
};

TrajectoryScore Score(const std::vector<Eigen::VectorXd>& q, const std::vector<Eigen::VectorXd>& truth) {
  TrajectoryScore score;
  std::vector<Eigen::Matrix3Xd> heads;
  for (size_t t = 0; t < q.size(); ++t) {
    heads.push_back(Heads(q[t]));
    score.joint_error_mm += 1000 * (heads.back() - Heads(truth[t])).colwise().norm().mean() / static_cast<double>(q.size());
  }
  for (size_t t = 3; t < heads.size(); ++t) {
    const Eigen::Matrix3Xd third = heads[t] - 3 * heads[t - 1] + 3 * heads[t - 2] - heads[t - 3];
    score.jitter_m_s3 += third.colwise().norm().mean() * kFps * kFps * kFps / static_cast<double>(heads.size() - 3);
  }
  return score;
}

// A walk with noise on every coordinate, as a tracker's fits have it: refined, the motion is
// smoother by far and no further from the truth; every frame comes out once, in order.
TEST(PhysicsRefinerTest, SmoothsANoisyWalkWithoutLeavingIt) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  const RetargetedClip clip = RetargetClipFile((kSource / "data" / "motion" / "cmu" / "12_03_walk.bvh").string(), model, shape, kFps);
  std::vector<Eigen::VectorXd> truth, noisy;
  std::mt19937 random(5);
  std::normal_distribution<double> rotation(0, 0.03), translation(0, 0.005);
  for (size_t t = 10; t < 30; ++t) {
    truth.push_back(FreeRig().FromPose(clip.poses[t]));
    Eigen::VectorXd q = truth.back();
    for (Eigen::Index i = 0; i < q.size(); ++i) q[i] += i < 3 ? translation(random) : rotation(random);
    noisy.push_back(q);
  }
  // The shipped settings.
  const PhysicsOptions options = ReadPhysicsOptions(kSource / "configs" / "physics.json");
  PhysicsRefiner refiner(FreeBody(), ContactCandidates(model, shape, true), options, Eigen::Vector3d::UnitZ(), kFps);
  std::vector<Eigen::VectorXd> refined;
  std::vector<int> order;
  int with_contacts = 0;
  std::vector<std::vector<bool>> active;
  const auto keep = [&](const std::vector<RefinedFrame>& frames) {
    for (const RefinedFrame& frame : frames) {
      order.push_back(frame.frame);
      refined.push_back(frame.parameters);
      with_contacts += frame.contacts.has_value();
      active.push_back(frame.contacts ? frame.contacts->active : std::vector<bool>{});
    }
  };
  for (size_t t = 0; t < noisy.size(); ++t) {
    const std::vector<RefinedFrame> out = refiner.Push(static_cast<int>(t), noisy[t]);
    // A frame leaves as the window fills: window_frames − 1 frames after its fit went in.
    const int lag = refiner.LagFrames();
    ASSERT_EQ(lag, options.refine.window_frames - 1);
    if (static_cast<int>(t) < lag) {
      EXPECT_TRUE(out.empty()) << t;
    } else {
      ASSERT_EQ(out.size(), 1u) << t;
      EXPECT_EQ(out.front().frame, static_cast<int>(t) - lag);
    }
    keep(out);
  }
  keep(refiner.Flush());
  ASSERT_EQ(order.size(), noisy.size());
  for (size_t t = 0; t < order.size(); ++t) EXPECT_EQ(order[t], static_cast<int>(t));
  // All but the run's first (a window of 6 does not reach the first full span, 7 frames, from
  // it). Within 3 frames of the end, the contacts are those of the last frame whose span fits
  // (frame 16 for frames 17 to 19); near the start, frames 1 and 2 take frame 3's as estimated
  // when they leave (frames 4-6 still in the window).
  EXPECT_EQ(with_contacts, static_cast<int>(noisy.size()) - 1);
  const int last = static_cast<int>(noisy.size()) - 1, reach = options.contacts.difference_frames;
  ASSERT_EQ(reach, 3);
  for (int t = last - reach + 1; t <= last; ++t) EXPECT_EQ(active[t], active[last - reach]) << t;

  const TrajectoryScore before = Score(noisy, truth), after = Score(refined, truth), exact = Score(truth, truth);
  std::printf("noisy walk: joints %.1f mm off, jitter %.0f m/s3; refined: %.1f mm, %.0f m/s3; truth's jitter %.0f m/s3\n",
              before.joint_error_mm, before.jitter_m_s3, after.joint_error_mm, after.jitter_m_s3, exact.jitter_m_s3);
  // Measured 2026-12-16 with the shipped settings (window 6, joint sigma 3 cm, torque
  // smoothness 10, the Cauchy loss 0.8 per row group, 2 iterations), feet stood flat by the
  // retargeting: jitter over the truth's 3156 -> 736 m/s3, joints 28.4 -> 19.4 mm off (joint
  // sigma 4 cm: 552 m/s3, 19.5 mm; 2026-12-15, before the feet: 3147 -> 551 m/s3, 20.0 mm; one loss on each frame's rows: 736 m/s3, 20.4 mm; window 5, no torque
  // smoothness, 3 iterations: 638 m/s3, 23.0 mm).
  EXPECT_LT(after.jitter_m_s3 - exact.jitter_m_s3, 0.6 * (before.jitter_m_s3 - exact.jitter_m_s3));
  EXPECT_LT(after.joint_error_mm, before.joint_error_mm + 2.0);
}

}  // namespace
}  // namespace mocap
