#include "app/learn_commands.h"

#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "model/learning.h"
#include "model/mesh_io.h"
#include "model/model_io.h"

namespace mocap::app {
namespace {

namespace fs = std::filesystem;

nlohmann::json RegionsJson(const std::vector<RegionError>& regions) {
  nlohmann::json json = nlohmann::json::object();
  for (const RegionError& region : regions) json[region.region] = region.mean_mm;
  return json;
}

}  // namespace

CommandRunner DefineLearn(CLI::App* command) {
  struct Options {
    std::string corpus;
    std::string rig;
    std::string out;
    std::string report;
    std::string weights = "nonnegative";
    LearningOptions learning;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--corpus", options->corpus, "Registered-scan corpus folder (index.json)")->required();
  command->add_option("--rig", options->rig,
                      "Rig: a MakeHuman asset pack (its cmu_mb skeleton, weights and joint regressor); "
                      "default: the shipped pack");
  command->add_option("--out", options->out, "Model file to write")->required();
  command->add_option("--report", options->report, "Learning report JSON (default: <out>.report.json)");
  command->add_option("--rounds", options->learning.rounds, "Rounds of weights, templates and poses")
      ->capture_default_str();
  command->add_option("--weights", options->weights, "Weight constraint: plain, sum-to-one or nonnegative")
      ->capture_default_str();
  command->add_option("--components", options->learning.num_shape_components, "Shape components")
      ->capture_default_str();
  command->add_option("--length-components", options->learning.num_length_components,
                      "Principal components of the subjects' bone lengths kept for the tracker's length prior")
      ->capture_default_str();
  command->add_option("--holdout", options->learning.holdout_subjects,
                      "Last subjects of the index kept out of learning and fitted with fit-scan")
      ->capture_default_str();
  command->add_option("--template-ridge", options->learning.template_ridge,
                      "Pull of each subject's template towards the subjects' median where its scans hardly "
                      "determine it (0: the seed's plain least squares)")
      ->capture_default_str();
  command->add_option("--threads", options->learning.threads, "Worker threads (0: all cores)")->capture_default_str();
  command->footer(
      "Learns the body model of Livne et al. (supplemental Sec. VII) from a registered-scan corpus\n"
      "and prints the error after each step. The model file is written only when learning succeeds.\n"
      "Example: mocap learn --corpus out/corpus --out out/model.mbm --holdout 11");
  return [options]() {
    if (options->weights == "plain") {
      options->learning.weights = WeightConstraint::kPlain;
    } else if (options->weights == "sum-to-one") {
      options->learning.weights = WeightConstraint::kSumToOne;
    } else if (options->weights == "nonnegative") {
      options->learning.weights = WeightConstraint::kNonNegative;
    } else {
      throw InputError("--weights: unknown value \"" + options->weights + "\", expected plain, sum-to-one or nonnegative");
    }
    if (!options->learning.Check()) throw InputError("learn: invalid options (see above)");
    const fs::path rig_path = options->rig.empty() ? ShippedMakeHumanPack(DataDir()) : fs::path(options->rig);
    const LearningRig rig = MakeHumanLearningRig(MakeHumanAssets::ReadPack(rig_path));
    const ScanCorpusIndex corpus = ReadScanCorpusIndex(options->corpus);
    LearningReport report;
    const BodyModel model = LearnBodyModel(corpus, rig, options->learning, &report);
    WriteBodyModel(model, options->out);

    std::printf("learned %s\n", model.Name().c_str());
    std::printf("  subjects %d (%d with several scans holding %d), scans %d; held out: %d subjects, %d scans\n",
                report.num_subjects, report.num_multi_pose_subjects, report.num_multi_pose_scans, report.num_scans,
                report.num_holdout_subjects, report.num_holdout_scans);
    std::printf("  %-10s %5s %18s %9s\n", "step", "round", "mean error (mm)", "time (s)");
    nlohmann::json steps = nlohmann::json::array();
    for (const LearningStep& step : report.steps) {
      if (step.name == "basis") {
        std::printf("  %-10s %5s %18s %9.1f\n", step.name.c_str(), "-", "-", step.seconds);
      } else {
        std::printf("  %-10s %5d %18.2f %9.1f\n", step.name.c_str(), step.round, step.mean_error_mm, step.seconds);
      }
      steps.push_back({{"step", step.name}, {"round", step.round}, {"mean_error_mm", step.mean_error_mm},
                       {"seconds", step.seconds}});
    }
    std::printf("  fit-scan on training scans: mean %.2f mm, max %.1f mm\n", report.training_fit_mean_mm,
                report.training_fit_max_mm);
    if (report.num_holdout_scans > 0) {
      std::printf("  fit-scan on held-out scans: mean %.2f mm, max %.1f mm\n", report.holdout_mean_mm, report.holdout_max_mm);
      for (const RegionError& region : report.holdout_regions) {
        std::printf("    %-6s %.2f mm\n", region.region.c_str(), region.mean_mm);
      }
    }
    std::printf("  shape basis per unit score: largest vertex displacement %.1f mm (vertex %d), 99th percentile %.1f mm\n",
                report.shape_basis.max_mm, report.shape_basis.worst_vertex, report.shape_basis.p99_mm);
    std::printf("  negative weights: %.2f%%; total %.1f s, peak memory %.0f MB\n",
                100 * report.negative_weight_fraction, report.seconds, report.peak_memory_mb);

    nlohmann::json json = {{"model", model.Name()},
                           {"corpus", options->corpus},
                           {"rig", rig.name},
                           {"weights", options->weights},
                           {"template_ridge", options->learning.template_ridge},
                           {"rounds", options->learning.rounds},
                           {"subjects", report.num_subjects},
                           {"scans", report.num_scans},
                           {"multi_pose_subjects", report.num_multi_pose_subjects},
                           {"multi_pose_scans", report.num_multi_pose_scans},
                           {"holdout_subjects", report.num_holdout_subjects},
                           {"holdout_scans", report.num_holdout_scans},
                           {"steps", steps},
                           {"training_fit_mean_mm", report.training_fit_mean_mm},
                           {"training_fit_max_mm", report.training_fit_max_mm},
                           {"holdout_mean_mm", report.holdout_mean_mm},
                           {"holdout_max_mm", report.holdout_max_mm},
                           {"holdout_regions_mm", RegionsJson(report.holdout_regions)},
                           {"negative_weight_fraction", report.negative_weight_fraction},
                           {"shape_basis_max_mm", report.shape_basis.max_mm},
                           {"shape_basis_p99_mm", report.shape_basis.p99_mm},
                           {"length_component_variance", report.length_component_variance},
                           {"seconds", report.seconds},
                           {"peak_memory_mb", report.peak_memory_mb}};
    const fs::path report_path = options->report.empty() ? fs::path(options->out + ".report.json") : fs::path(options->report);
    WriteFileAtomically(report_path, json.dump(1) + "\n");
    spdlog::info("wrote {} and {}", options->out, report_path.string());
    return kExitOk;
  };
}

CommandRunner DefineFitScan(CLI::App* command) {
  struct Options {
    std::string model;
    std::string scan;
    std::string json;
    std::string out;
  };
  auto options = std::make_shared<Options>();
  command->add_option("--model", options->model, "Learned body model file")->required();
  command->add_option("--scan", options->scan, "Registered scan (a mesh of the model's topology)")->required();
  command->add_option("--json", options->json, "Write the result (errors, lengths, shape, pose) as JSON");
  command->add_option("--out", options->out, "Write the fitted mesh");
  command->footer("Fits bone lengths, shape and pose to one scan, with no landmarks given.\n"
                  "Example: mocap fit-scan --model out/model.mbm --scan out/corpus/s110/p000.ply --json fit.json");
  return [options]() {
    const BodyModel model = ReadBodyModel(options->model);
    const Mesh scan = ReadMesh(options->scan);
    ScanFit fit;
    try {
      fit = FitScan(model, scan.vertices, PoseFitOptions{});
    } catch (const InputError& error) {
      throw InputError(options->scan + ": " + error.what());
    }
    std::printf("%s: mean vertex error %.2f mm, max %.2f mm\n", options->scan.c_str(), fit.mean_mm, fit.max_mm);
    for (const RegionError& region : RegionErrors(model, fit.vertex_errors_m)) {
      std::printf("  %-6s %.2f mm\n", region.region.c_str(), region.mean_mm);
    }
    if (!options->json.empty()) {
      nlohmann::json lengths = nlohmann::json::object();
      for (int bone = 0; bone < model.NumBones(); ++bone) lengths[model.Tree().Name(bone)] = fit.shape.bone_lengths_m[bone];
      nlohmann::json json = {{"scan", options->scan},
                             {"model", model.Name()},
                             {"mean_error_mm", fit.mean_mm},
                             {"max_error_mm", fit.max_mm},
                             {"regions_mm", RegionsJson(RegionErrors(model, fit.vertex_errors_m))},
                             {"bone_lengths", lengths},
                             {"shape", std::vector<double>(fit.shape.shape.data(), fit.shape.shape.data() + fit.shape.shape.size())},
                             {"root", {{"translation", {fit.pose.root_translation_m.x(), fit.pose.root_translation_m.y(), fit.pose.root_translation_m.z()}},
                                       {"rotation", {fit.pose.root_rotation_rad.x(), fit.pose.root_rotation_rad.y(), fit.pose.root_rotation_rad.z()}}}}};
      WriteFileAtomically(options->json, json.dump(1) + "\n");
    }
    if (!options->out.empty()) WriteMesh(Mesh{fit.fitted_m, model.Data().faces}, options->out);
    return kExitOk;
  };
}

}  // namespace mocap::app
