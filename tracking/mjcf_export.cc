#include "tracking/mjcf_export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "core/config.h"
#include "core/log.h"
#include "model/pose_io.h"
#include "model/skinning.h"

namespace mocap {

namespace {

// Numbers with full double precision, so MuJoCo reads back exactly what we computed.
std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.17g", value + 0.0);  // + 0.0 writes -0 as 0
  return text;
}

std::string Vector(const Eigen::Vector3d& value) {
  return Number(value.x()) + " " + Number(value.y()) + " " + Number(value.z());
}

// MJCF writes quaternions w first ("w x y z"); ours are Eigen's (x, y, z, w) everywhere else.
std::string MjcfQuaternion(const Eigen::Quaterniond& rotation) {
  const Eigen::Quaterniond unit = rotation.normalized();
  return Number(unit.w()) + " " + Number(unit.x()) + " " + Number(unit.y()) + " " + Number(unit.z());
}

// XML attribute values: bone names are plain, but quote what could break the markup.
std::string Escaped(const std::string& text) {
  std::string escaped;
  for (char c : text) {
    if (c == '&') escaped += "&amp;";
    else if (c == '<') escaped += "&lt;";
    else if (c == '>') escaped += "&gt;";
    else if (c == '"') escaped += "&quot;";
    else escaped += c;
  }
  return escaped;
}

// <inertial>: the centre of mass and the principal axes (a proper rotation) with their moments.
std::string Inertial(const MassProperties& inertia) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(inertia.inertia_kg_m2);
  Eigen::Matrix3d axes = solver.eigenvectors();
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
  const Eigen::Vector3d moments = solver.eigenvalues().cwiseMax(0.0);
  return "<inertial pos=\"" + Vector(inertia.centre_of_mass_m) + "\" quat=\"" + MjcfQuaternion(Eigen::Quaterniond(axes)) +
         "\" mass=\"" + Number(inertia.mass_kg) + "\" diaginertia=\"" + Vector(moments) + "\"/>";
}

}  // namespace

bool MjcfOptions::Check() const {
  bool ok = true;
  if (!(world_up.allFinite() && world_up.norm() > 0)) spdlog::error("mjcf options: world_up must be a non-zero vector"), ok = false;
  if (!(timestep_s > 0)) spdlog::error("mjcf options: timestep_s must be positive"), ok = false;
  if (name.empty()) spdlog::error("mjcf options: name must not be empty"), ok = false;
  return ok;
}

Eigen::Matrix3d UprightWorldFromModel(const BodyModel& model, const Eigen::Vector3d& world_up) {
  const Eigen::Vector3d up = world_up.normalized();
  Eigen::Vector3d forward = -Eigen::Vector3d::UnitY() + up.y() * up;
  if (forward.norm() < 1e-6) forward = Eigen::Vector3d::UnitX() - up.x() * up;
  forward.normalize();
  // Columns: where the model's (up × forward, up, forward) go.
  const Eigen::Vector3d model_up = model.Data().up_in_model.normalized();
  const Eigen::Vector3d model_forward = model.Data().forward_in_model.normalized();
  Eigen::Matrix3d in_model, in_world;
  in_model << model_up.cross(model_forward), model_up, model_forward;
  in_world << up.cross(forward), up, forward;
  return in_world * in_model.transpose();
}

