#include "tracking/inverse_dynamics.h"

#include <stdexcept>
#include <string>

#include "model/skinning.h"

namespace mocap {

ArticulatedBody MakeArticulatedBody(const BodyModel& model, const Rig& rig, const BodyShape& shape,
                                    const BodyInertia& inertia) {
  shape.CheckFor(model);
  const int num_bones = model.NumBones();
  if (static_cast<int>(inertia.bones.size()) != num_bones) {
    throw std::invalid_argument("MakeArticulatedBody: inertia for " + std::to_string(inertia.bones.size()) +
                                " bones, the model has " + std::to_string(num_bones));
  }
  std::vector<RigidTransformd> model_from_bone_rest(num_bones);
  RestSkeleton(model, shape.bone_lengths_m.data(), model_from_bone_rest.data());
  ArticulatedBody body;
  body.root = model.Tree().Root();
  body.order = model.Tree().TopologicalOrder();
  body.num_coordinates = rig.NumParameters();
  body.links.resize(num_bones);
  for (int bone = 0; bone < num_bones; ++bone) {
    ArticulatedBody::Link& link = body.links[bone];
    link.parent = model.Tree().Parent(bone);
    link.parent_from_bone_rest = link.parent < 0 ? model_from_bone_rest[bone]
                                                 : model_from_bone_rest[link.parent].Inverse() * model_from_bone_rest[bone];
    link.inertia = inertia.bones[bone];
    if (link.parent >= 0) {
      link.joint = rig.Joint(bone).type;
      link.hinge_axis = rig.Joint(bone).hinge_axis;
      link.offset = rig.ParameterOffset(bone);
      if (link.offset < 0) link.joint = JointType::kFixed;
    }
    body.total_mass_kg += link.inertia.mass_kg;
  }
  return body;
}

Eigen::Vector3d GravityAgainst(const Eigen::Vector3d& world_up) {
  if (!(world_up.norm() > 0)) throw std::invalid_argument("GravityAgainst: world_up must not be zero");
  return -9.81 * world_up.normalized();
}

Eigen::Vector3d CentreOfMass(const ArticulatedBody& body, const Eigen::VectorXd& q) {
  std::vector<RigidTransformd> world_from_bone(body.links.size());
  BodyTransforms(body, q.data(), world_from_bone.data());
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  for (size_t bone = 0; bone < body.links.size(); ++bone) {
    moment += body.links[bone].inertia.mass_kg * (world_from_bone[bone] * body.links[bone].inertia.centre_of_mass_m);
  }
  return moment / body.total_mass_kg;
}

}  // namespace mocap
