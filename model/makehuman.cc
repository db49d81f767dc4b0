#include "model/makehuman.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"

namespace mocap {
namespace {

// Splits a line on blanks.
std::vector<std::string> Tokens(const std::string& line) {
  std::vector<std::string> tokens;
  std::istringstream stream(line);
  std::string token;
  while (stream >> token) tokens.push_back(token);
  return tokens;
}

bool ParseDouble(const std::string& text, double* value) {
  const char* end = text.data() + text.size();
  const auto [pointer, error] = std::from_chars(text.data(), end, *value);
  return error == std::errc() && pointer == end && std::isfinite(*value);
}

bool ParseInt(const std::string& text, int* value) {
  const char* end = text.data() + text.size();
  const auto [pointer, error] = std::from_chars(text.data(), end, *value);
  return error == std::errc() && pointer == end;
}

// Weights of the two anchors around `value` for anchors at `positions` (ascending, named).
std::vector<std::pair<std::string, double>> AnchorWeights(
    double value, const std::vector<std::pair<std::string, double>>& anchors) {
  std::vector<std::pair<std::string, double>> weights;
  if (value <= anchors.front().second) return {{anchors.front().first, 1.0}};
  if (value >= anchors.back().second) return {{anchors.back().first, 1.0}};
  for (size_t i = 0; i + 1 < anchors.size(); ++i) {
    const double low = anchors[i].second;
    const double high = anchors[i + 1].second;
    if (value >= low && value <= high) {
      const double t = (value - low) / (high - low);
      if (1 - t > 0) weights.emplace_back(anchors[i].first, 1 - t);
      if (t > 0) weights.emplace_back(anchors[i + 1].first, t);
      break;
    }
  }
  return weights;
}

using Weights = std::vector<std::pair<std::string, double>>;

Weights GenderWeights(double gender) { return AnchorWeights(gender, {{"female", 0}, {"male", 1}}); }
Weights AgeWeights(double age) {
  return AnchorWeights(age, {{"baby", 0}, {"child", 0.1875}, {"young", 0.5}, {"old", 1}});
}
Weights ThreeLevelWeights(double value, const std::string& suffix) {
  return AnchorWeights(value, {{"min" + suffix, 0}, {"average" + suffix, 0.5}, {"max" + suffix, 1}});
}

}  // namespace

MakeHumanBaseMesh ReadMakeHumanBaseMesh(const std::filesystem::path& path) {
  std::ifstream stream(path);
  if (!stream) throw InputError(path.string() + ": cannot open the MakeHuman base mesh");
  MakeHumanBaseMesh mesh;
  std::vector<Eigen::Vector3d> vertices;
  std::string line;
  std::string group;
  int line_number = 0;
  while (std::getline(stream, line)) {
    ++line_number;
    if (line.size() < 2) continue;
    const auto where = [&]() { return path.string() + ":" + std::to_string(line_number); };
    if (line[0] == 'v' && line[1] == ' ') {
      const std::vector<std::string> tokens = Tokens(line);
      Eigen::Vector3d point;
      if (tokens.size() < 4 || !ParseDouble(tokens[1], &point.x()) ||
          !ParseDouble(tokens[2], &point.y()) || !ParseDouble(tokens[3], &point.z())) {
        throw InputError(where() + ": malformed vertex line");
      }
      vertices.push_back(point * kMetresPerMakeHumanUnit);
    } else if (line[0] == 'g' && line[1] == ' ') {
      group = line.substr(2);
      while (!group.empty() && std::isspace(static_cast<unsigned char>(group.back()))) group.pop_back();
    } else if (line[0] == 'f' && line[1] == ' ' && group == "body") {
      std::vector<int> face;
      const std::vector<std::string> tokens = Tokens(line);
      for (size_t i = 1; i < tokens.size(); ++i) {
        int index = 0;
        if (!ParseInt(tokens[i].substr(0, tokens[i].find('/')), &index) || index < 1) {
          throw InputError(where() + ": malformed face index '" + tokens[i] + "'");
        }
        face.push_back(index - 1);
      }
      if (face.size() < 3) throw InputError(where() + ": a face needs 3 vertices");
      mesh.body_faces.push_back(std::move(face));
    }
  }
  if (static_cast<int>(vertices.size()) != kMakeHumanAllVertices) {
    throw InputError(path.string() + ": " + std::to_string(vertices.size()) +
                     " vertices, the MakeHuman base mesh hm08 has " +
                     std::to_string(kMakeHumanAllVertices));
  }
  mesh.vertices_m.resize(3, kMakeHumanAllVertices);
  for (int i = 0; i < kMakeHumanAllVertices; ++i) mesh.vertices_m.col(i) = vertices[i];
  for (const std::vector<int>& face : mesh.body_faces) {
    for (int index : face) {
      if (index >= kMakeHumanBodyVertices) {
        throw InputError(path.string() + ": a body face uses helper vertex " + std::to_string(index));
      }
    }
  }
  return mesh;
}

MorphTarget ReadMorphTarget(const std::filesystem::path& path, int num_vertices) {
  std::ifstream stream(path);
  if (!stream) throw InputError(path.string() + ": cannot open the morph target");
  std::vector<int> indices;
  std::vector<Eigen::Vector3d> offsets;
  std::string line;
  int line_number = 0;
  while (std::getline(stream, line)) {
    ++line_number;
    const std::vector<std::string> tokens = Tokens(line);
    if (tokens.empty() || tokens[0][0] == '#') continue;
    int index = 0;
    Eigen::Vector3d offset;
    if (tokens.size() != 4 || !ParseInt(tokens[0], &index) || !ParseDouble(tokens[1], &offset.x()) ||
        !ParseDouble(tokens[2], &offset.y()) || !ParseDouble(tokens[3], &offset.z())) {
      throw InputError(path.string() + ":" + std::to_string(line_number) +
                       ": expected 'index dx dy dz', got '" + line + "'");
    }
    if (index < 0 || index >= num_vertices) {
      throw InputError(path.string() + ":" + std::to_string(line_number) + ": vertex index " +
                       std::to_string(index) + " outside [0, " + std::to_string(num_vertices) + ")");
    }
    indices.push_back(index);
    offsets.push_back(offset * kMetresPerMakeHumanUnit);
  }
  MorphTarget target;
  target.vertices = std::move(indices);
  target.offsets_m.resize(3, static_cast<Eigen::Index>(offsets.size()));
  for (size_t i = 0; i < offsets.size(); ++i) target.offsets_m.col(static_cast<Eigen::Index>(i)) = offsets[i];
  return target;
}

std::optional<int> MakeHumanRig::FindBone(const std::string& bone_name) const {
  for (size_t i = 0; i < bones.size(); ++i) {
    if (bones[i].name == bone_name) return static_cast<int>(i);
  }
  return std::nullopt;
}

MakeHumanRig ReadMakeHumanRig(const std::filesystem::path& path) {
  return ParseMakeHumanRig(ReadFileToString(path), path.string());
}

MakeHumanRig ParseMakeHumanRig(const std::string& text, const std::string& file) {
  const nlohmann::json json = ParseJson(text, file);
  MakeHumanRig rig;
  try {
    rig.name = json.value("name", file);
    for (const auto& [joint, vertices] : json.at("joints").items()) {
      std::vector<int> indices = vertices.get<std::vector<int>>();
      if (indices.empty()) throw InputError(file + ": joints: " + joint + ": no vertices");
      for (int index : indices) {
        if (index < 0 || index >= kMakeHumanAllVertices) {
          throw InputError(file + ": joints: " + joint + ": vertex index " +
                           std::to_string(index) + " out of range");
        }
      }
      rig.joints[joint] = std::move(indices);
    }
    std::map<std::string, MakeHumanRig::Bone> unordered;
    for (const auto& [name, spec] : json.at("bones").items()) {
      MakeHumanRig::Bone bone;
      bone.name = name;
      bone.parent = spec.at("parent").is_null() ? "" : spec.at("parent").get<std::string>();
      bone.head_joint = spec.at("head").get<std::string>();
      bone.tail_joint = spec.at("tail").get<std::string>();
      if (spec.contains("reference") && spec.at("reference").is_array()) {
        bone.reference = spec.at("reference").get<std::vector<std::string>>();
      }
      for (const std::string& joint : {bone.head_joint, bone.tail_joint}) {
        if (!rig.joints.count(joint)) {
          throw InputError(file + ": bones: " + name + ": unknown joint '" + joint + "'");
        }
      }
      unordered[name] = bone;
    }
    // Parents before children: repeatedly take the bones whose parent is placed.
    std::map<std::string, bool> placed;
    while (rig.bones.size() < unordered.size()) {
      const size_t before = rig.bones.size();
      for (const auto& [name, bone] : unordered) {
        if (placed.count(name)) continue;
        if (bone.parent.empty() || placed.count(bone.parent)) {
          rig.bones.push_back(bone);
          placed[name] = true;
        } else if (!unordered.count(bone.parent)) {
          throw InputError(file + ": bones: " + name + ": unknown parent '" + bone.parent + "'");
        }
      }
      if (rig.bones.size() == before) throw InputError(file + ": bones: the parent links form a cycle");
    }
  } catch (const nlohmann::json::exception& error) {
    throw InputError(file + ": not a MakeHuman rig (" + error.what() + ")");
  }
  if (rig.bones.empty()) throw InputError(file + ": no bones");
  return rig;
}

MakeHumanWeights ReadMakeHumanWeights(const std::filesystem::path& path, const MakeHumanRig& rig) {
  return ParseMakeHumanWeights(ReadFileToString(path), path.string(), rig);
}

MakeHumanWeights ParseMakeHumanWeights(const std::string& text, const std::string& file,
                                       const MakeHumanRig& rig) {
  const nlohmann::json json = ParseJson(text, file);
  MakeHumanWeights weights;
  weights.per_vertex.resize(kMakeHumanBodyVertices);
  try {
    for (const auto& [bone_name, entries] : json.at("weights").items()) {
      const std::optional<int> bone = rig.FindBone(bone_name);
      if (!bone) throw InputError(file + ": weights: '" + bone_name + "' is not a bone of rig " + rig.name);
      for (const nlohmann::json& entry : entries) {
        const int vertex = entry.at(0).get<int>();
        const double weight = entry.at(1).get<double>();
        if (vertex < 0 || vertex >= kMakeHumanAllVertices || !std::isfinite(weight) || weight < 0) {
          throw InputError(file + ": weights: " + bone_name + ": bad entry " + entry.dump());
        }
        if (vertex < kMakeHumanBodyVertices && weight > 0) {
          weights.per_vertex[vertex].emplace_back(*bone, weight);
        }
      }
    }
  } catch (const nlohmann::json::exception& error) {
    throw InputError(file + ": not a MakeHuman weights file (" + error.what() + ")");
  }
  for (int vertex = 0; vertex < kMakeHumanBodyVertices; ++vertex) {
    auto& list = weights.per_vertex[vertex];
    double sum = 0;
    for (const auto& [bone, weight] : list) sum += weight;
    if (!(sum > 0)) throw InputError(file + ": body vertex " + std::to_string(vertex) + " has no weight");
    for (auto& entry : list) entry.second /= sum;
  }
  return weights;
}

Eigen::Matrix3Xd RigJointPositions(const MakeHumanRig& rig, const std::vector<std::string>& joint_names,
                                   const Eigen::Matrix3Xd& vertices_m) {
  Eigen::Matrix3Xd joints(3, static_cast<Eigen::Index>(joint_names.size()));
  for (size_t j = 0; j < joint_names.size(); ++j) {
    const auto it = rig.joints.find(joint_names[j]);
    if (it == rig.joints.end()) throw std::invalid_argument("RigJointPositions: no joint " + joint_names[j]);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int vertex : it->second) sum += vertices_m.col(vertex);
    joints.col(static_cast<Eigen::Index>(j)) = sum / static_cast<double>(it->second.size());
  }
  return joints;
}

