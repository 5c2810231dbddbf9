#pragma once
// Plain-text point lists: one point per line, `x y z` or `x y z nx ny nz`.

#include "pointcloud/io.h"

#include <filesystem>

namespace pf::pointcloud {

/// Reads an XYZ file: per line `x y z [nx ny nz]`, separated by whitespace or commas; `#`
/// starts a comment; blank lines are skipped. Every row must have the same column count, 3 or
/// 6. Throws InputError "FILE: line L: ..." otherwise, and for non-numbers and non-finite
/// coordinates (see ReadOptions::dropInvalid).
ReadResult readXyz(const std::filesystem::path& path, const ReadOptions& options = {});

/// Writes `cloud` as `x y z [nx ny nz]` lines (shortest form that reads back exactly); colours
/// and scalars have no place in the format and are left out. Atomic (AtomicFile).
void writeXyz(const std::filesystem::path& path, const PointCloud& cloud,
              const WriteOptions& options = {});

}  // namespace pf::pointcloud
