#include "tracking/track_plots.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "capture/plot.h"

namespace mocap {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const std::vector<cv::Scalar>& Colours() {
  static const std::vector<cv::Scalar> colours = {
      cv::Scalar(200, 80, 30), cv::Scalar(40, 140, 40),  cv::Scalar(40, 40, 210),
      cv::Scalar(160, 60, 160), cv::Scalar(0, 150, 200), cv::Scalar(120, 120, 120)};
  return colours;
}

std::vector<double> FrameNumbers(const ExportTrack& track) {
  std::vector<double> x;
  for (const ExportFrame& frame : track.frames) x.push_back(frame.frame);
  return x;
}

}  // namespace

std::vector<double> FlexionAnglesDeg(const JointSeries& series, const std::string& joint) {
  const std::vector<int> columns = FlexionColumns(series.joint_names, joint);
  if (columns.empty()) return std::vector<double>(series.frames.size(), kNaN);
  std::vector<double> angles;
  for (const Eigen::Matrix3Xd& joints : series.joints_m) angles.push_back(FlexionDeg(joints, columns));
  return angles;
}

cv::Mat JointAnglePlot(const JointSeries& series, const JointSeries* truth) {
  // One panel per joint pair (left, right), the truth in a lighter shade of the same colour.
  const std::vector<std::pair<std::string, std::string>> panels = {{"knee", "Leg"}, {"hip", "UpLeg"}, {"elbow", "ForeArm"}};
  std::vector<cv::Mat> images;
  for (const auto& [label, bone] : panels) {
    std::vector<PlotSeries> lines;
    for (const std::string side : {"Left", "Right"}) {
      const cv::Scalar colour = side == "Left" ? Colours()[0] : Colours()[2];
      const std::string name = (side == "Left" ? "left " : "right ") + label;
      PlotSeries line{name, {}, FlexionAnglesDeg(series, side + bone), colour};
      for (int frame : series.frames) line.x.push_back(frame);
      lines.push_back(line);
      if (truth != nullptr) {
        PlotSeries reference{name + " (truth)", {}, FlexionAnglesDeg(*truth, side + bone),
                             colour * 0.45 + cv::Scalar(140, 140, 140)};
        for (int frame : truth->frames) reference.x.push_back(frame);
        lines.push_back(reference);
      }
    }
    images.push_back(PlotLines(lines, label + " flexion from joint centres" + (truth != nullptr ? " (pale: ground truth)" : ""),
                               "frame", "degrees", 1000, 300, 30));
  }
  cv::Mat stacked;
  cv::vconcat(images, stacked);
  return stacked;
}

cv::Mat BoneLengthPlot(const BodyModel& model, const ExportTrack& track, const GroundTruth* truth) {
  const std::vector<std::string> bones = {"LeftUpLeg", "LeftLeg", "LeftArm", "LeftForeArm", "Spine"};
  std::vector<PlotSeries> series;
  for (const std::string& name : bones) {
    const std::optional<int> bone = model.Tree().Find(name);
    if (!bone) continue;
    const cv::Scalar colour = Colours()[(truth != nullptr ? series.size() / 2 : series.size()) % Colours().size()];
    PlotSeries line{name, FrameNumbers(track), {}, colour};
    for (const ExportFrame& frame : track.frames) {
      line.y.push_back(frame.has_pose ? 100.0 * frame.shape.bone_lengths_m[*bone] : kNaN);
    }
    series.push_back(line);
    if (truth != nullptr && truth->bone_lengths_m.count(name) > 0) {
      // Dashed: every other frame interval left as a gap.
      PlotSeries reference{name + " truth", {}, {}, colour * 0.55 + cv::Scalar(110, 110, 110)};
      for (size_t i = 0; i < track.frames.size(); ++i) {
        reference.x.push_back(track.frames[i].frame);
        reference.y.push_back((i / 2) % 2 == 0 ? 100.0 * truth->bone_lengths_m.at(name) : kNaN);
      }
      series.push_back(reference);
    }
  }
  return PlotLines(series, std::string("bone lengths per frame") + (truth != nullptr ? " (dashed: ground truth)" : ""),
                   "frame", "cm", 1000, 450, 10);
}

cv::Mat FitQualityPlot(const ExportTrack& track) {
  PlotSeries iou{"mean silhouette IoU", FrameNumbers(track), {}, Colours()[0]};
  PlotSeries lost{"lost (at 0)", {}, {}, Colours()[2]};
  for (const ExportFrame& frame : track.frames) {
    iou.y.push_back(std::isfinite(frame.mean_silhouette_iou) ? 100.0 * frame.mean_silhouette_iou : kNaN);
    lost.x.push_back(frame.frame);
    lost.y.push_back(frame.status != "ok" ? 0.0 : kNaN);
  }
  return PlotLines({iou, lost}, "fit quality per frame", "frame", "IoU (%)", 1000, 450, 100);
}

cv::Mat ContactTimelinePlot(const GroundTruth& truth, const Track& track, const std::string& title) {
  std::vector<double> frames;
  for (const GroundTruthFrame& frame : truth.frames) frames.push_back(frame.frame);
  std::vector<TimelineRow> rows;
  TimelineRow truth_flight{"no foot down: truth", {}, cv::Scalar(120, 120, 120), {}};
  TimelineRow track_flight{"no foot down: track", {}, cv::Scalar(120, 120, 120), {}};
  std::vector<int> truth_down(frames.size(), 0), track_down(frames.size(), 0), track_known(frames.size(), 0);
  for (size_t b = 0; b < truth.contact_bones.size(); ++b) {
    const std::string& foot = truth.contact_bones[b];
    const cv::Scalar colour = Colours()[b % Colours().size()];
    TimelineRow ours{foot + ": track", {}, colour, {}}, theirs{foot + ": truth", {}, colour, {}};
    for (size_t i = 0; i < truth.frames.size(); ++i) {
      const auto in_truth = truth.frames[i].contacts.find(foot);
      const int truth_state = in_truth == truth.frames[i].contacts.end() ? -1 : in_truth->second ? 1 : 0;
      int track_state = -1;
      const auto frame = track.frames.find(truth.frames[i].frame);
      if (frame != track.frames.end() && frame->second.status == "ok") {
        const auto in_track = frame->second.contacts.find(foot);
        if (in_track != frame->second.contacts.end()) track_state = in_track->second ? 1 : 0;
      }
      theirs.states.push_back(truth_state);
      ours.states.push_back(track_state);
      ours.marked.push_back(truth_state >= 0 && track_state >= 0 && truth_state != track_state);
      truth_down[i] += truth_state > 0;
      track_down[i] += track_state > 0;
      track_known[i] += track_state >= 0;
    }
    rows.push_back(std::move(theirs));
    rows.push_back(std::move(ours));
  }
  for (size_t i = 0; i < frames.size(); ++i) {
    truth_flight.states.push_back(truth_down[i] == 0 ? 1 : 0);
    track_flight.states.push_back(track_known[i] == 0 ? -1 : track_down[i] == 0 ? 1 : 0);
    track_flight.marked.push_back(track_known[i] > 0 && (truth_down[i] == 0) != (track_down[i] == 0));
  }
  rows.push_back(std::move(truth_flight));
  rows.push_back(std::move(track_flight));
  return PlotTimeline(rows, frames, title, "frame");
}

}  // namespace mocap
