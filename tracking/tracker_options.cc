#include "tracking/tracker_options.h"

#include <algorithm>

#include "core/config.h"
#include "core/log.h"

namespace mocap {

bool TrackerOptions::Check() const {
  bool ok = true;
  auto require = [&ok](bool condition, const char* what) {
    if (!condition) {
      spdlog::error("tracker options: {}", what);
      ok = false;
    }
  };
  require(working_scale > 0 && working_scale <= 1, "working_scale must be in (0, 1]");
  require(model_points >= 20, "model_points must be at least 20");
  require(model_points_per_bone >= 0, "model_points_per_bone must not be negative");
  require(contour_samples >= 0, "contour_samples must not be negative");
  require(inside_weight >= 0 && coverage_weight >= 0, "weights must not be negative");
  require(inside_loss_px > 0 && coverage_loss_px > 0 && coverage_loss_coarse_px > 0, "loss scales must be positive");
  require(coverage_outline_cosine > 0 && coverage_outline_cosine <= 1, "coverage_outline_cosine must be in (0, 1]");
  require(prior_rotation_weight >= 0 && prior_translation_weight >= 0, "prior weights must not be negative");
  require(twist_prior_weight >= 0, "twist_prior_weight must not be negative");
  require(bend_prior_weight >= 0, "bend_prior_weight must not be negative");
  require(velocity_damping >= 0 && velocity_damping <= 1, "velocity_damping must be in [0, 1]");
  require(max_iterations >= 1 && correspondence_rounds >= 1, "iterations and rounds must be at least 1");
  require(trust_region_radius > 0, "trust_region_radius must be positive");
  require(heading_candidates >= 1 && init_iterations >= 1, "heading_candidates and init_iterations must be at least 1");
  require(init_stride_rad >= 0 && init_stride_rad < 1.5, "init_stride_rad must be in [0, 1.5)");
  require(init_contenders >= 1, "init_contenders must be at least 1");
  require(arm_check_frames >= 0, "arm_check_frames must not be negative");
  require(!arm_abductions_rad.empty() && std::all_of(arm_abductions_rad.begin(), arm_abductions_rad.end(),
                                                     [](double a) { return a >= 0 && a <= 1.6; }),
          "arm_abductions_rad must list angles in [0, 1.6]");
  require(recheck_cost_ratio == 0 || recheck_cost_ratio >= 1, "recheck_cost_ratio must be 0 (off) or at least 1");
  require(recheck_frames >= 1, "recheck_frames must be at least 1");
  require(lost_iou >= 0 && lost_iou < 1, "lost_iou must be in [0, 1)");
  require(camera_check_ratio >= 0 && camera_check_ratio < 1, "camera_check_ratio must be in [0, 1)");
  require(scale_range >= 0 && scale_range < 0.5, "scale_range must be in [0, 0.5)");
  require(scale_candidates >= 3, "scale_candidates must be at least 3");
  require(window_frames >= 1, "window_frames must be at least 1");
  require(body_frames >= 0 && body_rounds >= 1, "body_frames must not be negative and body_rounds at least 1");
  require(body_length_prior_weight >= 0 && body_shape_prior_weight > 0 && body_chain_prior_weight >= 0 &&
              body_proportion_prior_weight >= 0, "body prior weights must be non-negative (shape: positive)");
  require(threads >= 0, "threads must not be negative");
  return ok;
}

TrackerOptions ReadTrackerOptions(const std::filesystem::path& path) {
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  TrackerOptions options;
  reader.Read("working_scale", &options.working_scale);
  reader.Read("model_points", &options.model_points);
  reader.Read("model_points_per_bone", &options.model_points_per_bone);
  reader.Read("contour_samples", &options.contour_samples);
  reader.Read("inside_weight", &options.inside_weight);
  reader.Read("inside_loss_px", &options.inside_loss_px);
  reader.Read("coverage_weight", &options.coverage_weight);
  reader.Read("coverage_loss_px", &options.coverage_loss_px);
  reader.Read("coverage_loss_coarse_px", &options.coverage_loss_coarse_px);
  reader.Read("coverage_outline_cosine", &options.coverage_outline_cosine);
  reader.Read("coverage_along_normal", &options.coverage_along_normal);
  reader.Read("prior_rotation_weight", &options.prior_rotation_weight);
  reader.Read("prior_translation_weight", &options.prior_translation_weight);
  reader.Read("velocity_damping", &options.velocity_damping);
  reader.Read("twist_prior_weight", &options.twist_prior_weight);
  reader.Read("bend_prior_weight", &options.bend_prior_weight);
  reader.Read("max_iterations", &options.max_iterations);
  reader.Read("correspondence_rounds", &options.correspondence_rounds);
  reader.Read("bounds_line_search", &options.bounds_line_search);
  reader.Read("trust_region_radius", &options.trust_region_radius);
  reader.Read("heading_candidates", &options.heading_candidates);
  reader.Read("init_iterations", &options.init_iterations);
  reader.Read("init_stride_rad", &options.init_stride_rad);
  reader.Read("init_contenders", &options.init_contenders);
  reader.Read("scale_range", &options.scale_range);
  reader.Read("scale_candidates", &options.scale_candidates);
  reader.Read("window_frames", &options.window_frames);
  reader.Read("body_frames", &options.body_frames);
  reader.Read("body_rounds", &options.body_rounds);
  reader.Read("body_length_prior_weight", &options.body_length_prior_weight);
  reader.Read("body_shape_prior_weight", &options.body_shape_prior_weight);
  reader.Read("body_chain_prior_weight", &options.body_chain_prior_weight);
  reader.Read("body_proportion_prior_weight", &options.body_proportion_prior_weight);
  reader.Read("arm_check_frames", &options.arm_check_frames);
  reader.Read("arm_abductions_rad", &options.arm_abductions_rad);
  reader.Read("recheck_cost_ratio", &options.recheck_cost_ratio);
  reader.Read("recheck_frames", &options.recheck_frames);
  reader.Read("lost_iou", &options.lost_iou);
  reader.Read("camera_check_ratio", &options.camera_check_ratio);
  reader.Read("threads", &options.threads);
  if (reader.Has("description")) {
    std::string description;
    reader.Read("description", &description);
  }
  reader.Finish();
  if (!options.Check()) throw InputError(path.string() + ": invalid tracker options (see above)");
  return options;
}

}  // namespace mocap