double MakeHumanAttributes::AgeYears() const {
  if (age < 0.1875) return 1 + (10 - 1) * age / 0.1875;
  if (age < 0.5) return 10 + (25 - 10) * (age - 0.1875) / (0.5 - 0.1875);
  return 25 + (90 - 25) * (age - 0.5) / 0.5;
}

bool MakeHumanAttributes::Check() const {
  bool ok = true;
  const std::pair<const char*, double> unit_values[] = {
      {"gender", gender}, {"age", age}, {"muscle", muscle}, {"weight", weight},
      {"height", height}, {"proportions", proportions}, {"african", african}, {"asian", asian},
      {"caucasian", caucasian}};
  for (const auto& [name, value] : unit_values) {
    if (!(value >= 0 && value <= 1)) {
      spdlog::error("MakeHumanAttributes: {} = {} is outside [0, 1]", name, value);
      ok = false;
    }
  }
  const std::vector<std::string>& known = MakeHumanMeasureNames();
  for (const auto& [name, value] : measures) {
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      spdlog::error("MakeHumanAttributes: unknown measure '{}'", name);
      ok = false;
    }
    if (!(value >= -1 && value <= 1)) {
      spdlog::error("MakeHumanAttributes: measure {} = {} is outside [-1, 1]", name, value);
      ok = false;
    }
  }
  return ok;
}

