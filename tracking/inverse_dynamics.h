// Inverse dynamics of the articulated body (recursive Newton–Euler) on the rig's
// parameterisation, templated on the scalar so that Ceres differentiates through it.
//
// Coordinates q are the rig's parameter vector (model/rig.h): root translation (world, metres),
// root rotation (axis-angle, world_from_model), then per bone 3 (ball, axis-angle in the bone's
// rest frame) or 1 (hinge angle) or nothing (fixed). Generalised velocities v and accelerations
// share that layout and are what MuJoCo uses for the same joints (tracking/mjcf_export.h):
//   root:  linear velocity of the root bone's head in world axes (3), then the root bone's
//          angular velocity in its own (posed) axes (3);
//   ball:  angular velocity of the bone relative to its parent, in the bone's own axes (3);
//   hinge: the angle's rate (1).
// Generalised forces τ are the duals of v (τ·v is power): the root's 6 entries are the force
// (world axes, N) and the torque about the root's head (root bone axes, N·m) that something
// outside the body would have to apply for the motion; a ball joint's 3 entries are the torque
// its parent applies to the bone (bone axes, N·m), a hinge's the torque about its axis.
//
// Gravity is a vector in world axes (−9.81 · world_up); nothing assumes a ground.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/rigid_transform.h"
#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/inertia.h"