std::string MjcfDocument(const BodyModel& model, const BodyShape& shape, const Rig& rig, const ArticulatedBody& body,
                         const MjcfOptions& options) {
  if (!options.Check()) throw std::invalid_argument("MjcfDocument: invalid options (see above)");
  shape.CheckFor(model);
  if (static_cast<int>(body.links.size()) != model.NumBones() || body.num_coordinates != rig.NumParameters()) {
    throw std::invalid_argument("MjcfDocument: the articulated body was not made for this model and rig");
  }
  const Eigen::Vector3d up = options.world_up.normalized();

  // The rest pose standing upright, its lowest template point at height 0.
  const Eigen::Matrix3d world_from_model = UprightWorldFromModel(model, up);
  double lowest = std::numeric_limits<double>::infinity();
  for (int v = 0; v < model.NumVertices(); ++v) {
    const Eigen::Vector3d vertex = TemplateVertex(model, v, shape.bone_lengths_m.data(), shape.shape.data());
    lowest = std::min(lowest, up.dot(world_from_model * vertex));
  }
  const RigidTransformd world_from_root(Eigen::Quaterniond(world_from_model) * body.links[body.root].parent_from_bone_rest.rotation,
                                        -lowest * up);

  std::string xml;
  xml += "<mujoco model=\"" + Escaped(options.name) + "\">\n";
  xml += "  <!-- Written by mocap export-mjcf from model '" + Escaped(model.Name()) +
         "'. Bodies are bones in their rest frames (origin at the head, y along the bone); quaternions are w x y z. "
         "Masses and inertias come from the model's mesh (tracking/inertia.h). -->\n";
  xml += "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n";
  xml += "  <option timestep=\"" + Number(options.timestep_s) + "\" gravity=\"" + Vector(GravityAgainst(up)) + "\"/>\n";
  xml += "  <default><geom contype=\"1\" conaffinity=\"0\" rgba=\"0.8 0.6 0.5 1\"/></default>\n";
  xml += "  <worldbody>\n";
  if (options.floor) {
    xml += "    <geom name=\"floor\" type=\"plane\" size=\"10 10 0.1\" zaxis=\"" + Vector(up) +
           "\" contype=\"0\" conaffinity=\"1\" rgba=\"0.5 0.5 0.5 1\"/>\n";
  }

  std::vector<RigidTransformd> model_from_bone_rest(model.NumBones());
  RestSkeleton(model, shape.bone_lengths_m.data(), model_from_bone_rest.data());
  const double capsule_density_kg_m3 = 1030;  // for the capsules' radii only
  std::function<void(int, int)> write_body = [&](int bone, int depth) {
    const ArticulatedBody::Link& link = body.links[bone];
    const std::string indent(2 * depth, ' ');
    const std::string name = Escaped(model.Tree().Name(bone));
    const RigidTransformd placement = link.parent < 0 ? world_from_root : link.parent_from_bone_rest;
    xml += indent + "<body name=\"" + name + "\" pos=\"" + Vector(placement.translation) + "\" quat=\"" +
           MjcfQuaternion(placement.rotation) + "\">\n";
    if (link.parent < 0) {
      xml += indent + "  <freejoint name=\"" + name + "\"/>\n";
    } else if (link.joint == JointType::kBall) {
      std::string range;
      const JointSpec& spec = rig.Joint(bone);
      if (options.joint_limits && spec.max_rad.size() == 3) {
        Eigen::Vector3d corner;
        for (int k = 0; k < 3; ++k) corner[k] = std::max(std::abs(spec.min_rad[k]), std::abs(spec.max_rad[k]));
        range = " limited=\"true\" range=\"0 " + Number(std::min(M_PI, corner.norm())) + "\"";
      }
      xml += indent + "  <joint name=\"" + name + "\" type=\"ball\"" + range + "/>\n";
    } else if (link.joint == JointType::kHinge) {
      std::string range;
      const JointSpec& spec = rig.Joint(bone);
      if (options.joint_limits && spec.max_rad.size() == 1) {
        range = " limited=\"true\" range=\"" + Number(spec.min_rad[0]) + " " + Number(spec.max_rad[0]) + "\"";
      }
      xml += indent + "  <joint name=\"" + name + "\" type=\"hinge\" axis=\"" + Vector(link.hinge_axis) + "\"" + range + "/>\n";
    }
    if (link.inertia.mass_kg > 0) xml += indent + "  " + Inertial(link.inertia) + "\n";
    // A capsule along the bone of about the bone's volume, for looks and floor contact.
    const double length = shape.bone_lengths_m[bone];
    if (length > 1e-3 && link.inertia.mass_kg > 0) {
      const double radius = std::clamp(std::sqrt(link.inertia.mass_kg / (capsule_density_kg_m3 * M_PI * length)), 0.01, 0.15);
      xml += indent + "  <geom name=\"" + name + "\" type=\"capsule\" fromto=\"0 0 0 0 " + Number(length) +
             " 0\" size=\"" + Number(radius) + "\"/>\n";
    }
    for (int child : model.Tree().Children(bone)) write_body(child, depth + 1);
    xml += indent + "</body>\n";
  };
  write_body(body.root, 2);
  xml += "  </worldbody>\n</mujoco>\n";
  return xml;
}

BodyShape ReadSubjectShape(const BodyModel& model, const std::filesystem::path& path) {
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  BodyShape shape = BodyShape::Mean(model);
  if (!reader.Has("bone_lengths") && !reader.Has("shape")) {
    throw InputError(path.string() + ": holds neither \"bone_lengths\" nor \"shape\"");
  }
  ReadBodyShapeKeys(model, &reader, &shape);
  return shape;
}

}  // namespace mocap
