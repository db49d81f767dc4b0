#include "tracking/refine_track.h"

#include <chrono>
#include <map>

#include <nlohmann/json.hpp>

#include "capture/sequence.h"
#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/progress.h"
#include "model/pose_io.h"
#include "tracking/export_track.h"
#include "tracking/inertia.h"
#include "tracking/physics_refiner.h"

namespace mocap {

namespace fs = std::filesystem;

RefineTrackStats RefineTrack(const BodyModel& model, const Rig& rig, const fs::path& track, const fs::path& out,
                             const PhysicsOptions& options, const Eigen::Vector3d& world_up) {
  if (options.refine.window_frames == 0) throw InputError("refine: the physics config's refine.window_frames is 0 (off)");
  const ExportTrack input = ReadExportTrack(model, track);
  const auto start = std::chrono::steady_clock::now();
  const Eigen::Vector3d up = world_up.normalized();
  const ArticulatedBody body =
      MakeArticulatedBody(model, rig, input.shape, ComputeBodyInertia(model, input.shape, options.inertia));
  const std::vector<ContactCandidate> candidates = ContactCandidates(model, input.shape, options.contacts.hands);
  PhysicsRefiner refiner(body, candidates, options, up, input.fps);

  // Refined coordinates and contacts by frame.
  std::map<int, RefinedFrame> refined;
  const auto keep = [&](const std::vector<RefinedFrame>& frames) {
    for (const RefinedFrame& frame : frames) refined[frame.frame] = frame;
  };
  for (const ExportFrame& frame : input.frames) {
    if (frame.has_pose && frame.status == "ok") {
      keep(refiner.Push(frame.frame, rig.FromPose(frame.pose)));
    } else {
      keep(refiner.Flush());
    }
  }
  keep(refiner.Flush());
  const double refine_ms = MillisecondsSince(start);

  RefineTrackStats stats;
  for (const ExportFrame& frame : input.frames) {
    const fs::path name = FrameFileName(frame.frame, "json");
    nlohmann::json json = ReadJsonFile(track / "poses" / name);
    ++stats.frames;
    const auto found = refined.find(frame.frame);
    if (found != refined.end()) {
      nlohmann::json posed =
          FramePoseJson(model, FramePose{frame.frame, frame.time_s, input.shape, rig.ToPose(found->second.parameters)});
      if (json.contains("fit")) posed["fit"] = json["fit"];
      posed["refined"] = true;
      if (found->second.contacts) posed["contacts"] = found->second.contacts->parts;
      json = posed;
      ++stats.refined;
    }
    WriteFileAtomically(out / "poses" / name, json.dump(1) + "\n");
  }
  nlohmann::json summary = fs::exists(track / "summary.json") ? ReadJsonFile(track / "summary.json") : nlohmann::json::object();
  stats.ms_per_frame = refine_ms / std::max(1, stats.refined);
  summary["physics_refinement"] = {{"from", track.string()},
                                   {"lag_frames", PhysicsRefiner::LagFrames(options.refine)},
                                   {"frames_refined", stats.refined},
                                   {"ms_per_frame", stats.ms_per_frame},
                                   {"silhouette_iou", "of the tracker's fit, before the refinement"},
                                   {"settings", PhysicsOptionsJson(options)}};
  WriteFileAtomically(out / "summary.json", summary.dump(1) + "\n");
  return stats;
}

}  // namespace mocap
