// A procedural humanoid body model with the cmu_mb skeleton: tubes around the bones of the
// MakeHuman default subject, smooth distance-based skinning weights, an exact length basis and a
// smooth random shape basis. For tests, benchmarks and the demo until a learned model ships;
// it is not a learned model and is named so in its files.
#pragma once

#include <cstdint>

#include "model/body_model.h"

namespace mocap {

struct SyntheticBodyOptions {
  // Vertices around each ring of a tube.
  int vertices_per_ring = 16;
  // Rings over the whole body, shared among bones by length (at least 2 a bone). The model has
  // vertices_per_ring x num_rings vertices.
  int num_rings = 120;
  // Skinning weights per vertex at most (the seed's BFS limit applies as well).
  int max_weights_per_vertex = 4;
  // Shape components (columns of B_β).
  int num_shape_components = 10;
  // Distance over which a bone's influence falls off, in metres.
  double weight_falloff_m = 0.04;
  // Seed of the shape basis.
  uint32_t seed = 1;
  bool Check() const;  // logs each violated constraint and returns false
};

// Builds the model; throws std::invalid_argument when the options fail Check().
BodyModel MakeSyntheticBody(const SyntheticBodyOptions& options);

}  // namespace mocap
