#include "tracking/physics_options.h"

#include <string>

#include "core/config.h"

namespace mocap {

bool PhysicsOptions::Check() const { return inertia.Check(); }

PhysicsOptions ReadPhysicsOptions(const std::filesystem::path& path) {
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  PhysicsOptions options;
  if (reader.Has("description")) {
    std::string description;
    reader.Read("description", &description);
  }
  if (reader.Has("inertia")) {
    JsonObjectReader inertia = reader.Child("inertia");
    inertia.Read("density_kg_m3", &options.inertia.density_kg_m3);
    inertia.Read("voxel_size_m", &options.inertia.voxel_size_m);
    CheckValue(options.inertia.density_kg_m3 > 0, inertia, "density_kg_m3", "must be positive");
    CheckValue(options.inertia.voxel_size_m > 0, inertia, "voxel_size_m", "must be positive");
    inertia.Finish();
  }
  reader.Finish();
  if (!options.Check()) throw InputError(path.string() + ": invalid physics options (see above)");
  return options;
}

}  // namespace mocap