const std::vector<std::string>& MakeHumanMeasureNames() {
  static const std::vector<std::string> names = {
      "ankle-circ",    "bust-circ",     "calf-circ",      "frontchest-dist", "hips-circ",
      "knee-circ",     "lowerarm-length", "lowerleg-height", "napetowaist-dist", "neck-circ",
      "neck-height",   "shoulder-dist", "thigh-circ",     "underbust-circ",  "upperarm-circ",
      "upperarm-length", "upperleg-height", "waist-circ", "waisttohip-dist", "wrist-circ"};
  return names;
}

std::vector<std::pair<std::string, double>> MacroTargetWeights(const MakeHumanAttributes& attributes) {
  std::vector<std::pair<std::string, double>> targets;
  auto add = [&targets](const std::string& name, double weight) {
    if (weight > 0) targets.emplace_back(name, weight);
  };
  const Weights genders = GenderWeights(attributes.gender);
  const Weights ages = AgeWeights(attributes.age);
  const Weights muscles = ThreeLevelWeights(attributes.muscle, "muscle");
  const Weights body_weights = ThreeLevelWeights(attributes.weight, "weight");

  // Universal targets: gender x age x muscle x weight.
  for (const auto& [gender, gender_weight] : genders) {
    for (const auto& [age, age_weight] : ages) {
      for (const auto& [muscle, muscle_weight] : muscles) {
        for (const auto& [weight, weight_weight] : body_weights) {
          const std::string stem = gender + "-" + age + "-" + muscle + "-" + weight;
          const double product = gender_weight * age_weight * muscle_weight * weight_weight;
          add("macrodetails/universal-" + stem, product);
          // Height and proportions are modulated by the same four attributes.
          add("macrodetails/height/" + stem + "-maxheight", product * std::max(0.0, 2 * attributes.height - 1));
          add("macrodetails/height/" + stem + "-minheight", product * std::max(0.0, 1 - 2 * attributes.height));
          add("macrodetails/proportions/" + stem + "-idealproportions",
              product * std::max(0.0, 2 * attributes.proportions - 1));
          add("macrodetails/proportions/" + stem + "-uncommonproportions",
              product * std::max(0.0, 1 - 2 * attributes.proportions));
        }
      }
    }
  }
  // Ethnic targets: race (normalised) x gender x age.
  const double race_sum = attributes.african + attributes.asian + attributes.caucasian;
  if (race_sum > 0) {
    const std::pair<const char*, double> races[] = {{"african", attributes.african},
                                                    {"asian", attributes.asian},
                                                    {"caucasian", attributes.caucasian}};
    for (const auto& [race, race_weight] : races) {
      for (const auto& [gender, gender_weight] : genders) {
        for (const auto& [age, age_weight] : ages) {
          add(std::string("macrodetails/") + race + "-" + gender + "-" + age,
              race_weight / race_sum * gender_weight * age_weight);
        }
      }
    }
  }
  // Measure sliders.
  for (const auto& [name, value] : attributes.measures) {
    add("measure/measure-" + name + "-incr", value);
    add("measure/measure-" + name + "-decr", -value);
  }
  return targets;
}

}  // namespace mocap
