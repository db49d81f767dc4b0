#include "tracking/contacts.h"

#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "capture/sequence_render.h"
#include "model/retarget.h"
#include "tests/tracking/physics_test_body.h"
#include "tracking/mjcf_export.h"

namespace mocap {
namespace {

using testing::DefaultBody;
using testing::DefaultModel;
using testing::DefaultRig;
using testing::kSource;

const Eigen::Vector3d kUp = Eigen::Vector3d::UnitZ();

ContactEstimator MakeEstimator(const ContactOptions& options, double fps, const ArticulatedBody& body = DefaultBody()) {
  return ContactEstimator(body, ContactCandidates(DefaultModel(), BodyShape::Mean(DefaultModel()), options.hands),
                          options, kUp, fps);
}

// The rest pose standing upright on its soles at height `height`.
Eigen::VectorXd Standing(double height) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(DefaultRig().NumParameters());
  q.segment<3>(3) = QuaternionToAxisAngle(Eigen::Quaterniond(UprightWorldFromModel(DefaultModel(), kUp)));
  q.head<3>() = Eigen::Vector3d(0.3, -0.1, height);
  return q;
}

TEST(ContactsTest, CandidatesSitOnTheSolesAndHands) {
  const std::vector<ContactCandidate> candidates = ContactCandidates(DefaultModel(), BodyShape::Mean(DefaultModel()), true);
  ASSERT_EQ(candidates.size(), 10u);
  const ContactEstimator estimator = MakeEstimator(ContactOptions(), 30);
  const std::vector<Eigen::Vector3d> points = estimator.CandidatePositions(Standing(1.0));
  double lowest = 1e9;
  for (const Eigen::Vector3d& point : points) lowest = std::min(lowest, point.z());
  for (size_t i = 0; i < candidates.size(); ++i) {
    const bool foot = candidates[i].part.find("Foot") != std::string::npos;
    if (foot) {
      EXPECT_LT(points[i].z() - lowest, 0.03) << candidates[i].name;  // on the sole
    } else {
      EXPECT_GT(points[i].z() - lowest, 0.5) << candidates[i].name;  // hands hang at the hips
    }
  }
  // Heel behind the toe tip: the body faces world −y in the upright rest pose.
  EXPECT_GT(points[0].y() - points[3].y(), 0.15);
}

TEST(ContactsTest, StandingBodyContactForcesCarryItsWeight) {
  ContactEstimator estimator = MakeEstimator(ContactOptions(), 30);
  // Stood on a platform 0.7 m above anything: no floor is assumed.
  const Eigen::VectorXd q = Standing(1.6);
  ContactFrame frame;
  for (int i = 0; i < 3; ++i) frame = estimator.Update(q, q, q);
  const double weight = DefaultBody().total_mass_kg * 9.81;
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& force : frame.forces_in_world) total += force;
  EXPECT_FALSE(frame.flight);
  EXPECT_TRUE(frame.parts["LeftFoot"]);
  EXPECT_TRUE(frame.parts["RightFoot"]);
  EXPECT_LT((total - weight * kUp).norm(), 0.01 * weight) << total.transpose();
  EXPECT_LT(frame.unexplained_share, 0.01);
  // Every force pushes up inside the friction pyramid.
  for (const Eigen::Vector3d& force : frame.forces_in_world) {
    EXPECT_GE(force.z(), -1e-9);
    EXPECT_LE(std::abs(force.x()), 0.8 * force.z() + 1e-9);
    EXPECT_LE(std::abs(force.y()), 0.8 * force.z() + 1e-9);
  }
}

TEST(ContactsTest, FallingBodyHasNoContact) {
  ContactEstimator estimator = MakeEstimator(ContactOptions(), 30);
  const double dt = 1.0 / 30;
  const Eigen::VectorXd q = Standing(1.0);
  for (int step = 0; step < 5; ++step) {
    auto at = [&](double t) {
      Eigen::VectorXd moved = q;
      moved[2] += 0.5 * -9.81 * t * t;  // dropped from rest: the soles barely move at first
      return moved;
    };
    const double t = step * dt;
    const ContactFrame frame = estimator.Update(at(t - dt), at(t), at(t + dt));
    EXPECT_TRUE(frame.flight) << step;
    for (bool active : frame.active) EXPECT_FALSE(active) << step;
    EXPECT_LT(frame.root_force_in_world.norm(), 1e-3 * DefaultBody().total_mass_kg * 9.81) << step;
  }
}

