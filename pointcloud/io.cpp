#include "pointcloud/io.h"

#include "pointcloud/off_io.h"
#include "pointcloud/pcd_io.h"
#include "pointcloud/ply_io.h"
#include "pointcloud/xyz_io.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>

namespace pf::pointcloud {

namespace fs = std::filesystem;

namespace {

std::string lowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return ext;
}

const char* nonFiniteName(double v) {
  if (std::isnan(v)) return "nan";
  return v > 0 ? "inf" : "-inf";
}

}  // namespace

namespace {

/// `path` opened read-only, a regular file, with its size; the errors of FileBytes.
int openInput(const fs::path& path, std::uint64_t& size) {
  const std::string file = path.string();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT) throw InputError(file + ": no such file");
    throw InputError(file + ": cannot be read (" + std::strerror(errno) + ")");
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int error = errno;
    ::close(fd);
    throw InputError(file + ": cannot be read (" + std::strerror(error) + ")");
  }
  if (S_ISDIR(st.st_mode)) {
    ::close(fd);
    throw InputError(file + ": is a directory, not a file");
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(file + ": not a regular file");
  }
  size = static_cast<std::uint64_t>(st.st_size);
  return fd;
}

}  // namespace

FileBytes::FileBytes(const fs::path& path) {
  const std::string file = path.string();
  std::uint64_t size = 0;
  const int fd = openInput(path, size);
  size_ = static_cast<std::size_t>(size);
  if (size_ > 0) {
    void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      const int error = errno;
      ::close(fd);
      throw InputError(file + ": cannot be read (" + std::strerror(error) + ")");
    }
    ::madvise(p, size_, MADV_SEQUENTIAL);
    data_ = static_cast<const char*>(p);
    mapped_ = true;
  }
  ::close(fd);  // the mapping stays valid without the descriptor
}

FileBytes::~FileBytes() {
  if (mapped_) ::munmap(const_cast<char*>(data_), size_);
}

InputFile::InputFile(const fs::path& path) : file_(path.string()) {
  fd_ = openInput(path, size_);
}

InputFile::~InputFile() {
  ::close(fd_);
}

std::size_t InputFile::readAt(char* data, std::size_t bytes, std::uint64_t offset) const {
  std::size_t done = 0;
  while (done < bytes) {
    const ssize_t n = ::pread(fd_, data + done, bytes - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError(file_ + ": cannot be read (" + std::strerror(errno) + ")");
    if (n == 0) break;
    done += static_cast<std::size_t>(n);
  }
  return done;
}

void applyInvalidPolicy(const std::string& file, ReadResult& result, const ReadOptions& options) {
  PointCloud& cloud = result.mesh.vertices;
  const std::size_t n = cloud.size();
  std::vector<bool> keep;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = cloud.positions[i];
    if (std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z())) continue;
    if (!options.dropInvalid) {
      const double bad = !std::isfinite(p.x()) ? p.x() : !std::isfinite(p.y()) ? p.y() : p.z();
      throw InputError(file + ": vertex " + std::to_string(i) + ": coordinate is not finite (" +
                       nonFiniteName(bad) + ")");
    }
    if (keep.empty()) keep.assign(n, true);
    keep[i] = false;
  }
  if (keep.empty()) return;
  std::vector<std::int64_t> newIndex(n, -1);
  std::int64_t next = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) newIndex[i] = next++;
  result.dropped += n - static_cast<std::size_t>(next);
  cloud = selectPoints(cloud, keep);
  std::vector<Triangle> faces;
  faces.reserve(result.mesh.faces.size());
  for (const auto& f : result.mesh.faces) {
    if (newIndex[f[0]] < 0 || newIndex[f[1]] < 0 || newIndex[f[2]] < 0) {
      ++result.droppedFaces;
      continue;
    }
    faces.push_back({static_cast<std::uint32_t>(newIndex[f[0]]),
                     static_cast<std::uint32_t>(newIndex[f[1]]),
                     static_cast<std::uint32_t>(newIndex[f[2]])});
  }
  result.mesh.faces = std::move(faces);
}

ReadResult readFile(const fs::path& path, const ReadOptions& options) {
  const std::string ext = lowerExtension(path);
  if (ext == ".ply") return readPly(path, options);
  if (ext == ".off") return readOff(path, options);
  if (ext == ".xyz") return readXyz(path, options);
  if (ext == ".pcd") return readPcd(path, options);
  throw InputError(path.string() + ": unknown format '" + path.extension().string() +
                   "' (supported: .ply .off .xyz .pcd)");
}

PointCloud readPointCloud(const fs::path& path, const ReadOptions& options) {
  return std::move(readFile(path, options).mesh.vertices);
}

TriangleMesh readMesh(const fs::path& path, const ReadOptions& options) {
  return std::move(readFile(path, options).mesh);
}

void writeFile(const fs::path& path, const TriangleMesh& mesh, const WriteOptions& options) {
  const std::string ext = lowerExtension(path);
  if (ext == ".ply") return writePly(path, mesh, options);
  if (ext == ".off") return writeOff(path, mesh, options);
  if (ext == ".xyz") return writeXyz(path, mesh.vertices, options);
  throw InputError(path.string() + ": cannot write format '" + path.extension().string() +
                   "' (supported: .ply .off .xyz)");
}

}  // namespace pf::pointcloud
