#pragma once
// The PLY format (Turk 1994; the Stanford scans' dialect): reading ascii, binary little and
// big endian files; writing is `writePly` in io.h (pointcloud/ply_writer.cpp), the header in
// pointcloud/ply_header.h, byte ranges of the vertices in pointcloud/ply_vertices.h.

#include "pointcloud/io.h"

#include <filesystem>

namespace pf::pointcloud {

/// Reads a PLY file: `x y z` (any scalar type) as positions, `nx ny nz` as normals,
/// `red green blue` as colours (integer types scaled to [0, 1] by their maximum, float types
/// taken as they are; `alpha` ignored), `vertex_indices` / `vertex_index` face lists of any
/// count and index type (polygons fan-triangulated), the Stanford `range_grid` element (with
/// `obj_info num_cols` / `num_rows`) as PointCloud::rangeGrid, every other scalar vertex
/// property as a ScalarField keeping its PLY type. Other elements and list properties are
/// skipped. `comment` and `obj_info` header lines are returned whole in ReadResult::comments.
/// Throws InputError starting with the path for anything the file does not hold as declared.
ReadResult readPly(const std::filesystem::path& path, const ReadOptions& options = {});

}  // namespace pf::pointcloud