struct ClipScore {
  // Share of (frame, foot) pairs that agree, over the whole clip and over the benchmark's
  // window (scripts/make_benchmark.sh: 45 frames from frame 10 at 30 fps).
  double agreement = 0;
  double benchmark_agreement = 0;
  int frames = 0;
  // Flight phases: runs of at least 5 frames (0.17 s) in which the truth has neither foot down
  // (shorter gaps are the floor test's around toe-off, not flights: walking has none; the hop's
  // flight lasts 8-10 frames); found when some frame of the run has no foot
  // contact in ours either.
  int truth_flights = 0;
  int found_flights = 0;
  int flight_frames = 0;        // frames in those runs
  int flight_frames_found = 0;  // of which ours has no foot contact
  std::string timeline;  // per frame: truth then ours, "L", "R", "B" (both) or "." (none)
};

// Contacts of a CMU clip retargeted onto the mean subject (as `mocap render` poses it), against
// the ground truth `mocap render` writes for it (floor contacts, tracking/evaluation.cc scores
// them per frame and foot). With `noisy`, every coordinate gets Gaussian noise first (5 mm on the
// root's translation, 0.03 rad on each rotation parameter), as a tracker's fits have it.
ClipScore ScoreClip(const std::string& clip, double fps, const ContactOptions& options, bool noisy = false) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  const RetargetedClip retargeted =
      RetargetClipFile((kSource / "data" / "motion" / "cmu" / clip).string(), model, shape, fps);
  SequenceRenderOptions render;
  render.fps = fps;
  render.foot_floor_m = {retargeted.feet.left.floor_m, retargeted.feet.right.floor_m};
  const std::vector<std::map<std::string, bool>> truth = FloorFootContacts(model, shape, retargeted.poses, render);
  std::vector<Eigen::VectorXd> q;
  // The tracker's rig cannot hold every retargeted pose (fixed hip offsets, limits), so the
  // clip runs on a rig of unlimited ball joints that holds them exactly.
  for (const Pose& pose : retargeted.poses) q.push_back(testing::FreeRig().FromPose(pose));
  if (noisy) {
    std::mt19937 random(11);
    std::normal_distribution<double> translation(0, 0.005), rotation(0, 0.03);
    for (Eigen::VectorXd& coordinates : q) {
      for (Eigen::Index i = 0; i < coordinates.size(); ++i) coordinates[i] += i < 3 ? translation(random) : rotation(random);
    }
  }
  ContactEstimator estimator = MakeEstimator(options, fps, testing::FreeBody());
  ClipScore score;
  int agree = 0, compared = 0, benchmark_agree = 0, benchmark_compared = 0;
  std::vector<bool> truth_none(q.size(), false), ours_none(q.size(), false);
  auto letter = [](bool left, bool right) { return left ? (right ? 'B' : 'L') : (right ? 'R' : '.'); };
  for (size_t f = 1; f + 1 < q.size(); ++f) {
    const ContactFrame frame = estimator.UpdateWithin(q, static_cast<int>(f));
    const bool benchmark = f >= 10 && f < 55;
    for (const char* foot : {"LeftFoot", "RightFoot"}) {
      const bool same = truth[f].at(foot) == frame.parts.at(foot);
      agree += same, ++compared;
      if (benchmark) benchmark_agree += same, ++benchmark_compared;
    }
    truth_none[f] = !truth[f].at("LeftFoot") && !truth[f].at("RightFoot");
    ours_none[f] = !frame.parts.at("LeftFoot") && !frame.parts.at("RightFoot");
    score.timeline += letter(truth[f].at("LeftFoot"), truth[f].at("RightFoot"));
    score.timeline += letter(frame.parts.at("LeftFoot"), frame.parts.at("RightFoot"));
    score.timeline += ' ';
  }
  for (size_t begin = 1; begin + 1 < q.size();) {
    size_t end = begin;
    while (end + 1 < q.size() && truth_none[end]) ++end;
    if (end - begin >= 5) {
      ++score.truth_flights;
      int found = 0;
      for (size_t f = begin; f < end; ++f) found += ours_none[f];
      score.found_flights += found > 0;
      score.flight_frames += static_cast<int>(end - begin);
      score.flight_frames_found += found;
    }
    begin = end + 1;
  }
  score.benchmark_agreement = static_cast<double>(benchmark_agree) / benchmark_compared;
  score.frames = static_cast<int>(q.size()) - 2;
  score.agreement = static_cast<double>(agree) / compared;
  return score;
}

