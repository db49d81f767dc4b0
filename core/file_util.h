// Reading whole files and writing them atomically (temporary name, flush, rename), so a crash or
// an interrupt never leaves a half-written output under the final name.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace mocap {

// Whole contents of a file; throws InputError naming the file when it cannot be read.
std::string ReadFileToString(const std::filesystem::path& path);

// Writes `contents` to `path` through a temporary file in the same folder that is flushed to
// disk and renamed over `path`. Creates missing parent folders. Throws InputError on failure;
// `path` is then left as it was.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents);

}  // namespace mocap
