#pragma once
// What every fuzz target shares: the readers take paths, so each input is written to a file of
// this process (in /dev/shm when it exists, else the temp folder) and read back from there.

#include "pointcloud/point_cloud.h"

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace pf::fuzz {

/// A folder of this process for the fuzz inputs, removed at exit.
inline const std::filesystem::path& scratchFolder() {
  static const std::filesystem::path folder = [] {
    std::error_code ec;
    std::filesystem::path base = std::filesystem::is_directory("/dev/shm", ec)
                                     ? "/dev/shm"
                                     : std::filesystem::temp_directory_path();
    std::filesystem::path f = base / ("pointfan-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(f);
    std::atexit([] {
      std::error_code e;
      std::filesystem::remove_all(scratchFolder(), e);
    });
    return f;
  }();
  return folder;
}

/// Writes `size` bytes to `scratchFolder() / name` and returns the path.
inline std::filesystem::path writeInput(const std::string& name, const std::uint8_t* data,
                                        std::size_t size) {
  const std::filesystem::path path = scratchFolder() / name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();  // the scratch folder must be writable: not an input problem
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  if (std::fclose(f) != 0) std::abort();
  return path;
}

/// Checks what a reader promised for an accepted input: every attribute column empty or as long
/// as the positions, finite coordinates, face indices in range. A broken promise aborts (a
/// finding, as a crash is).
inline void checkMesh(const pointcloud::TriangleMesh& mesh, bool requireFinite = true) {
  const pointcloud::PointCloud& c = mesh.vertices;
  const std::size_t n = c.size();
  auto column = [n](std::size_t size) { return size == 0 || size == n; };
  if (!column(c.normals.size()) || !column(c.colors.size())) std::abort();
  for (const auto& s : c.scalars)
    if (s.values.size() != n) std::abort();
  if (requireFinite)  // readers refuse non-finite points or (dropInvalid) drop them
    for (const auto& p : c.positions)
      if (!p.allFinite()) std::abort();
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k)
      if (f[k] >= n) std::abort();
  if (c.rangeGrid) {
    const auto& g = *c.rangeGrid;
    if (g.rows < 0 || g.cols < 0 ||
        g.pixelToPoint.size() !=
            static_cast<std::size_t>(g.rows) * static_cast<std::size_t>(g.cols))
      std::abort();
    for (std::int64_t i : g.pixelToPoint)
      if (i < -1 || (i >= 0 && static_cast<std::size_t>(i) >= n)) std::abort();
  }
}

}  // namespace pf::fuzz
