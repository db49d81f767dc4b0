#include "tracking/track_plots.h"

#include <algorithm>

#include <gtest/gtest.h>

namespace mocap {
namespace {

// Left foot down for frames 0-9, right for 10-19, in the truth; the track misses the left foot
// at frame 5 and has no file for frame 15.
TEST(TrackPlotsTest, ContactTimelineMarksTheFramesThatDisagree) {
  GroundTruth truth;
  truth.contact_bones = {"LeftFoot", "RightFoot"};
  Track track;
  for (int f = 0; f < 20; ++f) {
    GroundTruthFrame frame;
    frame.frame = f;
    frame.contacts = {{"LeftFoot", f < 10}, {"RightFoot", f >= 10}};
    truth.frames.push_back(frame);
    if (f == 15) continue;
    TrackFrame tracked;
    tracked.frame = f;
    tracked.contacts = frame.contacts;
    if (f == 5) tracked.contacts["LeftFoot"] = false;
    track.frames[f] = tracked;
  }
  const cv::Mat plot = ContactTimelinePlot(truth, track, "test");
  ASSERT_EQ(plot.type(), CV_8UC3);
  // Red ticks (the disagreements): under the left foot's track row and the flight row, both in
  // one column; every other cell unmarked.
  int red_low = plot.cols, red_high = -1, red_rows = 0, grey = 0, last_red_row = -10;
  for (int y = 0; y < plot.rows; ++y) {
    bool red_here = false;
    for (int x = 0; x < plot.cols; ++x) {
      const cv::Vec3b bgr = plot.at<cv::Vec3b>(y, x);
      if (bgr[2] > 180 && bgr[1] < 80 && bgr[0] < 80) red_low = std::min(red_low, x), red_high = std::max(red_high, x), red_here = true;
      grey += bgr[0] == 200 && bgr[1] == 200 && bgr[2] == 200;
    }
    if (red_here && y > last_red_row + 1) ++red_rows;
    if (red_here) last_red_row = y;
  }
  ASSERT_GE(red_high, 0) << "no disagreement marked";
  EXPECT_EQ(red_rows, 2);
  EXPECT_LT(red_high - red_low, plot.cols / 20) << "marks in more than one frame's column";
  // The column is the sixth of twenty cells across the plot area (labels on the left).
  const double centre = 0.5 * (red_low + red_high) / plot.cols;
  EXPECT_GT(centre, 0.2);
  EXPECT_LT(centre, 0.5);
  EXPECT_GT(grey, 0) << "the frame without a track file is not shown as unknown";
}

}  // namespace
}  // namespace mocap
