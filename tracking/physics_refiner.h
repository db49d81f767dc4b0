// The physics prior over a sliding window of poses (issue 8; DESIGN.md "the per-frame and
// windowed Ceres problems"). The per-frame prior (tracking/physics_prior.h) can only move the
// newest frame, with the two before it final; here the last `window_frames` frames move
// together. Terms:
//   data     — each frame held near the tracker's fit of it, in units of the fit's uncertainty
//              (PhysicsRefineOptions: root translation and rotation sigmas); it stands for the
//              silhouettes, which the fits already explain;
//   dynamics — at every frame with a frame either side (the two final frames before the window
//              held constant, so the window joins the past smoothly): the root's generalised
//              force that contact forces at the frame's active candidates do not explain, and
//              the joint torques (DynamicsResidual, with each contact's pyramid weights free),
//              and their change: each frame's pulled towards the mean of its neighbours', as
//              they were before the solve (each frame is solved in several windows, so they
//              follow; an exact joint term would cost two inverse dynamics per row block);
//   no-slip  — a candidate active at two consecutive frames does not move between them.
// Contacts are inferred on the fits as they arrive (tracking/contacts.h, with hysteresis,
// differenced over options.contacts.difference_frames either side, so a frame's state is decided
// that many frames after its fit); a frame without a decided state yet takes the nearest earlier
// frame's. The oldest frame leaves the window final; its contacts are then inferred again on
// the refined motion (the final frames before it, the window's estimates after it), and it
// comes out: window_frames − 1 frames after its fit went in.
#pragma once

#include <deque>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "tracking/contacts.h"
#include "tracking/inverse_dynamics.h"
#include "tracking/physics_options.h"

namespace mocap {

struct RefinedFrame {
  int frame = 0;
  Eigen::VectorXd parameters;  // rig coordinates
  // The contact state on the refined motion; none for the first and last frame of a run.
  std::optional<ContactFrame> contacts;
};

class PhysicsRefiner {
 public:
  // `body` and `candidates` of the subject; `body` must outlive the refiner. Needs
  // options.refine.window_frames >= 3.
  PhysicsRefiner(const ArticulatedBody& body, std::vector<ContactCandidate> candidates, const PhysicsOptions& options,
                 const Eigen::Vector3d& world_up, double fps);

  // The tracker's fit of the next frame. Returns the frames that left the window, refined,
  // oldest first. A frame that does not follow the last one (a gap) first flushes the window
  // and starts afresh.
  std::vector<RefinedFrame> Push(int frame, const Eigen::VectorXd& fit);
  // Makes every frame in the window final (as refined so far) and forgets the past: the next
  // frame starts afresh (after a lost frame or at the end).
  std::vector<RefinedFrame> Flush();
  // How many frames after its fit went in a frame comes out refined.
  static int LagFrames(const PhysicsRefineOptions& refine) { return refine.window_frames - 1; }
  int LagFrames() const { return LagFrames(options_.refine); }

 private:
  struct Slot {
    int frame = 0;
    Eigen::VectorXd fit;
    Eigen::VectorXd estimate;
    std::vector<bool> active;    // the contact state; empty until decided
    std::vector<double> forces;  // pyramid weights of the active candidates (warm start)
  };
  // The contact state a frame is solved with: its own, else the nearest earlier one's.
  std::vector<bool> ActiveAt(size_t index) const;
  // Decides, on the fits, the contact state of every frame that now has enough fits after it
  // (`newest` is the frame just pushed).
  void DecideContacts(int newest);
  void Solve();
  // frames_[index] leaves the window final: its contacts on the refined motion, then out.
  // Contacts are differenced over difference_frames either side; within that of a run's ends
  // (`run_ends`: the run ends with the frames now in the window) a frame takes the contacts of
  // the nearest frame whose span fits (when the window reaches it), whose span covers it:
  // differenced over fewer frames, tracked motion calls flights in mid-stance
  // (ContactOptions::difference_frames).
  void Finalise(size_t index, bool run_ends, std::vector<RefinedFrame>* out);

  const ArticulatedBody& body_;
  PhysicsOptions options_;
  Eigen::Vector3d world_up_;
  double fps_;
  ContactEstimator estimator_;  // on the fits
  // The frames a solve sees: up to two final ones (held constant), then the window's.
  std::deque<Slot> frames_;
  int num_fixed_ = 0;
  int run_start_ = 0;                          // the first frame of the current run
  int next_undecided_ = 0;                     // the next frame whose contacts the fits decide
  std::deque<Eigen::VectorXd> recent_fits_;    // up to 2·difference_frames + 1, the newest last
  ContactEstimator final_estimator_;           // on the refined motion
  std::deque<Eigen::VectorXd> finals_;         // the last difference_frames final frames
  std::optional<ContactFrame> last_full_span_contacts_;  // of the run's latest frame with a full span
};

}  // namespace mocap