TEST(ContactsTest, GroundTruthMotionsContactsAndHopFlights) {
  const ContactOptions options;
  for (const char* clip : {"12_03_walk.bvh", "131_01_start_walk_stop.bvh", "131_03_start_hop_stop.bvh"}) {
    const ClipScore score = ScoreClip(clip, 30, options);
    std::printf("%-28s %3d frames: contacts agree on %.1f %% of frame-feet (benchmark window %.1f %%); "
                "flight phases found %d of %d (%d of %d frames)\n",
                clip, score.frames, 100 * score.agreement, 100 * score.benchmark_agreement, score.found_flights,
                score.truth_flights, score.flight_frames_found, score.flight_frames);
    if (std::getenv("MOCAP_CONTACT_TIMELINE") != nullptr) std::printf("%s\n", score.timeline.c_str());
    // Measured 95.0, 89.9 and 95.1 % over the clips (96.7, 96.7 and 91.1 % in the benchmark's
    // windows), differenced over three frames either side (clean motion needs no smoothing;
    // NoisyMotionNeedsDifferencesOverSeveralFrames is why three). Before the retargeting stood
    // the feet flat and the truth measured each foot from where it stands (the walk's left foot
    // stands 2 cm above the right), the walk agreed on 88.9 % (82.2 % in the window). The misses
    // left are the few frames around each lift-off and landing where the truth's floor test
    // (lowest vertex within 3 cm, ankle or ball slower than 0.5 m/s) and the motion's support
    // disagree.
    EXPECT_GE(score.agreement, 0.87) << clip;
    EXPECT_GE(score.benchmark_agreement, 0.88) << clip;
    if (std::string(clip).find("hop") != std::string::npos) {
      EXPECT_GE(score.truth_flights, 1);
      EXPECT_EQ(score.found_flights, score.truth_flights);
      EXPECT_GE(score.flight_frames_found, 0.7 * score.flight_frames);
    }
  }
}

// The truth measures each foot from where it stands: a clip lifted 5 cm has no foot on the floor,
// and the same contacts as before once each foot's floor is lifted with it.
TEST(ContactsTest, TruthMeasuresEachFootFromWhereItStands) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  const RetargetedClip clip =
      RetargetClipFile((kSource / "data" / "motion" / "cmu" / "12_03_walk.bvh").string(), model, shape, 30);
  std::vector<Pose> window(clip.poses.begin() + 10, clip.poses.begin() + 55);
  SequenceRenderOptions render;
  render.fps = 30;
  render.foot_floor_m = {clip.feet.left.floor_m, clip.feet.right.floor_m};
  // The walk's left foot stands higher than its right (measured 19.5 and 6.8 mm).
  EXPECT_GT(clip.feet.left.floor_m, clip.feet.right.floor_m + 0.005);
  const std::vector<std::map<std::string, bool>> truth = FloorFootContacts(model, shape, window, render);
  for (Pose& pose : window) pose.root_translation_m.z() += 0.05;
  SequenceRenderOptions flat = render;
  flat.foot_floor_m = {0, 0};
  int down = 0;
  for (const auto& frame : FloorFootContacts(model, shape, window, flat)) down += frame.at("LeftFoot") + frame.at("RightFoot");
  EXPECT_EQ(down, 0);
  render.foot_floor_m = {clip.feet.left.floor_m + 0.05, clip.feet.right.floor_m + 0.05};
  EXPECT_EQ(FloorFootContacts(model, shape, window, render), truth);
  int truth_down = 0;
  for (const auto& frame : truth) truth_down += frame.at("LeftFoot") + frame.at("RightFoot");
  EXPECT_GT(truth_down, 45);  // a walk stands on some foot in every frame, on both in some
}

// Tracked motion jitters: its accelerations, differenced over one frame, swing by more than the
// body's weight and call flights in mid-stance. Differenced over three frames either side, the
// contacts of a noisy walk and hop agree with the truth far more often.
TEST(ContactsTest, NoisyMotionNeedsDifferencesOverSeveralFrames) {
  for (const char* clip : {"12_03_walk.bvh", "131_03_start_hop_stop.bvh"}) {
    ContactOptions one_frame, three_frames;
    one_frame.difference_frames = 1;
    three_frames.difference_frames = 3;
    const ClipScore near = ScoreClip(clip, 30, one_frame, true), wide = ScoreClip(clip, 30, three_frames, true);
    std::printf("%-28s noisy: contacts agree on %.1f %% of frame-feet over 1 frame, %.1f %% over 3; "
                "flight frames found %d and %d of %d\n",
                clip, 100 * near.agreement, 100 * wide.agreement, near.flight_frames_found, wide.flight_frames_found,
                wide.flight_frames);
    // Measured 2026-12-16: walk 43.9 -> 74.3 %, hop 40.1 -> 77.9 % (this noise moves a foot by
    // about 3 cm; the tracker's fits are refined before their contacts are reported).
    EXPECT_GT(wide.agreement, near.agreement + 0.15) << clip;
    EXPECT_GE(wide.agreement, 0.7) << clip;
    if (std::string(clip).find("hop") != std::string::npos) {
      EXPECT_EQ(wide.found_flights, wide.truth_flights);
    }
  }
}

}  // namespace
}  // namespace mocap