namespace mocap {

// The bodies and joints the dynamics run on, for one subject. Immutable once made.
struct ArticulatedBody {
  struct Link {
    int parent = -1;
    // The bone's rest frame in its parent's (for the root: in the model frame).
    RigidTransformd parent_from_bone_rest;
    MassProperties inertia;  // in the bone's own frame
    JointType joint = JointType::kFixed;
    Eigen::Vector3d hinge_axis = Eigen::Vector3d::UnitX();
    // First coordinate / velocity index of the joint, -1 when it has none.
    int offset = -1;
  };
  std::vector<Link> links;   // by bone index
  std::vector<int> order;    // parents before children
  int root = 0;
  int num_coordinates = 6;   // rig.NumParameters(); also the number of velocities
  double total_mass_kg = 0;
};

// The body of `model` with bone lengths from `shape`, joints from `rig`, masses from `inertia`
// (ComputeBodyInertia for the same shape). Throws std::invalid_argument on mismatched sizes.
ArticulatedBody MakeArticulatedBody(const BodyModel& model, const Rig& rig, const BodyShape& shape,
                                    const BodyInertia& inertia);

// A force from outside the body (a contact) acting on `bone` at a point, both in world axes.
template <typename T>
struct ExternalForce {
  int bone = 0;
  Vector3<T> point_in_world = Vector3<T>::Zero();
  Vector3<T> force_in_world = Vector3<T>::Zero();
};

// The rotation a joint's coordinates make (bone_rest_from_bone).
template <typename T>
Eigen::Quaternion<T> JointRotation(const ArticulatedBody::Link& link, const T* q) {
  if (link.offset < 0 || link.joint == JointType::kFixed) return Eigen::Quaternion<T>::Identity();
  if (link.joint == JointType::kBall) return AxisAngleToQuaternion(Vector3<T>(q[link.offset], q[link.offset + 1], q[link.offset + 2]));
  return AxisAngleToQuaternion(Vector3<T>(link.hinge_axis.cast<T>() * q[link.offset]));
}

// Posed world_from_bone of every bone for coordinates q.
template <typename T>
void BodyTransforms(const ArticulatedBody& body, const T* q, RigidTransform<T>* world_from_bone) {
  for (int bone : body.order) {
    const ArticulatedBody::Link& link = body.links[bone];
    const RigidTransform<T> rest = link.parent_from_bone_rest.Cast<T>();
    if (link.parent < 0) {
      const RigidTransform<T> world_from_model =
          RigidTransform<T>::FromAxisAngle(Vector3<T>(q[3], q[4], q[5]), Vector3<T>(q[0], q[1], q[2]));
      world_from_bone[bone] = world_from_model * rest;
    } else {
      world_from_bone[bone] = world_from_bone[link.parent] * rest *
                              RigidTransform<T>(JointRotation(link, q), Vector3<T>::Zero());
    }
  }
}

// Generalised forces τ (size num_coordinates) for coordinates q, velocities v and
// accelerations a, with gravity `gravity_in_world` (m/s²) and optional external forces.
template <typename T>
void InverseDynamics(const ArticulatedBody& body, const T* q, const T* v, const T* a,
                     const Eigen::Vector3d& gravity_in_world, const std::vector<ExternalForce<T>>& external, T* tau) {
  const int num_bones = static_cast<int>(body.links.size());
  std::vector<RigidTransform<T>> world_from_bone(num_bones);
  BodyTransforms(body, q, world_from_bone.data());
  // Forward pass: angular velocity and acceleration of every bone and the acceleration of its
  // head (the joint), all in world axes.
  std::vector<Vector3<T>> omega(num_bones), alpha(num_bones), origin_acceleration(num_bones);
  for (int bone : body.order) {
    const ArticulatedBody::Link& link = body.links[bone];
    const Matrix3<T> world_from_bone_rotation = world_from_bone[bone].RotationMatrix();
    if (link.parent < 0) {
      omega[bone] = world_from_bone_rotation * Vector3<T>(v[3], v[4], v[5]);
      alpha[bone] = world_from_bone_rotation * Vector3<T>(a[3], a[4], a[5]);
      origin_acceleration[bone] = Vector3<T>(a[0], a[1], a[2]);
      continue;
    }
    const int parent = link.parent;
    const Vector3<T> lever = world_from_bone[bone].translation - world_from_bone[parent].translation;
    origin_acceleration[bone] = origin_acceleration[parent] + alpha[parent].cross(lever) +
                                omega[parent].cross(omega[parent].cross(lever));
    Vector3<T> relative_velocity = Vector3<T>::Zero(), relative_acceleration = Vector3<T>::Zero();
    if (link.joint == JointType::kBall) {
      relative_velocity = Vector3<T>(v[link.offset], v[link.offset + 1], v[link.offset + 2]);
      relative_acceleration = Vector3<T>(a[link.offset], a[link.offset + 1], a[link.offset + 2]);
    } else if (link.joint == JointType::kHinge && link.offset >= 0) {
      relative_velocity = link.hinge_axis.cast<T>() * v[link.offset];
      relative_acceleration = link.hinge_axis.cast<T>() * a[link.offset];
    }
    const Vector3<T> relative_in_world = world_from_bone_rotation * relative_velocity;
    omega[bone] = omega[parent] + relative_in_world;
    alpha[bone] = alpha[parent] + world_from_bone_rotation * relative_acceleration + omega[parent].cross(relative_in_world);
  }

  // Backward pass: each bone's Newton–Euler wrench, then what its joint transmits (force and
  // torque about the bone's head, world axes), leaves first.
  std::vector<Vector3<T>> force(num_bones), torque(num_bones);
  const Vector3<T> gravity = gravity_in_world.cast<T>();
  for (int bone = 0; bone < num_bones; ++bone) {
    const MassProperties& inertia = body.links[bone].inertia;
    const Matrix3<T> rotation = world_from_bone[bone].RotationMatrix();
    const Vector3<T> centre_offset = rotation * inertia.centre_of_mass_m.cast<T>();
    const Matrix3<T> inertia_in_world = rotation * inertia.inertia_kg_m2.cast<T>() * rotation.transpose();
    const Vector3<T> centre_acceleration = origin_acceleration[bone] + alpha[bone].cross(centre_offset) +
                                           omega[bone].cross(omega[bone].cross(centre_offset));
    force[bone] = T(inertia.mass_kg) * (centre_acceleration - gravity);
    torque[bone] = inertia_in_world * alpha[bone] + omega[bone].cross(inertia_in_world * omega[bone]) +
                   centre_offset.cross(force[bone]);
  }
  for (const ExternalForce<T>& push : external) {
    force[push.bone] -= push.force_in_world;
    torque[push.bone] -= (push.point_in_world - world_from_bone[push.bone].translation).cross(push.force_in_world);
  }
  for (auto it = body.order.rbegin(); it != body.order.rend(); ++it) {
    const int bone = *it, parent = body.links[bone].parent;
    if (parent < 0) continue;
    force[parent] += force[bone];
    torque[parent] += torque[bone] + (world_from_bone[bone].translation - world_from_bone[parent].translation).cross(force[bone]);
  }

  // Project onto the joints' motion subspaces.
  for (int i = 0; i < body.num_coordinates; ++i) tau[i] = T(0);
  for (int bone = 0; bone < num_bones; ++bone) {
    const ArticulatedBody::Link& link = body.links[bone];
    const Vector3<T> torque_in_bone = world_from_bone[bone].rotation.conjugate() * torque[bone];
    if (link.parent < 0) {
      for (int k = 0; k < 3; ++k) tau[k] = force[bone][k], tau[3 + k] = torque_in_bone[k];
    } else if (link.joint == JointType::kBall) {
      for (int k = 0; k < 3; ++k) tau[link.offset + k] = torque_in_bone[k];
    } else if (link.joint == JointType::kHinge && link.offset >= 0) {
      tau[link.offset] = link.hinge_axis.cast<T>().dot(torque_in_bone);
    }
  }
}

// Velocities and accelerations at the middle of three coordinate vectors `dt` seconds apart, by
// central differences on the joints' own manifolds: rotations through the logarithm of the
// relative rotation in the moving (bone) frame, so they are the velocities InverseDynamics()
// takes. Second-order accurate in dt.
template <typename T>
void DifferentiateWindow(const ArticulatedBody& body, const T* before, const T* now, const T* after, double dt,
                         T* v, T* a) {
  const T inverse_dt(1 / dt), inverse_dt2(1 / (dt * dt));
  // Rotational part: ω = log(Q₋⁻¹ Q₊) / 2dt, ω̇ = (log(Q₀⁻¹ Q₊) − log(Q₋⁻¹ Q₀)) / dt².
  auto rotational = [&](const Eigen::Quaternion<T>& q_before, const Eigen::Quaternion<T>& q_now,
                        const Eigen::Quaternion<T>& q_after, T* velocity, T* acceleration) {
    const Vector3<T> across = QuaternionToAxisAngle(Eigen::Quaternion<T>(q_before.conjugate() * q_after));
    const Vector3<T> forward = QuaternionToAxisAngle(Eigen::Quaternion<T>(q_now.conjugate() * q_after));
    const Vector3<T> backward = QuaternionToAxisAngle(Eigen::Quaternion<T>(q_before.conjugate() * q_now));
    for (int k = 0; k < 3; ++k) {
      velocity[k] = T(0.5) * across[k] * inverse_dt;
      acceleration[k] = (forward[k] - backward[k]) * inverse_dt2;
    }
  };
  const Eigen::Quaternion<T> rest_root = body.links[body.root].parent_from_bone_rest.rotation.cast<T>();
  auto root_rotation = [&rest_root](const T* q) {
    return Eigen::Quaternion<T>(AxisAngleToQuaternion(Vector3<T>(q[3], q[4], q[5])) * rest_root);
  };
  for (int k = 0; k < 3; ++k) {
    v[k] = T(0.5) * (after[k] - before[k]) * inverse_dt;
    a[k] = (after[k] - T(2) * now[k] + before[k]) * inverse_dt2;
  }
  rotational(root_rotation(before), root_rotation(now), root_rotation(after), v + 3, a + 3);
  for (const ArticulatedBody::Link& link : body.links) {
    if (link.offset < 0 || link.parent < 0) continue;
    if (link.joint == JointType::kBall) {
      rotational(JointRotation(link, before), JointRotation(link, now), JointRotation(link, after), v + link.offset,
                 a + link.offset);
    } else if (link.joint == JointType::kHinge) {
      const int i = link.offset;
      v[i] = T(0.5) * (after[i] - before[i]) * inverse_dt;
      a[i] = (after[i] - T(2) * now[i] + before[i]) * inverse_dt2;
    }
  }
}

// Gravity of magnitude 9.81 m/s² against `world_up` (normalised here).
Eigen::Vector3d GravityAgainst(const Eigen::Vector3d& world_up);

// Centre of mass of the whole body in world for coordinates q.
Eigen::Vector3d CentreOfMass(const ArticulatedBody& body, const Eigen::VectorXd& q);

}  // namespace mocap
