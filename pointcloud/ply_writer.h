#pragma once
// Writing PLY files (binary little endian or ascii): writePly, declared in io.h, and the same
// for a cloud and a face list held apart.

#include "pointcloud/io.h"

#include <filesystem>
#include <vector>

namespace pf::pointcloud {

/// writePly (io.h) of the mesh made of `cloud` and `faces` (indices into it), without copying
/// them into a TriangleMesh. Positions are written as float when every coordinate is a float
/// exactly, else as double; faces as `list uchar int`. Throws InputError naming `path` for a
/// face index out of range, a scalar whose plyType or name is not PLY, an unwritable folder.
void writePlyWithFaces(const std::filesystem::path& path, const PointCloud& cloud,
                       const std::vector<Triangle>& faces, const WriteOptions& options);

}  // namespace pf::pointcloud
