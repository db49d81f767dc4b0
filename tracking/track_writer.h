// The contract files of a track (DESIGN.md) as the tracker makes frames final:
// poses/<frame>.json written atomically, an overlay PNG per frame when asked, a held-out
// camera's agreement, and at the end summary.json. Shared by the recorded-sequence and the
// live paths (tracking/track_sequence.h, tracking/track_live.h).
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/physics_options.h"
#include "tracking/physics_refiner.h"
#include "tracking/tracker.h"
#include "tracking/tracker_options.h"

namespace mocap {

struct SequenceTrackStats {
  int frames = 0;
  int tracked = 0;
  int lost = 0;
  int without_silhouette = 0;
  double read_ms = 0;    // per frame: frames or masks read, silhouettes and distance transforms
  double solve_ms = 0;   // per frame: fitting
  double iou_ms = 0;     // per frame: model silhouettes for the IoU check
  double write_ms = 0;   // per frame: JSON
  // The frames tracked one by one (outside the initial window and any re-initialisation's
  // window): their fitting time's median and mean (the mean gives the rate a live run keeps up:
  // the frames with an arm check take about twice as long), and how many there were; -1 / 0
  // without any.
  double single_solve_ms_median = -1;
  double single_solve_ms_mean = -1;
  int single_frames = 0;
  double seconds = 0;
  // With a held-out camera: the IoU of the model with its silhouette over the tracked frames
  // where it has one (mean, median, lowest); -1 without.
  double holdout_mean_iou = -1, holdout_median_iou = -1, holdout_min_iou = -1;
  int input_problems = 0;  // entries of summary.json "input_problems"
};

// The input problems of a run, for summary.json "input_problems": per camera and kind, the
// frames it hit (as ranges), and problems of a whole camera.
class InputProblems {
 public:
  void Add(const std::string& camera, const std::string& kind, const std::string& example, int frame);
  void AddWhole(nlohmann::json entry) { whole_.push_back(std::move(entry)); }
  nlohmann::json Json() const;

 private:
  struct Entry {
    std::string example;
    std::vector<int> frames;
  };
  std::map<std::pair<std::string, std::string>, Entry> entries_;
  nlohmann::json whole_ = nlohmann::json::array();
};

struct TrackWriterSetup {
  std::filesystem::path out;
  std::filesystem::path overlay_folder;  // a PNG per frame when set
  double fps = 30;
  std::vector<std::string> camera_names;  // the tracker's views, in its order
  std::string holdout_camera;             // named in the output when a camera is held out
  // With physics->refine.window_frames > 0 the writer refines the frames (PhysicsRefiner) before
  // writing them, which holds them back that many frames.
  const PhysicsOptions* physics = nullptr;
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
};

class TrackWriter {
 public:
  TrackWriter(const BodyModel& model, const Rig& rig, TrackWriterSetup setup);

  // Takes a frame the tracker made final and writes it, or with the physics refinement, holds
  // it until it leaves the refinement's window; `holdout` is the held-out camera's view of it,
  // if any.
  void Write(const TrackedFrame& tracked, Tracker& tracker, std::shared_ptr<const SilhouetteView> holdout = nullptr);
  // Adds per-frame reading time (it is averaged with the rest in the summary).
  void AddReadMilliseconds(double ms) { stats_.read_ms += ms; }
  InputProblems& Problems() { return problems_; }

  // Writes summary.json: the model, the body measured, the frames, timings, failed frames, input
  // problems, the held-out camera and physics, plus the keys of `extra` (the source's own).
  // Returns the run's figures (per-frame times averaged). `seconds` is the whole run's.
  SequenceTrackStats Finish(Tracker& tracker, const TrackerOptions& options, double seconds,
                            const nlohmann::json& extra);

 private:
  struct Held {
    TrackedFrame tracked;
    std::shared_ptr<const SilhouetteView> holdout;
  };
  void WriteNow(const TrackedFrame& tracked, Tracker& tracker, const SilhouetteView* holdout);
  // Writes the refined frames in place of the held ones.
  void WriteRefined(const std::vector<RefinedFrame>& refined, Tracker& tracker);

  const BodyModel& model_;
  const Rig& rig_;
  TrackWriterSetup setup_;
  SequenceTrackStats stats_;
  nlohmann::json failed_ = nlohmann::json::array();
  std::vector<double> holdout_iou_, holdout_fitted_iou_;
  std::vector<double> single_solve_ms_;  // the fitting times of frames tracked one by one
  InputProblems problems_;
  // The physics refinement, built for the body once the first frame comes.
  bool refine_ = false;
  std::unique_ptr<ArticulatedBody> body_;
  std::vector<ContactCandidate> candidates_;  // of the body refined
  std::unique_ptr<PhysicsRefiner> refiner_;
  std::map<int, Held> held_;
  double refine_ms_ = 0;
};

}  // namespace mocap
