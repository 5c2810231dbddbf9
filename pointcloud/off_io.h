#pragma once
// The OFF mesh format (Geomview; the CGAL demo data): OFF, COFF, NOFF, CNOFF headers, `#`
// comments, polygons of any size.

#include "pointcloud/io.h"

#include <filesystem>

namespace pf::pointcloud {

/// Reads an OFF file: header keyword `[ST][C][N]OFF` (C: per-vertex colour r g b [a], as
/// integers 0-255 or floats in [0, 1]; N: normals; ST: texture coordinates, skipped), then
/// `vertices faces edges` and the records. Polygons are fan-triangulated; per-face colours are
/// skipped. Throws InputError starting with the path (counts the file cannot hold, indices out
/// of range, faces of fewer than 3 vertices, truncation, non-finite coordinates).
ReadResult readOff(const std::filesystem::path& path, const ReadOptions& options = {});

/// Writes `mesh` as ascii OFF (NOFF / COFF / CNOFF when it has normals / colours; colours as
/// r g b a integers 0-255), coordinates in the shortest form that reads back exactly. Atomic
/// (AtomicFile); progress and Cancelled as writePly.
void writeOff(const std::filesystem::path& path, const TriangleMesh& mesh,
              const WriteOptions& options = {});

}  // namespace pf::pointcloud
