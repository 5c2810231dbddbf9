#pragma once
// Reading and writing point clouds and meshes: PLY (ascii, binary little / big endian),
// OFF, XYZ, PCD (ascii, binary, binary_compressed); PLY written binary by default. See
// ../shared/CLI.md for what each accepts.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace pf::pointcloud {

/// How to read a file.
struct ReadOptions {
  /// Drop vertices whose coordinates are not finite (counted in ReadResult::dropped) instead
  /// of refusing the file. Faces that use a dropped vertex are dropped too.
  bool dropInvalid = false;
  ProgressCallback progress;
};

/// What was read. For a point-cloud file `mesh.faces` is empty.
struct ReadResult {
  TriangleMesh mesh;
  std::string format;       ///< "ply-ascii", "ply-binary-le", "ply-binary-be", "off", "xyz", "pcd"
  std::size_t dropped = 0;  ///< vertices dropped by ReadOptions::dropInvalid
  std::size_t droppedFaces = 0;
  std::vector<std::string> comments;  ///< PLY `comment` and `obj_info` lines, in order
};

/// Reads any supported file, chosen by extension (.ply, .off, .xyz, .pcd). Throws InputError naming
/// the file and what is wrong (missing, empty, truncated, counts the file cannot hold, indices out
/// of range, non-finite coordinates without dropInvalid, unknown extension).
ReadResult readFile(const std::filesystem::path& path, const ReadOptions& options = {});

/// readFile(...).mesh.vertices: a mesh given where a cloud is wanted gives its vertices.
PointCloud readPointCloud(const std::filesystem::path& path, const ReadOptions& options = {});

/// readFile(...).mesh.
TriangleMesh readMesh(const std::filesystem::path& path, const ReadOptions& options = {});

/// How to write a PLY file.
struct WriteOptions {
  bool ascii = false;  ///< ascii instead of binary little endian
  std::vector<std::string> comments;
  ProgressCallback progress;
};

/// Writes `mesh` (its faces may be empty) as PLY with every attribute the vertices carry
/// (normals as nx ny nz float, colours as red green blue uchar, scalars with their plyType,
/// the range grid as the Stanford `range_grid` element). Writes to a temporary file beside
/// `path` and renames it at the end: on any error (disk full, unwritable folder, Cancelled)
/// nothing is left at `path` and the temporary file is removed. Throws InputError when the
/// folder cannot be written.
void writePly(const std::filesystem::path& path, const TriangleMesh& mesh,
              const WriteOptions& options = {});

/// writePly of a mesh with no faces.
void writePly(const std::filesystem::path& path, const PointCloud& cloud,
              const WriteOptions& options = {});

/// Writes by extension: .ply (as writePly), .off, .xyz (x y z [nx ny nz]); same guarantees.
void writeFile(const std::filesystem::path& path, const TriangleMesh& mesh,
               const WriteOptions& options = {});

// Shared by the format readers (ply_io, off_io, xyz_io, pcd_io).

/// The whole content of an input file, mapped read-only into memory (so that large binary
/// bodies are decoded in place, without a copy). The mapping ends with the object.
class FileBytes {
 public:
  /// Maps `path`; throws InputError "PATH: no such file", "PATH: is a directory, not a file" or
  /// "PATH: cannot be read (reason)". An empty file gives size() == 0.
  explicit FileBytes(const std::filesystem::path& path);
  ~FileBytes();
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;
  const char* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  const char* data_ = nullptr;
  std::size_t size_ = 0;
  bool mapped_ = false;
};

/// An input file opened for reading at offsets (pread), with FileBytes's errors for one that
/// cannot be opened. Why beside FileBytes: reading a range of a large file through a mapping
/// costs a page fault per page (or per fault-around batch) of the page cache; a 48 MB range of
/// a 2.2 GB file already in the page cache took 13-17 ns a record mapped, 3-5 ns with pread into
/// a buffer (24-byte records, this project's virtual machine).
class InputFile {
 public:
  explicit InputFile(const std::filesystem::path& path);
  ~InputFile();
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  std::uint64_t size() const { return size_; }
  /// The bytes read at `offset` into `data`: `bytes`, fewer only where the file ends first.
  /// Throws InputError "PATH: cannot be read (reason)" on a read error.
  std::size_t readAt(char* data, std::size_t bytes, std::uint64_t offset) const;

 private:
  std::string file_;
  std::uint64_t size_ = 0;  // before fd_: openInput sets it
  int fd_ = -1;
};

/// Enforces the non-finite-coordinate rule on a freshly read `result` from `file` (the name
/// used in messages): without ReadOptions::dropInvalid throws InputError
/// "FILE: vertex I: coordinate is not finite (nan)"; with it, removes those vertices with all
/// their attributes, and the faces that use them, counting both in `result`.
void applyInvalidPolicy(const std::string& file, ReadResult& result, const ReadOptions& options);

/// `a * b`, or UINT64_MAX when that overflows: declared counts (up to 2^64 - 1) are compared
/// against the bytes a file holds without wrapping around.
inline std::uint64_t saturatingMultiply(std::uint64_t a, std::uint64_t b) {
  if (a != 0 && b > UINT64_MAX / a) return UINT64_MAX;
  return a * b;
}

/// `a + b`, or UINT64_MAX when that overflows (sums of saturated products stay saturated).
inline std::uint64_t saturatingAdd(std::uint64_t a, std::uint64_t b) {
  return b > UINT64_MAX - a ? UINT64_MAX : a + b;
}

}  // namespace pf::pointcloud
