// Plots of a track over time (`mocap plot`, `mocap eval`): joint angles, bone lengths,
// per-frame fit quality and contacts against the ground truth, as images drawn with
// PlotLines and PlotTimeline.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "capture/sequence.h"
#include "model/body_model.h"
#include "tracking/evaluation.h"
#include "tracking/export_track.h"

namespace mocap {

// Flexion angles (degrees, 0 = straight) of the knees, elbows and hips measured from the joint
// centres alone (FlexionDeg of FlexionColumns, evaluation.h), so a track and a ground truth
// compare; gaps where a frame has no pose. The plot stacks a panel per
// joint (knee, hip, elbow), left and right, with `truth` (may be null) in paler colours.
std::vector<double> FlexionAnglesDeg(const JointSeries& series, const std::string& joint);
cv::Mat JointAnglePlot(const JointSeries& series, const JointSeries* truth);

// Per-frame bone lengths (cm) of thigh, shin, upper arm, forearm and spine as the track's frame
// files give them; with `truth` (may be null) its lengths are drawn as flat dashed references.
cv::Mat BoneLengthPlot(const BodyModel& model, const ExportTrack& track, const GroundTruth* truth);

// Per-frame fit quality: mean silhouette IoU (%) over the views, and lost frames marked at 0.
cv::Mat FitQualityPlot(const ExportTrack& track);

// Contacts per frame: for each of the ground truth's contact bones (the feet) a row of the
// truth's states and one of the track's (grey where the track has none for that frame, a red
// tick where the two disagree), then the frames with no foot down (flight) in each.
cv::Mat ContactTimelinePlot(const GroundTruth& truth, const Track& track, const std::string& title);

}  // namespace mocap
