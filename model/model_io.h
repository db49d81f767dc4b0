// The body model file (docs/model_format.md): a fixed header (magic, version, payload size,
// checksum) followed by a CBOR map whose arrays are little-endian binary blobs.
#pragma once

#include <filesystem>

#include "model/body_model.h"

namespace mocap {

// The format version this build writes; it reads exactly this version.
constexpr uint32_t kBodyModelFormatVersion = 1;

// Writes `model` atomically (a crash leaves either the old file or the new one).
void WriteBodyModel(const BodyModel& model, const std::filesystem::path& path);

// Reads and checks a model file. Throws InputError naming the file and the problem: not a model
// file, another format version, truncated, checksum mismatch (corrupt), a missing or
// wrongly-sized array, or contents that fail BodyModel's checks.
BodyModel ReadBodyModel(const std::filesystem::path& path);

}  // namespace mocap
