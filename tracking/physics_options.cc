#include "tracking/physics_options.h"

#include <string>

#include "core/config.h"
#include "core/log.h"

namespace mocap {

bool PhysicsPriorOptions::Check() const {
  const bool ok = root_weight >= 0 && torque_weight >= 0 && torque_smoothness_weight >= 0 && no_slip_weight >= 0 &&
                  dynamics_loss_scale >= 0;
  if (!ok) spdlog::error("physics prior options: weights and the loss scale must not be negative");
  return ok;
}

bool PhysicsRefineOptions::Check() const {
  const bool ok = window_frames >= 0 && window_frames != 1 && window_frames != 2 && translation_sigma_m > 0 &&
                  rotation_sigma_rad > 0 && joint_sigma_m >= 0 && physics_scale >= 0 && torque_smoothness_weight >= 0 &&
                  dynamics_group_loss_scale >= 0 && max_iterations >= 1;
  if (!ok) {
    spdlog::error("physics refine options: window_frames 0 or at least 3, sigmas positive, physics_scale and "
                  "torque_smoothness_weight and dynamics_group_loss_scale not negative, max_iterations at least 1");
  }
  return ok;
}

bool PhysicsOptions::Check() const {
  const bool inertia_ok = inertia.Check();
  const bool contacts_ok = contacts.Check();
  const bool prior_ok = prior.Check();
  const bool refine_ok = refine.Check();
  return inertia_ok && contacts_ok && prior_ok && refine_ok;
}

PhysicsOptions ReadPhysicsOptions(const std::filesystem::path& path) {
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  PhysicsOptions options;
  if (reader.Has("description")) {
    std::string description;
    reader.Read("description", &description);
  }
  reader.Read("write_dynamics", &options.write_dynamics);
  if (reader.Has("inertia")) {
    JsonObjectReader inertia = reader.Child("inertia");
    inertia.Read("density_kg_m3", &options.inertia.density_kg_m3);
    inertia.Read("voxel_size_m", &options.inertia.voxel_size_m);
    CheckValue(options.inertia.density_kg_m3 > 0, inertia, "density_kg_m3", "must be positive");
    CheckValue(options.inertia.voxel_size_m > 0, inertia, "voxel_size_m", "must be positive");
    inertia.Finish();
  }
  if (reader.Has("contacts")) {
    JsonObjectReader contacts = reader.Child("contacts");
    ContactOptions& c = options.contacts;
    contacts.Read("friction_coefficient", &c.friction_coefficient);
    contacts.Read("engage_speed_m_s", &c.engage_speed_m_s);
    contacts.Read("release_speed_m_s", &c.release_speed_m_s);
    contacts.Read("flight_force_share", &c.flight_force_share);
    contacts.Read("engage_force_share", &c.engage_force_share);
    contacts.Read("release_force_share", &c.release_force_share);
    contacts.Read("moment_length_m", &c.moment_length_m);
    contacts.Read("joint_torque_weight", &c.joint_torque_weight);
    contacts.Read("hands", &c.hands);
    contacts.Read("difference_frames", &c.difference_frames);
    CheckValue(c.friction_coefficient > 0, contacts, "friction_coefficient", "must be positive");
    CheckValue(c.engage_speed_m_s > 0, contacts, "engage_speed_m_s", "must be positive");
    CheckValue(c.release_speed_m_s >= c.engage_speed_m_s, contacts, "release_speed_m_s", "must be >= engage_speed_m_s");
    CheckValue(c.flight_force_share >= 0 && c.flight_force_share < 1, contacts, "flight_force_share", "must be in [0, 1)");
    CheckValue(c.engage_force_share > 0, contacts, "engage_force_share", "must be positive");
    CheckValue(c.release_force_share >= 0 && c.release_force_share <= c.engage_force_share, contacts,
               "release_force_share", "must be in [0, engage_force_share]");
    CheckValue(c.moment_length_m > 0, contacts, "moment_length_m", "must be positive");
    CheckValue(c.joint_torque_weight >= 0, contacts, "joint_torque_weight", "must not be negative");
    CheckValue(c.difference_frames >= 1, contacts, "difference_frames", "must be at least 1");
    contacts.Finish();
  }
  if (reader.Has("prior")) {
    JsonObjectReader prior = reader.Child("prior");
    for (auto [key, value] : {std::pair<const char*, double*>{"root_weight", &options.prior.root_weight},
                              {"torque_weight", &options.prior.torque_weight},
                              {"torque_smoothness_weight", &options.prior.torque_smoothness_weight},
                              {"no_slip_weight", &options.prior.no_slip_weight},
                              {"dynamics_loss_scale", &options.prior.dynamics_loss_scale}}) {
      prior.Read(key, value);
      CheckValue(*value >= 0, prior, key, "must not be negative");
    }
    prior.Finish();
  }
  if (reader.Has("refine")) {
    JsonObjectReader refine = reader.Child("refine");
    PhysicsRefineOptions& r = options.refine;
    refine.Read("window_frames", &r.window_frames);
    CheckValue(r.window_frames == 0 || r.window_frames >= 3, refine, "window_frames", "must be 0 (off) or at least 3");
    refine.Read("translation_sigma_m", &r.translation_sigma_m);
    CheckValue(r.translation_sigma_m > 0, refine, "translation_sigma_m", "must be positive");
    refine.Read("rotation_sigma_rad", &r.rotation_sigma_rad);
    CheckValue(r.rotation_sigma_rad > 0, refine, "rotation_sigma_rad", "must be positive");
    refine.Read("joint_sigma_m", &r.joint_sigma_m);
    CheckValue(r.joint_sigma_m >= 0, refine, "joint_sigma_m", "must not be negative");
    refine.Read("physics_scale", &r.physics_scale);
    CheckValue(r.physics_scale >= 0, refine, "physics_scale", "must not be negative");
    refine.Read("joint_torque_units", &r.joint_torque_units);
    refine.Read("torque_smoothness_weight", &r.torque_smoothness_weight);
    CheckValue(r.torque_smoothness_weight >= 0, refine, "torque_smoothness_weight", "must not be negative");
    refine.Read("dynamics_group_loss_scale", &r.dynamics_group_loss_scale);
    CheckValue(r.dynamics_group_loss_scale >= 0, refine, "dynamics_group_loss_scale", "must not be negative");
    refine.Read("max_iterations", &r.max_iterations);
    CheckValue(r.max_iterations >= 1, refine, "max_iterations", "must be at least 1");
    refine.Finish();
  }
  reader.Finish();
  if (!options.Check()) throw InputError(path.string() + ": invalid physics options (see above)");
  return options;
}

nlohmann::json PhysicsOptionsJson(const PhysicsOptions& options) {
  const ContactOptions& c = options.contacts;
  const PhysicsPriorOptions& p = options.prior;
  const PhysicsRefineOptions& r = options.refine;
  return {{"write_dynamics", options.write_dynamics},
          {"inertia", {{"density_kg_m3", options.inertia.density_kg_m3}, {"voxel_size_m", options.inertia.voxel_size_m}}},
          {"contacts",
           {{"friction_coefficient", c.friction_coefficient},
            {"engage_speed_m_s", c.engage_speed_m_s},
            {"release_speed_m_s", c.release_speed_m_s},
            {"flight_force_share", c.flight_force_share},
            {"engage_force_share", c.engage_force_share},
            {"release_force_share", c.release_force_share},
            {"moment_length_m", c.moment_length_m},
            {"joint_torque_weight", c.joint_torque_weight},
            {"hands", c.hands},
            {"difference_frames", c.difference_frames}}},
          {"prior",
           {{"root_weight", p.root_weight},
            {"torque_weight", p.torque_weight},
            {"torque_smoothness_weight", p.torque_smoothness_weight},
            {"no_slip_weight", p.no_slip_weight},
            {"dynamics_loss_scale", p.dynamics_loss_scale}}},
          {"refine",
           {{"window_frames", r.window_frames},
            {"translation_sigma_m", r.translation_sigma_m},
            {"rotation_sigma_rad", r.rotation_sigma_rad},
            {"joint_sigma_m", r.joint_sigma_m},
            {"physics_scale", r.physics_scale},
            {"joint_torque_units", r.joint_torque_units},
            {"torque_smoothness_weight", r.torque_smoothness_weight},
            {"dynamics_group_loss_scale", r.dynamics_group_loss_scale},
            {"max_iterations", r.max_iterations}}}};
}

}  // namespace mocap
