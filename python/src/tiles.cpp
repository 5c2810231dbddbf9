// Per-tile entry points of the distributed driver (python/pointfan/distributed.py).
//
// A tile is the points of one cell of the tiling ("own") plus every point within the halo
// around it, sorted by global index (the smallest local corner of a triangle is then its
// smallest global one). Each entry point is one call on the tile alone (no global state):
// normals and fans pointcloud::computeTileFans (tile_pipeline.h), smoothing the core's operator
// on the points within S - 1 ring hops of the own points, reduction on all tile points. It
// returns results for the caller to keep for its own points only, and verifies that the halo
// was wide enough:
//
//   * a point is *exact* when the ball through its k'-th nearest tile point (k' = candidates
//     of the angle criterion) lies strictly inside the tile's extended box (own box + halo):
//     every point of the cloud in that ball is then in the tile, so its candidates, plane,
//     normal and ring are the single-machine ones;
//   * normals need every own point exact; fans need that too and that no inexact point could
//     have an own point among its candidates (its candidate ball does not reach the own box),
//     so that every triangle with an own corner is produced exactly as on one machine;
//   * smoothing (S Jacobi steps) needs every point within S - 1 ring hops of an own point
//     exact; reduction needs the own points' k-nearest balls inside the extended box.
//
// The k'-th distances come with the neighbourhoods (computeNeighbourhoodsWhere) for normals,
// fans and smoothing, so the check costs no search of its own; reduction, whose rings are its
// own, keeps verifyTile below.
//
// `halo_failures` counts the points that break the rule; the driver widens the halo and runs
// the tile again when it is not 0.

#include "common.h"

#include "pointcloud/fans.h"
#include "pointcloud/io.h"
#include "pointcloud/knn.h"
#include "pointcloud/neighbourhood.h"
#include "pointcloud/neighbourhood_where.h"
#include "pointcloud/normals.h"
#include "pointcloud/orientation.h"
#include "pointcloud/ply_vertices.h"
#include "pointcloud/reduction.h"
#include "pointcloud/smoothing.h"
#include "pointcloud/tile_pipeline.h"

#include <pybind11/stl.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <future>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

namespace pf::python {

namespace {

using namespace pointcloud;
using Box = std::array<double, 3>;

/// tile_reduce runs the deletion to this share of keep * (tile points), below the own target
/// (own points are about the same share of the tile's points as kept ones, and the halo border
/// keeps a few more), then takes back the own points deleted last: the result is exactly
/// round(keep * own) own points unless the border kept more than 1 / 0.8 of its share.
constexpr double kReduceOvershoot = 0.8;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// The points and boxes of one tile, checked.
struct Tile {
  PointCloud cloud;
  std::vector<bool> own;
  Box extLo{}, extHi{}, ownLo{}, ownHi{};
  std::size_t ownCount = 0;
};

Tile makeTile(const py::object& positions, const py::object& own, const Box& extLo,
              const Box& extHi, const Box& ownLo, const Box& ownHi) {
  Tile t;
  t.cloud.positions = rowsFromNumpy<double>(positions, "tile positions");
  t.own = maskFromPython(own, t.cloud.size(), "tile own mask");
  if (t.own.empty()) t.own.assign(t.cloud.size(), true);
  t.extLo = extLo;
  t.extHi = extHi;
  t.ownLo = ownLo;
  t.ownHi = ownHi;
  t.ownCount = std::size_t(std::count(t.own.begin(), t.own.end(), true));
  for (std::size_t i = 0; i < t.cloud.size(); ++i)
    for (int a = 0; a < 3; ++a) {
      const double v = t.cloud.positions[i][a];
      if (!std::isfinite(v))
        throw InputError("tile positions: point " + std::to_string(i) +
                         ": coordinate is not finite");
      if (v < extLo[a] || v > extHi[a])
        throw InputError("tile positions: point " + std::to_string(i) +
                         " lies outside the tile's extended box");
    }
  return t;
}

/// Distance from p (inside the extended box) to the nearest face of the box that has space
/// beyond it; infinite where the box is unbounded on every side.
double distanceToOutside(const Eigen::Vector3d& p, const Tile& t) {
  double d = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::isfinite(t.extLo[a])) d = std::min(d, p[a] - t.extLo[a]);
    if (std::isfinite(t.extHi[a])) d = std::min(d, t.extHi[a] - p[a]);
  }
  return d;
}

/// Which tile points are exact (the ball through the k-th nearest other tile point lies strictly
/// inside the extended box), and per point a radius: the k-th distance itself for the points
/// that are not exact (infinite when the tile has fewer than k others), an upper bound on it for
/// the exact ones.
struct Verification {
  std::vector<std::uint8_t> exact;
  std::vector<double> radius;
};

/// Most points of a tile lie deep inside it, where exactness needs no search: on a grid of cell
/// h, the 27 cells around a point's cell lie within 2 sqrt(3) h of it, so when they hold k + 1
/// points (itself and k others) its k-th distance is at most that, and it is exact when that is
/// less than its distance to the outside. Only the points this leaves undecided (near the
/// outside, or in sparse parts) are queried in a kd-tree. On a 10^6-point terrain tile that is
/// a few per cent of the points, and the verification fell from 3.3 s (a kNN query for every
/// point, bench/python/bench_distributed.py) to a fraction of that.
Verification verifyTile(const Tile& t, int k, int threads) {
  const auto& positions = t.cloud.positions;
  const std::size_t n = positions.size();
  Verification v;
  v.exact.assign(n, 0);
  v.radius.assign(n, std::numeric_limits<double>::infinity());
  std::vector<double> outside(n);
  for (std::size_t i = 0; i < n; ++i) outside[i] = distanceToOutside(positions[i], t);
  std::vector<std::uint8_t> decided(n, 0);
  if (k >= 1 && n > std::size_t(k)) {
    // Cell size: twice the mean spacing of a surface through the tile's box (its two largest
    // extents), so that a block of 3 x 3 cells across the surface holds about 36 points.
    Eigen::Vector3d lo = positions[0], hi = positions[0];
    for (const auto& p : positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    Eigen::Vector3d extent = hi - lo;
    std::sort(extent.data(), extent.data() + 3);
    double h = 2.0 * std::sqrt(extent[2] * extent[1] / double(n));
    // Cell coordinates must fit 21 bits each.
    h = std::max(h, extent[2] / double((1 << 21) - 2));
    if (std::isfinite(h) && h > 0) {
      auto cell = [&](const Eigen::Vector3d& p) {
        std::uint64_t key = 0;
        for (int a = 0; a < 3; ++a)
          key = (key << 21) | std::uint64_t(std::floor((p[a] - lo[a]) / h) + 1);
        return key;
      };
      std::unordered_map<std::uint64_t, std::uint32_t> count, block;
      count.reserve(n / 4 + 1);
      std::vector<std::uint64_t> keys(n);
      for (std::size_t i = 0; i < n; ++i) ++count[keys[i] = cell(positions[i])];
      block.reserve(count.size());
      const std::uint64_t mask = (std::uint64_t(1) << 21) - 1;
      for (const auto& [key, c] : count) {
        std::uint32_t sum = 0;
        const std::int64_t x = std::int64_t(key >> 42), y = std::int64_t((key >> 21) & mask),
                           z = std::int64_t(key & mask);
        for (std::int64_t dx = -1; dx <= 1; ++dx)
          for (std::int64_t dy = -1; dy <= 1; ++dy)
            for (std::int64_t dz = -1; dz <= 1; ++dz) {
              const auto it = count.find((std::uint64_t(x + dx) << 42) |
                                         (std::uint64_t(y + dy) << 21) | std::uint64_t(z + dz));
              if (it != count.end()) sum += it->second;
            }
        block.emplace(key, sum);
      }
      const double bound = 2.0 * std::sqrt(3.0) * h;
      for (std::size_t i = 0; i < n; ++i)
        if (block[keys[i]] >= std::uint32_t(k) + 1 && bound < outside[i]) {
          v.exact[i] = decided[i] = 1;
          v.radius[i] = bound;
        }
    }
    if (std::count(decided.begin(), decided.end(), 0) > 0) {
      const KnnIndex index(positions, threads);
      KnnScratch scratch;
      std::vector<Neighbour> found;
      for (std::size_t i = 0; i < n; ++i) {
        if (decided[i]) continue;
        index.nearestOfPoint(std::uint32_t(i), k, found, scratch);
        if (found.size() == std::size_t(k)) v.radius[i] = std::sqrt(found.back().squaredDistance);
      }
    }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!decided[i]) v.exact[i] = (std::isinf(outside[i]) || v.radius[i] < outside[i]) ? 1 : 0;
  return v;
}

std::size_t ownNotExact(const Tile& t, const std::vector<std::uint8_t>& exact) {
  std::size_t failures = 0;
  for (std::size_t i = 0; i < exact.size(); ++i)
    if (t.own[i] && !exact[i]) ++failures;
  return failures;
}

/// The one-call pipeline of pointcloud/tile_pipeline.h on a tile, as the driver's dict.
py::dict tileFans(const py::object& positions, const py::object& own, const Box& extLo,
                  const Box& extHi, const Box& ownLo, const Box& ownHi,
                  const NeighbourhoodOptions& nopts, bool fans, const py::object& ids) {
  std::vector<Eigen::Vector3d> points = rowsFromNumpy<double>(positions, "tile positions");
  std::vector<bool> mask = maskFromPython(own, points.size(), "tile own mask");
  std::vector<std::uint8_t> ownFlags(points.size(), 1);
  if (!mask.empty())
    for (std::size_t i = 0; i < points.size(); ++i) ownFlags[i] = mask[i] ? 1 : 0;
  TileFanOptions options;
  options.neighbourhood = nopts;
  options.fans = fans;
  for (int a = 0; a < 3; ++a) {
    options.extended.lo[a] = extLo[a], options.extended.hi[a] = extHi[a];
    options.own.lo[a] = ownLo[a], options.own.hi[a] = ownHi[a];
  }
  std::vector<std::int64_t> globalIds;
  if (!ids.is_none()) {
    auto array = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(ids);
    if (!array || array.ndim() != 1 || std::size_t(array.shape(0)) != points.size())
      throw InputError("tile ids: expected one int64 index per tile point");
    globalIds.assign(array.data(), array.data() + points.size());
    for (std::size_t i = 0; i < globalIds.size(); ++i)
      if (globalIds[i] < 0 || globalIds[i] > std::numeric_limits<std::int32_t>::max())
        throw InputError("tile ids: index " + std::to_string(globalIds[i]) +
                         " does not fit a PLY face list's int");
  }
  TileFanResult r;
  std::vector<std::uint8_t> faces;
  std::vector<std::pair<std::int32_t, std::size_t>> runs;
  std::vector<double> top;
  {
    py::gil_scoped_release release;
    r = computeTileFans(points, ownFlags, options);
    // Each piece's highest own point: the root of the orientation across tiles.
    top.assign(r.components, -std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < points.size(); ++i)
      if (ownFlags[i] && r.labels[i] >= 0)
        top[std::size_t(r.labels[i])] = std::max(top[std::size_t(r.labels[i])], points[i].z());
    if (fans && !globalIds.empty()) {
      // The output's face records (uchar 3, three little-endian int32 global indices), grouped
      // by the piece of the triangle's smallest corner so that a flipped piece is one run.
      std::vector<std::size_t> start(r.components + 1, 0);
      std::vector<std::int32_t> label(r.triangles.size());
      for (std::size_t f = 0; f < r.triangles.size(); ++f) {
        const Triangle& t = r.triangles[f];
        label[f] = r.labels[std::min({t[0], t[1], t[2]})];
        ++start[std::size_t(label[f]) + 1];
      }
      for (std::size_t c = 0; c < r.components; ++c) {
        if (start[c + 1]) runs.emplace_back(std::int32_t(c), start[c + 1]);
        start[c + 1] += start[c];
      }
      constexpr std::size_t kRecord = 1 + 3 * sizeof(std::int32_t);
      faces.resize(r.triangles.size() * kRecord);
      for (std::size_t f = 0; f < r.triangles.size(); ++f) {
        std::uint8_t* at = faces.data() + kRecord * start[std::size_t(label[f])]++;
        at[0] = 3;
        for (int c = 0; c < 3; ++c) {
          const std::int32_t v = std::int32_t(globalIds[r.triangles[f][c]]);
          std::memcpy(at + 1 + c * sizeof(v), &v, sizeof(v));  // x86-64 and ARM: little-endian
        }
      }
    }
  }
  py::dict out;
  const auto n = static_cast<py::ssize_t>(points.size());
  out["halo_failures"] = r.haloFailures;
  out["components"] = r.components;
  py::dict seconds(py::arg("sort") = r.secondsSort,
                   py::arg("neighbourhoods") = r.secondsNeighbourhoods,
                   py::arg("orientation") = r.secondsOrientation);
  if (fans) seconds["fans"] = r.secondsFans;
  out["seconds"] = seconds;
  out["boundary"] = moveToNumpy<std::uint8_t>(std::move(r.boundary), {n});
  out["normals"] = moveRowsToNumpy<float>(std::move(r.normals));
  out["exact"] = moveToNumpy<std::uint8_t>(std::move(r.exact), {n});
  out["computed"] = moveToNumpy<std::uint8_t>(std::move(r.computed), {n});
  out["labels"] = moveToNumpy<std::int32_t>(std::move(r.labels), {n});
  out["piece_top"] = moveToNumpy<double>(std::move(top), {py::ssize_t(r.components)});
  if (fans) {
    out["triangles_before_dedup"] = r.trianglesBeforeDedup;
    out["face_runs"] = runs;
    const auto bytes = static_cast<py::ssize_t>(faces.size());
    out["faces"] = moveToNumpy<std::uint8_t>(std::move(faces), {bytes});
    const auto count = static_cast<py::ssize_t>(r.triangles.size());
    out["triangles"] = moveToNumpy<std::uint32_t>(std::move(r.triangles), {count, 3});
  }
  return out;
}

/// An optional (n, 3) float32 argument of `function` named `what`: false for None, else `out`
/// holds it (checked).
using FloatRows = py::array_t<float, py::array::c_style | py::array::forcecast>;
bool optionalRows(const py::object& a, std::size_t n, const char* function, const char* what,
                  FloatRows& out) {
  if (a.is_none()) return false;
  out = FloatRows::ensure(a);
  if (!out || out.ndim() != 2 || out.shape(1) != 3 || std::size_t(out.shape(0)) != n)
    throw InputError(std::string(function) + ": " + what + " must be (n, 3)");
  return true;
}

/// The tile record (distributed._record_dtype), packed: id int64, owner int32, rank uint32,
/// pos 3 x float64, then normal and colour 3 x float32 where the input has them. tile_records
/// and tile_gather give a tile's points as these.
std::size_t partitionRecordSize(bool normals, bool colors) {
  return 40 + (normals ? 12 : 0) + (colors ? 12 : 0);
}
void fillPartitionRecord(std::uint8_t* dst, std::int64_t id, std::int32_t owner, std::uint32_t rank,
                         const double* position, const float* normal, const float* colour) {
  std::memcpy(dst, &id, 8);
  std::memcpy(dst + 8, &owner, 4);
  std::memcpy(dst + 12, &rank, 4);
  std::memcpy(dst + 16, position, 24);
  std::size_t at = 40;
  if (normal) std::memcpy(dst + at, normal, 12), at += 12;
  if (colour) std::memcpy(dst + at, colour, 12);
}

/// The partition file's records, shorter than the tile records they become: a chunk's block
/// for tile t holds t's own points (index in the chunk uint32, pos, [normal], [colour]: the
/// owner is t and the rank the record's place in the block) and then its halo copies (index in
/// the chunk, owner int32, rank uint32, pos, ...), each ascending. 28 and 36 bytes instead of 40
/// without normals and colours: at 10^8 points the partition writes, and the tiles read, 1.1 GB
/// less.
struct RunRecords {
  std::size_t extras = 0;  // bytes of normal and colour
  std::size_t own() const { return 28 + extras; }
  std::size_t halo() const { return 36 + extras; }
  static void extra(std::uint8_t* dst, const float* normal, const float* colour) {
    if (normal) std::memcpy(dst, normal, 12), dst += 12;
    if (colour) std::memcpy(dst, colour, 12);
  }
  static void fillOwn(std::uint8_t* dst, std::uint32_t index, const double* position,
                      const float* normal, const float* colour) {
    std::memcpy(dst, &index, 4);
    std::memcpy(dst + 4, position, 24);
    extra(dst + 28, normal, colour);
  }
  static void fillHalo(std::uint8_t* dst, std::uint32_t index, std::int32_t owner,
                       std::uint32_t rank, const double* position, const float* normal,
                       const float* colour) {
    std::memcpy(dst, &index, 4);
    std::memcpy(dst + 4, &owner, 4);
    std::memcpy(dst + 8, &rank, 4);
    std::memcpy(dst + 12, position, 24);
    extra(dst + 36, normal, colour);
  }
};

/// All `bytes` of `data` at byte `offset` of the open file `fd` (`path` names it in errors).
void writeAllAt(int fd, const std::string& path, const std::uint8_t* data, std::size_t bytes,
                off_t offset) {
  for (std::size_t done = 0; done < bytes;) {
    const ssize_t w = ::pwrite(fd, data + done, bytes - done, offset + off_t(done));
    if (w < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
    }
    done += std::size_t(w);
  }
}

/// A descriptor closed when it goes out of scope (-1: none, e.g. an open that failed).
struct Descriptor {
  int fd = -1;
  explicit Descriptor(int descriptor) : fd(descriptor) {}
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  ~Descriptor() {
    if (fd >= 0) ::close(fd);
  }
};

/// Memory on whole pages, as O_DIRECT reads and writes need it (BlockReader, RangeWriter).
constexpr std::size_t kPageBytes = 4096;
struct FreeAligned {
  void operator()(std::uint8_t* p) const { std::free(p); }
};
using AlignedBytes = std::unique_ptr<std::uint8_t, FreeAligned>;
AlignedBytes alignedBytes(std::size_t bytes) {
  void* memory = nullptr;
  if (::posix_memalign(&memory, kPageBytes, bytes) != 0) throw std::bad_alloc();
  return AlignedBytes(static_cast<std::uint8_t*>(memory));
}

/// A file opened for writing, closed when it goes out of scope.
struct OutputFile {
  std::string path;
  int fd = -1;
  OutputFile(std::string file, int flags) : path(std::move(file)) {
    fd = ::open(path.c_str(), flags, 0644);
    if (fd < 0) throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
  }
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  ~OutputFile() { ::close(fd); }
  /// All `bytes` of `data` at byte `offset`.
  void writeAt(const std::uint8_t* data, std::size_t bytes, off_t offset) const {
    writeAllAt(fd, path, data, bytes, offset);
  }
};

/// Bytes [a, b) of a file: mapped, or with `direct` read past the page cache (O_DIRECT: the
/// whole pages covering them, into a page-aligned buffer the thread keeps) where the file
/// system allows it. The partition's files are written past it on a machine whose fresh
/// page-cache pages are faults in its host (RangeWriter); reading them through it would make
/// those pages after all. Throws InputError when the file is shorter than b.
class BlockReader {
 public:
  BlockReader(const std::string& path, std::int64_t a, std::int64_t b, bool direct) {
    const Descriptor file(direct ? ::open(path.c_str(), O_RDONLY | O_DIRECT) : -1);
    if (file.fd >= 0) {
      const auto page = std::int64_t(kPageBytes);
      const std::int64_t first = a / page * page, last = (b + page - 1) / page * page;
      const auto bytes = std::size_t(last - first);
      thread_local AlignedBytes buffer;
      thread_local std::size_t capacity = 0;
      if (capacity < bytes) {
        buffer = alignedBytes(bytes);
        capacity = bytes;
      }
      std::size_t done = 0;
      while (done < bytes) {
        const ssize_t got =
            ::pread(file.fd, buffer.get() + done, bytes - done, off_t(first) + off_t(done));
        if (got < 0 && errno == EINTR) continue;
        if (got < 0) throw InputError(path + ": cannot be read (" + std::strerror(errno) + ")");
        if (got == 0) break;  // the end of the file
        done += std::size_t(got);
      }
      if (std::int64_t(done) < b - first)
        throw InputError(path + ": " + std::to_string(first + std::int64_t(done)) +
                         " bytes, shorter than its blocks (" + std::to_string(b) + ")");
      data_ = buffer.get() + (a - first);
      return;
    }
    mapped_ = std::make_unique<pointcloud::FileBytes>(path);
    if (mapped_->size() < std::uint64_t(b))
      throw InputError(path + ": " + std::to_string(mapped_->size()) +
                       " bytes, shorter than its blocks (" + std::to_string(b) + ")");
    data_ = reinterpret_cast<const std::uint8_t*>(mapped_->data()) + a;
  }
  /// The first of the bytes (valid while this reader and, after a direct read, until the
  /// thread's next direct read).
  const std::uint8_t* data() const { return data_; }

 private:
  std::unique_ptr<pointcloud::FileBytes> mapped_;
  const std::uint8_t* data_ = nullptr;
};

/// One contiguous byte range of a file written front to back, its 4 KiB-aligned middle with
/// O_DIRECT (from an aligned buffer of its own) and the unaligned head and tail through the page
/// cache; all of it through the page cache where `direct` is false or the file system refuses
/// O_DIRECT. Why: on a virtual machine whose kernel reports free pages to its host (free page
/// reporting), every fresh page of the page cache is a fault in the host: the write stage's
/// 2.4 GB of vertices at 10^8 points ran at some 160 MB/s into the page cache after the page
/// cache was dropped, 2 GB/s and more with O_DIRECT (a 2.4 GB probe: 15.0 s against 0.8 s).
/// The head and tail pages are shared with the neighbouring ranges, which other tasks write:
/// through the page cache, the kernel merges them. An O_DIRECT write returns when the disk has
/// the bytes, so each full buffer is written by another thread while the caller fills the next
/// one (two buffers): at 10^8 points a write task's wall time was 1.75x its CPU time (7.9e-8
/// against 4.5e-8 s a point), the difference the disk's, waited for buffer after buffer.
/// finish() waits for the last write and reports its error; without it (an exception on the
/// way out) the destructor still waits, so no write outlives its buffer.
class RangeWriter {
 public:
  RangeWriter(const std::string& path, std::int64_t offset, std::int64_t length, bool direct)
      : out_(path, O_WRONLY), at_(offset) {
    const auto page = std::int64_t(kPageBytes);
    const std::int64_t first = (offset + page - 1) / page * page;
    const std::int64_t last = (offset + length) / page * page;
    if (!direct || last - first < kMinDirect) return;
    direct_.fd = ::open(path.c_str(), O_WRONLY | O_DIRECT);
    if (direct_.fd < 0) return;  // not on this file system: the page cache for all of it
    buffers_ = {alignedBytes(kBuffer), alignedBytes(kBuffer)};
    first_ = first;
    last_ = last;
  }

  RangeWriter(const RangeWriter&) = delete;
  RangeWriter& operator=(const RangeWriter&) = delete;
  ~RangeWriter() {
    if (pending_.valid()) pending_.wait();
  }

  /// The next `bytes` of the range.
  void append(const std::uint8_t* data, std::size_t bytes) {
    while (bytes > 0) {
      std::size_t take = bytes;
      if (at_ < first_ || at_ >= last_) {
        if (at_ < first_) take = std::min<std::size_t>(take, std::size_t(first_ - at_));
        out_.writeAt(data, take, off_t(at_));
      } else {
        take = std::min({take, std::size_t(last_ - at_), kBuffer - fill_});
        std::memcpy(buffers_[current_].get() + fill_, data, take);
        fill_ += take;
        if (fill_ == kBuffer || at_ + std::int64_t(take) == last_) flush(at_ + std::int64_t(take));
      }
      at_ += std::int64_t(take);
      data += take;
      bytes -= take;
    }
  }

  /// Waits for the direct write still under way; throws its error.
  void finish() {
    if (pending_.valid()) pending_.get();
  }

 private:
  static constexpr std::size_t kBuffer = std::size_t(1) << 22;
  static constexpr std::int64_t kMinDirect = 1 << 16;  // smaller middles: not worth a descriptor
  // The current buffer's bytes end at file offset `end` (aligned: the buffers fill from an
  // aligned offset, in whole buffers, up to last_). Written by another thread once the write
  // of the other buffer is done; the caller goes on filling that one.
  void flush(std::int64_t end) {
    finish();
    const std::uint8_t* data = buffers_[current_].get();
    const std::size_t bytes = fill_;
    const int fd = direct_.fd;
    const std::string* path = &out_.path;
    pending_ = std::async(std::launch::async, [fd, path, data, bytes, end] {
      writeAllAt(fd, *path, data, bytes, off_t(end - std::int64_t(bytes)));
    });
    current_ = 1 - current_;
    fill_ = 0;
  }

  OutputFile out_;
  Descriptor direct_{-1};
  std::array<AlignedBytes, 2> buffers_;
  std::size_t current_ = 0, fill_ = 0;
  std::future<void> pending_;  // the write of buffers_[1 - current_], if one is under way
  std::int64_t at_ = 0;
  // The aligned middle [first_, last_) goes through buffers_ (empty: no direct part).
  std::int64_t first_ = 0, last_ = 0;
};

/// The kd split of the driver (pointfan.tiling.KdTiles.nodes): rows (axis, value, left, right),
/// leaves with axis -1 and the tile in `left`; x < value goes left.
struct KdNodes {
  std::vector<std::array<double, 4>> rows;
  // The same tree for owners(): per node its axis, value and two children (left, right), a
  // leaf being a node whose children are itself, so that every point takes `depth` steps.
  std::vector<std::int32_t> axis, kids, tile;
  std::vector<double> value;
  int depth = 0;

  /// Fills axis, kids, tile, value and depth from rows (checked by kdNodes).
  void flatten() {
    const std::size_t m = rows.size();
    axis.assign(m, 0);
    kids.assign(2 * m, 0);
    tile.assign(m, -1);
    value.assign(m, 0.0);
    std::vector<std::pair<std::size_t, int>> stack{{0, 0}};
    std::vector<std::uint8_t> seen(m, 0);
    depth = 0;
    while (!stack.empty()) {
      const auto [node, d] = stack.back();
      stack.pop_back();
      if (seen[node]++) throw InputError("tile nodes: a node is reached twice (not a tree)");
      const auto& r = rows[node];
      if (r[0] < 0) {
        kids[2 * node] = kids[2 * node + 1] = std::int32_t(node);
        tile[node] = std::int32_t(r[2]);
        depth = std::max(depth, d);
        continue;
      }
      axis[node] = std::int32_t(r[0]);
      value[node] = r[1];
      kids[2 * node] = std::int32_t(r[2]);
      kids[2 * node + 1] = std::int32_t(r[3]);
      stack.push_back({std::size_t(r[2]), d + 1});
      stack.push_back({std::size_t(r[3]), d + 1});
    }
  }

  /// The tile owning p[i] for i < n (x < value goes left) into out, eight points at a time
  /// through the same number of steps: no branch on the way down, and eight independent chains
  /// of loads for the core to overlap. One point at a time, with a branch per level, took
  /// 73 ns a point at 100 tiles, most of tile_partition's time and a third of a write task's.
  void owners(const Eigen::Vector3d* p, std::size_t n, std::int32_t* out) const {
    constexpr std::size_t kLanes = 8;
    std::size_t i = 0;
    const auto step = [&](std::int32_t k, const Eigen::Vector3d& q) {
      return kids[2 * std::size_t(k) + !(q[axis[std::size_t(k)]] < value[std::size_t(k)])];
    };
    for (; i + kLanes <= n; i += kLanes) {
      std::int32_t node[kLanes] = {};
      for (int d = 0; d < depth; ++d)
        for (std::size_t j = 0; j < kLanes; ++j) node[j] = step(node[j], p[i + j]);
      for (std::size_t j = 0; j < kLanes; ++j) out[i + j] = tile[std::size_t(node[j])];
    }
    for (; i < n; ++i) {
      std::int32_t node = 0;
      for (int d = 0; d < depth; ++d) node = step(node, p[i]);
      out[i] = tile[std::size_t(node)];
    }
  }

  /// Calls visit(t) for every leaf whose region lies within `reach` of p along every split on
  /// the way to it (a superset of the tiles whose box grown by `reach` holds p).
  template <typename Visit>
  void near(const Eigen::Vector3d& p, double reach, std::size_t node, Visit&& visit) const {
    const auto& r = rows[node];
    if (r[0] < 0) {
      visit(std::int32_t(r[2]));
      return;
    }
    const double x = p[int(r[0])];
    if (x < r[1] + reach) near(p, reach, std::size_t(r[2]), visit);
    if (x >= r[1] - reach) near(p, reach, std::size_t(r[3]), visit);
  }
};

KdNodes kdNodes(const py::handle& nodes) {
  auto array = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(nodes);
  if (!array || array.ndim() != 2 || array.shape(1) != 4 || array.shape(0) < 1)
    throw InputError("tile nodes: expected an array of shape (m, 4)");
  KdNodes kd;
  kd.rows.resize(std::size_t(array.shape(0)));
  std::memcpy(static_cast<void*>(kd.rows.data()), array.data(),
              kd.rows.size() * sizeof(kd.rows[0]));
  const double m = double(kd.rows.size());
  for (const auto& r : kd.rows)
    if (r[0] >= 3 || (r[0] >= 0 && (!(r[2] > 0 && r[2] < m) || !(r[3] > 0 && r[3] < m))) ||
        (r[0] < 0 && r[2] < 0))
      throw InputError("tile nodes: a row does not describe a kd split");
  kd.flatten();
  return kd;
}

/// pointfan.tiling.kd_split in one pass per level (see its docs): the split values as NumPy's
/// quantile and median give them, to the bit (the linear interpolation of numpy 1.24's
/// _lerp, two order statistics found by nth_element). In Python (a mask and two copies of the
/// sample per node, np.quantile's own copy and partition) it took 107 ms for 220,000 sample
/// points and 100 tiles, 14x its time at a tenth of the points; this takes a few ms.
struct KdSplit {
  std::vector<std::array<double, 4>> nodes;
  std::vector<Box> lo, hi;
  std::vector<Eigen::Vector3d> points;
  std::vector<double> values;

  /// The k-th and (k+1)-th smallest of values[0, m) (k + 1 < m), reordering them.
  std::pair<double, double> orderPair(std::size_t m, std::size_t k) {
    std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(k),
                     values.begin() + std::ptrdiff_t(m));
    const double a = values[k];
    const double b = *std::min_element(values.begin() + std::ptrdiff_t(k + 1),
                                       values.begin() + std::ptrdiff_t(m));
    return {a, b};
  }

  std::size_t leaf(std::size_t me, const Box& l, const Box& h) {
    nodes[me] = {-1.0, 0.0, double(lo.size()), 0.0};
    lo.push_back(l);
    hi.push_back(h);
    return me;
  }

  std::size_t build(std::size_t b, std::size_t e, const Box& l, const Box& h, long t) {
    const std::size_t me = nodes.size();
    nodes.push_back({-1.0, 0.0, 0.0, 0.0});
    const std::size_t m = e - b;
    if (t == 1 || m < 2) return leaf(me, l, h);
    Eigen::Vector3d mn = points[b], mx = points[b];
    for (std::size_t i = b + 1; i < e; ++i) {
      mn = mn.cwiseMin(points[i]);
      mx = mx.cwiseMax(points[i]);
    }
    const Eigen::Vector3d extent = mx - mn;
    int axis = 0;  // the first largest, as np.argmax
    for (int a = 1; a < 3; ++a)
      if (extent[a] > extent[axis]) axis = a;
    const long leftT = t / 2;
    const auto column = [&] {
      values.resize(m);
      for (std::size_t i = 0; i < m; ++i) values[i] = points[b + i][axis];
    };
    const auto countLeft = [&](double v) {
      std::size_t n = 0;
      for (std::size_t i = b; i < e; ++i) n += points[i][axis] < v;
      return n;
    };
    // np.quantile(column, leftT / t), method linear.
    const double q = double(leftT) / double(t);
    const double virtualIndex = double(m - 1) * q;
    const double previous = std::floor(virtualIndex);
    const double gamma = virtualIndex - previous;
    column();
    const auto [x0, x1] = orderPair(m, std::size_t(previous));
    const double diff = x1 - x0;
    double value = x0 + diff * gamma;
    if (gamma >= 0.5) value = x1 - diff * (1 - gamma);
    std::size_t nLeft = countLeft(value);
    if (nLeft == 0 || nLeft == m) {
      // np.median(column): the middle value, or the mean of the two middle ones.
      column();
      if (m % 2 == 1) {
        std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(m / 2), values.end());
        value = values[m / 2];
      } else {
        const auto [a, c] = orderPair(m, m / 2 - 1);
        value = (a + c) / 2.0;
      }
      nLeft = countLeft(value);
      if (nLeft == 0) return leaf(me, l, h);  // all equal along the axis: nothing to split on
    }
    // The order within a box changes no split value: an unstable partition will do.
    std::partition(points.begin() + std::ptrdiff_t(b), points.begin() + std::ptrdiff_t(e),
                   [&](const Eigen::Vector3d& p) { return p[axis] < value; });
    Box leftHi = h, rightLo = l;
    leftHi[std::size_t(axis)] = value;
    rightLo[std::size_t(axis)] = value;
    const std::size_t left = build(b, b + nLeft, l, leftHi, leftT);
    const std::size_t right = build(b + nLeft, e, rightLo, h, t - leftT);
    nodes[me] = {double(axis), value, double(left), double(right)};
    return me;
  }
};

/// The chunk of input a range entry (tile_partition_range, tile_vertices_range) reads, kept by
/// the worker thread from call to call (its contents never outlive a call): some 50 MB per chunk
/// of 2 x 10^6 points that would otherwise be fresh memory every time, which on this project's
/// virtual machine faults in the host as well (free page reporting).
pointcloud::PointCloud& chunkScratch() {
  thread_local pointcloud::PointCloud chunk;
  return chunk;
}

/// One chunk's partition (tile_partition, tile_partition_range): the owner and rank of every
/// point, the counts per tile (own points, halo copies) and the members' offsets, and either the
/// members and, with `file`, their records written there and each tile's bytes. `part`'s
/// vectors keep their storage from call to call (a thread_local one: no fresh memory per chunk).
struct ChunkPartition {
  std::vector<std::int32_t> owner;
  std::vector<std::uint32_t> rank;
  std::vector<std::int64_t> counts, offsets, members, bytes;
  std::vector<std::vector<std::int64_t>> halo;  // per tile its halo copies' points, ascending
};

void partitionChunk(const Eigen::Vector3d* points, std::size_t n, const float* nrm,
                    const float* col, const KdNodes& kd, const std::vector<Eigen::Vector3d>& lo,
                    const std::vector<Eigen::Vector3d>& hi, const std::string& file,
                    ChunkPartition& part, bool direct = false) {
  const std::size_t tiles = lo.size();
  part.owner.resize(n);
  part.rank.resize(n);
  part.counts.assign(2 * tiles, 0);
  part.offsets.assign(tiles + 1, 0);
  part.members.clear();
  part.bytes.assign(file.empty() ? 0 : tiles + 1, 0);
  auto& halo = part.halo;
  halo.resize(tiles);
  for (auto& h : halo) h.clear();
  // The halo copies: the tiles whose extended box holds the point, found by walking the
  // split with the largest margin of any tile's extended box beyond its cell.
  double margin = 0;
  std::vector<Eigen::Vector3d> cellLo(tiles, Eigen::Vector3d::Constant(-HUGE_VAL)),
      cellHi(tiles, Eigen::Vector3d::Constant(HUGE_VAL));
  {
    std::function<void(std::size_t, Eigen::Vector3d, Eigen::Vector3d)> walk =
        [&](std::size_t node, Eigen::Vector3d l, Eigen::Vector3d h) {
          const auto& r = kd.rows[node];
          if (r[0] < 0) {
            const std::size_t t = std::size_t(r[2]);
            if (t < tiles) cellLo[t] = l, cellHi[t] = h;
            return;
          }
          const int axis = int(r[0]);
          Eigen::Vector3d lh = h, rl = l;
          lh[axis] = r[1];
          rl[axis] = r[1];
          walk(std::size_t(r[2]), l, lh);
          walk(std::size_t(r[3]), rl, h);
        };
    walk(0, cellLo[0], cellHi[0]);
    for (std::size_t t = 0; t < tiles; ++t)
      for (int a = 0; a < 3; ++a) {
        if (std::isfinite(cellLo[t][a]) && std::isfinite(lo[t][a]))
          margin = std::max(margin, cellLo[t][a] - lo[t][a]);
        if (std::isfinite(cellHi[t][a]) && std::isfinite(hi[t][a]))
          margin = std::max(margin, hi[t][a] - cellHi[t][a]);
      }
  }
  // Only a point within the margin of its own cell's faces can lie in another tile's
  // extended box (the cells tile space, and every extended box reaches at most the
  // margin beyond its cell): the halo walk runs for those alone, a few per cent of the
  // points. Walking every point (in one descent with its owner's) took 0.20 s per chunk
  // of 2 x 10^6 terrain points at 100 tiles, two descents 0.33 s.
  std::vector<std::int32_t> near;
  kd.owners(points, n, part.owner.data());
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = points[i];
    const std::int32_t t = part.owner[i];
    if (t < 0 || std::size_t(t) >= tiles)
      throw InputError("tile nodes: a leaf names tile " + std::to_string(t) + " of " +
                       std::to_string(tiles));
    part.rank[i] = std::uint32_t(part.counts[2 * std::size_t(t)]++);
    const Eigen::Vector3d inside =
        (p - cellLo[std::size_t(t)]).cwiseMin(cellHi[std::size_t(t)] - p);
    if (inside.minCoeff() > margin) continue;
    near.clear();
    kd.near(p, margin, 0, [&](std::int32_t u) { near.push_back(u); });
    for (const std::int32_t u : near) {
      if (u == t || u < 0 || std::size_t(u) >= tiles) continue;
      const auto& l = lo[std::size_t(u)];
      const auto& h = hi[std::size_t(u)];
      if (p.x() >= l.x() && p.y() >= l.y() && p.z() >= l.z() && p.x() <= h.x() && p.y() <= h.y() &&
          p.z() <= h.z()) {
        halo[std::size_t(u)].push_back(std::int64_t(i));
      }
    }
  }
  // Members: per tile its own points, then its halo copies, each ascending.
  std::vector<std::int64_t> cursor(tiles);
  for (std::size_t t = 0; t < tiles; ++t) {
    part.counts[2 * t + 1] = std::int64_t(halo[t].size());
    part.offsets[t + 1] = part.offsets[t] + part.counts[2 * t] + part.counts[2 * t + 1];
    cursor[t] = part.offsets[t];
  }
  part.members.resize(std::size_t(part.offsets[tiles]));
  for (std::size_t i = 0; i < n; ++i)
    part.members[std::size_t(cursor[std::size_t(part.owner[i])]++)] = std::int64_t(i);
  for (std::size_t t = 0; t < tiles; ++t)
    std::copy(halo[t].begin(), halo[t].end(), part.members.begin() + cursor[t]);
  if (file.empty()) return;
  // The members' records in their order, tile after tile, into one sequential writer
  // (RangeWriter: writes of 4 MiB past the page cache, the disk writing one buffer while the
  // next is filled). The chunk's points are read in that order, at random, each asked for a
  // few records ahead. Why not one run a tile, each record appended to its tile's run in the
  // chunk's order (the points read in order; before 2026-12-21): then every run ended in a
  // partial block written at the end, and the runs' cache footprint, partial pages and small
  // writes grew with the tiles. The 50 chunks of 2 x 10^6 terrain points at 100 tiles,
  // partitioned by two processes at once (bench/distributed/partition.py, rounds alternating
  // between the two builds): 3.2-3.5 s that way, 2.7-3.3 s this way (one process's loop over
  // the records: 30-35 ns a point at 10 tiles and at 100; page-cache writes would be faster
  // here but for the faults in the host, see RangeWriter).
  if (n > std::size_t(UINT32_MAX))
    throw InputError("tile_partition: a chunk of more than 2^32 points");
  const RunRecords rec{(nrm ? 12u : 0u) + (col ? 12u : 0u)};
  std::int64_t at = 0;
  for (std::size_t t = 0; t < tiles; ++t) {
    part.bytes[t] = at;
    at += part.counts[2 * t] * std::int64_t(rec.own()) +
          part.counts[2 * t + 1] * std::int64_t(rec.halo());
  }
  part.bytes[tiles] = at;
  const OutputFile out(file, O_WRONLY | O_CREAT | O_TRUNC);
  // Past the page cache where asked (tiling.direct_writes: RangeWriter says why).
  RangeWriter writer(file, 0, at, direct);
  constexpr std::size_t kStage = 1 << 16, kAhead = 16;
  std::uint8_t stage[kStage];
  std::size_t fill = 0;
  const auto& members = part.members;
  const std::size_t m = members.size();
  for (std::size_t t = 0, k = 0; t < tiles; ++t) {
    const std::size_t ownEnd = std::size_t(part.offsets[t]) + std::size_t(part.counts[2 * t]);
    const std::size_t end = std::size_t(part.offsets[t + 1]);
    for (; k < end; ++k) {
      if (k + kAhead < m) {
        const auto ahead = std::size_t(members[k + kAhead]);
        __builtin_prefetch(points + ahead);
        if (nrm) __builtin_prefetch(nrm + 3 * ahead);
        if (col) __builtin_prefetch(col + 3 * ahead);
        if (k + kAhead >= ownEnd) {
          __builtin_prefetch(&part.owner[ahead]);
          __builtin_prefetch(&part.rank[ahead]);
        }
      }
      const auto i = std::size_t(members[k]);
      const float* normal = nrm ? nrm + 3 * i : nullptr;
      const float* colour = col ? col + 3 * i : nullptr;
      if (k < ownEnd) {
        RunRecords::fillOwn(stage + fill, std::uint32_t(i), points[i].data(), normal, colour);
        fill += rec.own();
      } else {
        RunRecords::fillHalo(stage + fill, std::uint32_t(i), part.owner[i], part.rank[i],
                             points[i].data(), normal, colour);
        fill += rec.halo();
      }
      if (fill > kStage - 64) {  // room for the longest record (36 + 24 bytes)
        writer.append(stage, fill);
        fill = 0;
      }
    }
  }
  writer.append(stage, fill);
  writer.finish();
  // The file is `at` bytes long, also when the last tile has no records here.
  if (::ftruncate(out.fd, off_t(at)) != 0)
    throw std::runtime_error(file + ": cannot write: " + std::strerror(errno));
}

/// The tiles' rows for one chunk of the write stage (tile_vertices, tile_vertices_range): per
/// tile its values (float32 normals or float64 smoothed positions), the first row for this
/// chunk, its labels and flipped labels, checked and parsed once from the Python lists.
struct VertexSources {
  std::size_t tiles = 0;
  bool smoothed = false;
  std::vector<py::object> keep;  // the arrays the pointers point into
  std::vector<const float*> normals;
  std::vector<const double*> positions;
  std::vector<const std::int32_t*> labels;  // null: no flipped piece in the tile
  std::vector<std::int64_t> next, rows;     // next row for this chunk, rows in all
  std::vector<std::vector<std::int32_t>> flipped;

  VertexSources(py::list values, py::object first, py::list labelLists, py::list flips) {
    using F32 = py::array_t<float, py::array::c_style | py::array::forcecast>;
    using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;
    using I32 = py::array_t<std::int32_t, py::array::c_style | py::array::forcecast>;
    tiles = values.size();
    const auto start =
        py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(first);
    if (!start || start.ndim() != 1 || std::size_t(start.shape(0)) != tiles ||
        labelLists.size() != tiles || flips.size() != tiles)
      throw InputError("tile_vertices: values, rows, labels and flips need one entry per tile");
    normals.assign(tiles, nullptr);
    positions.assign(tiles, nullptr);
    labels.assign(tiles, nullptr);
    next.assign(start.data(), start.data() + tiles);
    rows.assign(tiles, -1);  // -1: the tile has no values
    flipped.resize(tiles);
    bool any = false;
    for (std::size_t t = 0; t < tiles; ++t) {
      if (values[t].is_none()) continue;
      const auto a = py::array::ensure(values[t]);
      if (!a || a.ndim() != 2 || a.shape(1) != 3)
        throw InputError("tile_vertices: every tile's values must be (m, 3)");
      const bool isDouble = a.dtype().is(py::dtype::of<double>());
      if (any && isDouble != smoothed)
        throw InputError("tile_vertices: the tiles' values mix float32 and float64");
      any = true;
      smoothed = isDouble;
      rows[t] = a.shape(0);
      if (smoothed) {
        const F64 v = F64::ensure(a);
        positions[t] = v.data();
        keep.push_back(v);
      } else {
        const F32 v = F32::ensure(a);
        normals[t] = v.data();
        keep.push_back(v);
      }
      for (const auto& f : flips[t]) flipped[t].push_back(f.cast<std::int32_t>());
      if (!labelLists[t].is_none()) {
        const I32 l = I32::ensure(labelLists[t]);
        if (!l || l.ndim() != 1 || l.shape(0) != a.shape(0))
          throw InputError("tile_vertices: a tile's labels must be (m,) like its values");
        if (!flipped[t].empty()) labels[t] = l.data();
        keep.push_back(l);
      }
    }
  }
};

/// The records of a chunk's n vertices (tile_vertices) written from byte `offset` of `path`.
void writeVertexRecords(const std::string& path, std::int64_t offset, const Eigen::Vector3d* points,
                        const float* colors, std::size_t n, const KdNodes& kd, VertexSources& src,
                        std::size_t size, std::vector<std::int32_t>& owner, bool direct) {
  owner.resize(n);
  kd.owners(points, n, owner.data());
  RangeWriter out(path, offset, std::int64_t(n * size), direct);
  constexpr std::size_t kBlock = 1 << 15;
  std::vector<std::uint8_t> buffer(kBlock * size);
  for (std::size_t i0 = 0; i0 < n; i0 += kBlock) {
    const std::size_t i1 = std::min(n, i0 + kBlock);
    std::uint8_t* dst = buffer.data();
    for (std::size_t i = i0; i < i1; ++i, dst += size) {
      const auto t = std::size_t(owner[i]);
      if (t >= src.tiles || src.rows[t] < 0)
        throw InputError("tile_vertices: vertex " + std::to_string(i) +
                         " of the chunk belongs to tile " + std::to_string(t) +
                         ", which has no values");
      const std::int64_t r = src.next[t]++;
      if (r < 0 || r >= src.rows[t])
        throw InputError("tile_vertices: tile " + std::to_string(t) + " has " +
                         std::to_string(src.rows[t]) + " rows, row " + std::to_string(r) +
                         " asked for");
      // Each tile's rows are read in order, one stream per tile: at 100 tiles more streams
      // than the processor's prefetcher follows, so every stream asks for its own rows ahead.
      if (src.smoothed) {
        __builtin_prefetch(src.positions[t] + 3 * (r + 16));
        std::memcpy(dst, src.positions[t] + 3 * r, 24);
      } else {
        __builtin_prefetch(src.normals[t] + 3 * (r + 32));
        std::memcpy(dst, points[i].data(), 24);
        float normal[3];
        std::memcpy(normal, src.normals[t] + 3 * r, 12);
        if (src.labels[t] != nullptr && std::find(src.flipped[t].begin(), src.flipped[t].end(),
                                                  src.labels[t][r]) != src.flipped[t].end())
          for (float& c : normal) c = c * -1.0f;
        std::memcpy(dst + 24, normal, 12);
      }
      if (colors) {
        // np.clip(np.rint(colors * 255.0), 0, 255).astype(np.uint8), in float32.
        std::uint8_t rgb[3];
        for (int a = 0; a < 3; ++a) {
          const float v = std::nearbyint(colors[3 * i + std::size_t(a)] * 255.0f);
          rgb[a] = std::uint8_t(std::min(std::max(v, 0.0f), 255.0f));
        }
        std::memcpy(dst + size - 3, rgb, 3);
      }
    }
    out.append(buffer.data(), (i1 - i0) * size);
  }
  out.finish();
}

std::size_t vertexRecordSize(const VertexSources& src, bool colors, std::int64_t recordSize) {
  const std::size_t size = 24 + (src.smoothed ? 0 : 12) + (colors ? 3 : 0);
  if (std::int64_t(size) != recordSize)
    throw InputError("tile_vertices: records of " + std::to_string(size) +
                     " bytes, the output's have " + std::to_string(recordSize));
  return size;
}

}  // namespace

void registerTiles(py::module_& m) {
  static const char* kTileArgs =
      " positions: (m, 3) float64 of the tile's points sorted by global index; own: (m,) bool, "
      "true for the points of the tile's cell; ext_lo/ext_hi: the extended box (own box + halo, "
      "+-inf where unbounded); own_lo/own_hi: the own box.";

  m.def(
      "tile_normals",
      [](py::object positions, py::object own, Box extLo, Box extHi, Box ownLo, Box ownHi, int k,
         int candidates, double maxAngleDeg, int threads) {
        return tileFans(positions, own, extLo, extHi, ownLo, ownHi,
                        neighbourhoodOptions(k, candidates, maxAngleDeg, threads), false,
                        py::none());
      },
      py::arg("positions"), py::arg("own"), py::arg("ext_lo"), py::arg("ext_hi"), py::arg("own_lo"),
      py::arg("own_hi"), py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("threads") = 1,
      (std::string("Normals of one tile by pointcloud::computeTileFans (one call: Morton order, "
                   "kNN of every tile point, rings where they can reach the own points, MST "
                   "orientation over those): dict with normals (m, 3) float32, exact (m,) "
                   "uint8, computed (m,) uint8 (a ring was made), labels (m,) int32 (the "
                   "pieces of the ring graph, oriented separately, -1 where no ring was made; "
                   "the driver flips whole pieces to agree across tiles), piece_top "
                   "(components,) float64 (each piece's highest own z, -inf without own "
                   "points), boundary, components, halo_failures (own points not exact), "
                   "seconds.") +
       kTileArgs)
          .c_str());

  m.def(
      "tile_fans",
      [](py::object positions, py::object own, Box extLo, Box extHi, Box ownLo, Box ownHi, int k,
         int candidates, double maxAngleDeg, int threads, py::object ids) {
        return tileFans(positions, own, extLo, extHi, ownLo, ownHi,
                        neighbourhoodOptions(k, candidates, maxAngleDeg, threads), true, ids);
      },
      py::arg("positions"), py::arg("own"), py::arg("ext_lo"), py::arg("ext_hi"), py::arg("own_lo"),
      py::arg("own_hi"), py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("threads") = 1,
      py::arg("ids") = py::none(),
      (std::string("Fans of one tile: tile_normals plus triangles (t, 3) uint32 in local "
                   "indices, only those whose smallest corner is an own point (each triangle "
                   "emitted by exactly one tile), counter-clockwise about the tile's normals, "
                   "triangles_before_dedup of the own points' fans, and halo_failures also "
                   "counting the halo points with a ring that are not exact. With ids ((m,) "
                   "int64 global indices, below 2^31): faces, the triangles as the output's "
                   "13-byte PLY face records (uchar 3, int32 x 3, little-endian) in global "
                   "indices, grouped by the piece of their smallest corner, and face_runs "
                   "[(piece, triangles)] in that order.") +
       kTileArgs)
          .c_str());

  m.def(
      "tile_split",
      [](py::object sample, long tiles) {
        if (tiles < 1) throw InputError("tile_split: tiles must be at least 1");
        KdSplit split;
        split.points = rowsFromNumpy<double>(sample, "sample");
        if (split.points.empty()) throw InputError("tile_split: needs at least one sample point");
        {
          py::gil_scoped_release release;
          const Box inf{HUGE_VAL, HUGE_VAL, HUGE_VAL};
          split.build(0, split.points.size(), {-inf[0], -inf[1], -inf[2]}, inf, tiles);
        }
        const auto t = static_cast<py::ssize_t>(split.lo.size());
        const auto k = static_cast<py::ssize_t>(split.nodes.size());
        return py::make_tuple(moveToNumpy<double>(std::move(split.nodes), {k, 4}),
                              moveToNumpy<double>(std::move(split.lo), {t, 3}),
                              moveToNumpy<double>(std::move(split.hi), {t, 3}));
      },
      py::arg("sample"), py::arg("tiles"),
      "The kd split of pointfan.tiling.kd_split: (nodes (k, 4), lo (T, 3), hi (T, 3)) float64.");

  m.def(
      "tile_owner",
      [](py::object positions, py::object nodes) {
        const RowsView<double> points(positions, "positions");
        const KdNodes kd = kdNodes(nodes);
        std::vector<std::int32_t> owner(points.size());
        {
          py::gil_scoped_release release;
          kd.owners(points.data(), points.size(), owner.data());
        }
        return moveToNumpy<std::int32_t>(std::move(owner), {py::ssize_t(points.size())});
      },
      py::arg("positions"), py::arg("nodes"),
      "The tile owning each position (n,) int32 under the kd split `nodes` ((m, 4) rows axis, "
      "value, left, right; leaves: axis -1, tile in left; x < value goes left).");

  m.def(
      "tile_vertices",
      [](const std::string& path, std::int64_t offset, py::object positions, py::object colors,
         py::object nodes, py::list values, py::object rows, py::list labels, py::list flips,
         std::int64_t recordSize, bool direct) {
        const RowsView<double> points(positions, "positions");
        const KdNodes kd = kdNodes(nodes);
        const std::size_t n = points.size();
        VertexSources src(values, rows, labels, flips);
        FloatRows col;
        const bool hasColors = optionalRows(colors, n, "tile_vertices", "colors", col);
        const std::size_t size = vertexRecordSize(src, hasColors, recordSize);
        std::vector<std::int32_t> owner;
        {
          py::gil_scoped_release release;
          writeVertexRecords(path, offset, points.data(), hasColors ? col.data() : nullptr, n, kd,
                             src, size, owner, direct);
        }
        return py::none();
      },
      py::arg("path"), py::arg("offset"), py::arg("positions"), py::arg("colors"), py::arg("nodes"),
      py::arg("values"), py::arg("rows"), py::arg("labels"), py::arg("flips"),
      py::arg("record_size"), py::arg("direct") = false,
      "A chunk's vertex records written to `path` from byte `offset` on, in the chunk's order: "
      "for vertex i with owner tile t (under the kd split `nodes`), the next row of values[t] "
      "from rows[t] on (float32 normals, turned where labels[t] of the row is in flips[t]; or "
      "float64 smoothed positions, which then replace the position), the position (unless "
      "smoothed) and the colour as uchar (np.clip(np.rint(c * 255), 0, 255)). Records of x, y, z "
      "double, nx, ny, nz float (not when smoothed), red, green, blue uchar (with colours). "
      "One pass through a small buffer: NumPy's field-by-field assembly of a chunk's fresh 72 MB "
      "of records took 0.45 s a chunk of 2 x 10^6 points at 100 tiles. With `direct`, the "
      "range's 4 KiB-aligned middle is written with O_DIRECT, past the page cache (where the "
      "file system allows it); the bytes are the same.");

  m.def(
      "tile_vertices_range",
      [](const std::string& path, std::int64_t offset, const pointcloud::PlyVertexLayout& layout,
         std::uint64_t start, std::uint64_t count, bool colors, py::object nodes, py::list values,
         py::object rows, py::list labels, py::list flips, std::int64_t recordSize, bool direct) {
        const KdNodes kd = kdNodes(nodes);
        VertexSources src(values, rows, labels, flips);
        if (colors && !layout.hasColors)
          throw InputError("tile_vertices_range: colours asked for, " + layout.path + " has none");
        const std::size_t size = vertexRecordSize(src, colors, recordSize);
        // Scratch the worker thread keeps from chunk to chunk (see tile_partition_range).
        pointcloud::PointCloud& chunk = chunkScratch();
        thread_local std::vector<std::int32_t> owner;
        {
          py::gil_scoped_release release;
          pointcloud::readPlyVertexRangeInto(layout, start, count, chunk);
          writeVertexRecords(path, offset, chunk.positions.data(),
                             colors && chunk.hasColors() ? chunk.colors[0].data() : nullptr,
                             chunk.size(), kd, src, size, owner, direct);
        }
        return py::none();
      },
      py::arg("path"), py::arg("offset"), py::arg("layout"), py::arg("start"), py::arg("count"),
      py::arg("colors"), py::arg("nodes"), py::arg("values"), py::arg("rows"), py::arg("labels"),
      py::arg("flips"), py::arg("record_size"), py::arg("direct") = false,
      "tile_vertices of vertices [start, start + count) of the binary PLY file of `layout`, read "
      "by the core into memory the worker thread keeps from chunk to chunk (their colours when "
      "`colors`).");

  m.def(
      "tile_partition",
      [](py::object positions, py::object nodes, py::object extLo, py::object extHi,
         py::object normals, py::object colors, py::object path) {
        const RowsView<double> points(positions, "positions");
        const KdNodes kd = kdNodes(nodes);
        const auto lo = rowsFromNumpy<double>(extLo, "ext_lo");
        const auto hi = rowsFromNumpy<double>(extHi, "ext_hi");
        if (lo.size() != hi.size()) throw InputError("ext_lo, ext_hi: not one row per tile each");
        const std::size_t n = points.size(), tiles = lo.size();
        FloatRows nrm, col;
        const bool hasNormals = optionalRows(normals, n, "tile_partition", "normals", nrm);
        const bool hasColors = optionalRows(colors, n, "tile_partition", "colors", col);
        const std::string file = path.is_none() ? std::string() : std::string(py::str(path));
        ChunkPartition part;
        {
          py::gil_scoped_release release;
          partitionChunk(points.data(), n, hasNormals ? nrm.data() : nullptr,
                         hasColors ? col.data() : nullptr, kd, lo, hi, file, part);
        }
        py::dict out;
        out["owner"] = moveToNumpy<std::int32_t>(std::move(part.owner), {py::ssize_t(n)});
        out["rank"] = moveToNumpy<std::uint32_t>(std::move(part.rank), {py::ssize_t(n)});
        out["counts"] = moveToNumpy<std::int64_t>(std::move(part.counts), {py::ssize_t(tiles), 2});
        out["offsets"] =
            moveToNumpy<std::int64_t>(std::move(part.offsets), {py::ssize_t(tiles + 1)});
        if (!file.empty()) part.members.clear();  // written to the file instead
        const auto m = static_cast<py::ssize_t>(part.members.size());
        out["members"] = moveToNumpy<std::int64_t>(std::move(part.members), {m});
        const auto b = static_cast<py::ssize_t>(part.bytes.size());
        out["bytes"] = moveToNumpy<std::int64_t>(std::move(part.bytes), {b});
        return out;
      },
      py::arg("positions"), py::arg("nodes"), py::arg("ext_lo"), py::arg("ext_hi"),
      py::arg("normals") = py::none(), py::arg("colors") = py::none(), py::arg("path") = py::none(),
      "One chunk's points sorted into tiles: owner (n,) int32 (tile_owner), rank (n,) uint32 "
      "(how many points before it in the chunk have the same owner), counts (T, 2) int64 (own "
      "points, halo copies), offsets (T + 1,) and members: for each tile its own points, then "
      "the other tiles' points inside its closed extended box [ext_lo[t], ext_hi[t]], each "
      "ascending (indices into positions). With `path`, the members' records are written to "
      "that file instead (members is empty; bytes (T + 1,) int64: tile t's block is [bytes[t], "
      "bytes[t + 1])): for each tile its own points' records (index in the chunk uint32, pos 3 x "
      "float64, then normal and colour 3 x float32 when given), then its halo copies' (index, "
      "owner int32, rank uint32, pos, ...); tile_gather reads them back as tile records.");

  m.def(
      "tile_partition_range",
      [](const pointcloud::PlyVertexLayout& layout, std::uint64_t start, std::uint64_t count,
         py::object nodes, py::object extLo, py::object extHi, const std::string& path,
         bool direct) {
        const KdNodes kd = kdNodes(nodes);
        const auto lo = rowsFromNumpy<double>(extLo, "ext_lo");
        const auto hi = rowsFromNumpy<double>(extHi, "ext_hi");
        if (lo.size() != hi.size()) throw InputError("ext_lo, ext_hi: not one row per tile each");
        const std::size_t tiles = lo.size();
        // Scratch kept by the worker thread from chunk to chunk (its contents never outlive a
        // call): the chunk's points (chunkScratch), owners, ranks and the writer's blocks.
        pointcloud::PointCloud& chunk = chunkScratch();
        thread_local ChunkPartition part;
        {
          py::gil_scoped_release release;
          pointcloud::readPlyVertexRangeInto(layout, start, count, chunk);
          partitionChunk(chunk.positions.data(), chunk.size(),
                         chunk.hasNormals() ? chunk.normals[0].data() : nullptr,
                         chunk.hasColors() ? chunk.colors[0].data() : nullptr, kd, lo, hi, path,
                         part, direct);
        }
        py::dict out;
        py::array_t<std::int64_t> counts({py::ssize_t(tiles), py::ssize_t(2)});
        std::copy(part.counts.begin(), part.counts.end(), counts.mutable_data());
        py::array_t<std::int64_t> bytes(py::ssize_t(tiles + 1));
        std::copy(part.bytes.begin(), part.bytes.end(), bytes.mutable_data());
        out["counts"] = counts;
        out["bytes"] = bytes;
        return out;
      },
      py::arg("layout"), py::arg("start"), py::arg("count"), py::arg("nodes"), py::arg("ext_lo"),
      py::arg("ext_hi"), py::arg("path"), py::arg("direct") = false,
      "tile_partition(path=) of vertices [start, start + count) of the binary PLY file of "
      "`layout` (PlyLayout), read by the core as layout.read reads them (normals and colours "
      "where the file has them): counts (T, 2) and bytes (T + 1,). The driver's scan has checked "
      "that every coordinate is finite. With `direct`, the file is written past the page cache "
      "(O_DIRECT, where the file system allows it); the bytes are the same.");

  m.def(
      "tile_gather",
      [](std::int32_t tile, std::vector<std::string> paths, py::object starts, py::object blocks,
         py::object own, bool normals, bool colors, bool direct) {
        using I64 = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>;
        const auto first = I64::ensure(starts), range = I64::ensure(blocks),
                   owned = I64::ensure(own);
        const std::size_t chunks = paths.size();
        if (!first || !range || !owned || first.ndim() != 1 || owned.ndim() != 1 ||
            range.ndim() != 2 || range.shape(1) != 2 || std::size_t(first.shape(0)) != chunks ||
            std::size_t(range.shape(0)) != chunks || std::size_t(owned.shape(0)) != chunks)
          throw InputError("tile_gather: starts (C,), blocks (C, 2) and own (C,) for C paths");
        const RunRecords rec{(normals ? 12u : 0u) + (colors ? 12u : 0u)};
        const std::size_t size = partitionRecordSize(normals, colors);
        std::vector<std::size_t> halo(chunks);
        std::size_t total = 0;
        for (std::size_t c = 0; c < chunks; ++c) {
          const std::int64_t a = range.at(c, 0), b = range.at(c, 1), o = owned.data()[c];
          const std::int64_t rest = b - a - o * std::int64_t(rec.own());
          if (a < 0 || o < 0 || rest < 0 || rest % std::int64_t(rec.halo()) != 0)
            throw InputError("tile_gather: block " + std::to_string(c) + " of " + paths[c] +
                             " is not " + std::to_string(o) +
                             " own records and whole halo "
                             "records");
          halo[c] = std::size_t(rest) / rec.halo();
          total += std::size_t(o) + halo[c];
        }
        py::array_t<std::uint8_t> out(py::ssize_t(total * size));
        std::uint8_t* dst = out.mutable_data();
        {
          py::gil_scoped_release release;
          for (std::size_t c = 0; c < chunks; ++c) {
            const std::int64_t a = range.at(c, 0), b = range.at(c, 1);
            if (b == a) continue;
            const BlockReader file(paths[c], a, b, direct);
            const std::uint8_t* block = file.data();
            // Own and halo records are each ascending in the chunk: merged, the tile's points
            // come out sorted by global index, chunk after chunk.
            const std::size_t ownCount = std::size_t(owned.data()[c]), haloCount = halo[c];
            const std::uint8_t* ownAt = block;
            const std::uint8_t* haloAt = block + ownCount * rec.own();
            const std::int64_t start = first.data()[c];
            std::size_t io = 0, ih = 0;
            const auto index = [](const std::uint8_t* p) {
              std::uint32_t i;
              std::memcpy(&i, p, 4);
              return i;
            };
            while (io < ownCount || ih < haloCount) {
              const std::uint8_t* o = ownAt + io * rec.own();
              const std::uint8_t* h = haloAt + ih * rec.halo();
              const bool takeOwn = ih == haloCount || (io < ownCount && index(o) < index(h));
              const std::int64_t id = start + (takeOwn ? index(o) : index(h));
              std::memcpy(dst, &id, 8);
              if (takeOwn) {
                const auto rank = std::uint32_t(io++);
                std::memcpy(dst + 8, &tile, 4);
                std::memcpy(dst + 12, &rank, 4);
                std::memcpy(dst + 16, o + 4, 24 + rec.extras);
              } else {
                ++ih;
                std::memcpy(dst + 8, h + 4, 8);  // owner, rank
                std::memcpy(dst + 16, h + 12, 24 + rec.extras);
              }
              dst += size;
            }
          }
        }
        return out;
      },
      py::arg("tile"), py::arg("paths"), py::arg("starts"), py::arg("blocks"), py::arg("own"),
      py::arg("normals") = false, py::arg("colors") = false, py::arg("direct") = false,
      "Tile `tile`'s points from the partition files `paths` (chunk c starting at vertex "
      "starts[c], the tile's block at bytes [blocks[c, 0], blocks[c, 1]) holding own[c] own "
      "records, then halo copies; tile_partition's layout) as tile records sorted by global "
      "index: bytes (m * record size,) uint8 to view as the driver's record dtype (id int64, "
      "owner int32, rank uint32, pos, [normal], [colour]; tile_records'). The chunks in order of "
      "their starts give the order; each block's two ascending runs are merged, no sort. With "
      "`direct`, the blocks are read past the page cache (O_DIRECT, the pages covering them).");

  m.def(
      "tile_records",
      [](std::int64_t start, py::object members, py::object owner, py::object rank,
         py::object positions, py::object normals, py::object colors) {
        using Index = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>;
        const auto m = Index::ensure(members);
        const auto o =
            py::array_t<std::int32_t, py::array::c_style | py::array::forcecast>::ensure(owner);
        const auto r =
            py::array_t<std::uint32_t, py::array::c_style | py::array::forcecast>::ensure(rank);
        const auto p =
            py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(positions);
        if (!m || !o || !r || !p || m.ndim() != 1 || o.ndim() != 1 || r.ndim() != 1 ||
            p.ndim() != 2 || p.shape(1) != 3)
          throw InputError("tile_records: members (m,), owner (n,), rank (n,), positions (n, 3)");
        const auto n = static_cast<std::size_t>(p.shape(0));
        if (std::size_t(o.shape(0)) != n || std::size_t(r.shape(0)) != n)
          throw InputError("tile_records: owner and rank need one entry per position");
        FloatRows nrm, col;
        const bool hasNormals = optionalRows(normals, n, "tile_records", "normals", nrm);
        const bool hasColors = optionalRows(colors, n, "tile_records", "colors", col);
        const std::size_t size = partitionRecordSize(hasNormals, hasColors);
        const auto count = static_cast<std::size_t>(m.shape(0));
        const std::int64_t* idx = m.data();
        const auto fill = [&](std::uint8_t* dst, std::size_t j0, std::size_t j1) {
          for (std::size_t j = j0; j < j1; ++j, dst += size) {
            const std::int64_t i = idx[j];
            if (i < 0 || std::size_t(i) >= n)
              throw InputError("tile_records: member " + std::to_string(i) + " out of range");
            fillPartitionRecord(dst, start + i, o.data()[i], r.data()[i], p.data() + 3 * i,
                                hasNormals ? nrm.data() + 3 * i : nullptr,
                                hasColors ? col.data() + 3 * i : nullptr);
          }
        };
        py::array_t<std::uint8_t> out(py::ssize_t(count * size));
        std::uint8_t* dst = out.mutable_data();
        py::gil_scoped_release release;
        fill(dst, 0, count);
        return out;
      },
      py::arg("start"), py::arg("members"), py::arg("owner"), py::arg("rank"), py::arg("positions"),
      py::arg("normals") = py::none(), py::arg("colors") = py::none(),
      "The tile records of the points `members` (indices into the chunk's arrays) "
      "in that order, as bytes (m * record size,) uint8 to view as the driver's record dtype: "
      "id (start + index) int64, owner int32, rank uint32, pos 3 x float64, then normal and "
      "colour 3 x float32 when given (a retried tile's points read straight from the input). "
      "One pass in C++: assembling them field by field in NumPy took 0.25-0.55 s per chunk of 2 "
      "x 10^6 points, this 0.07 s.");

  m.def(
      "tile_smooth",
      [](py::object positions, py::object own, Box extLo, Box extHi, Box ownLo, Box ownHi,
         const std::string& op, int iterations, double lambda, double mu, int k, int candidates,
         double maxAngleDeg, const std::string& boundary, int threads) {
        Tile t = makeTile(positions, own, extLo, extHi, ownLo, ownHi);
        SmoothingOptions options;
        if (op == "linsen")
          options.op = SmoothingOperator::Linsen;
        else if (op == "taubin")
          options.op = SmoothingOperator::Taubin;
        else if (op == "laplace")
          options.op = SmoothingOperator::Laplace;
        else if (op == "geometric")
          options.op = SmoothingOperator::Geometric;
        else
          throw InputError("operator: '" + op +
                           "' is not one of linsen, taubin, laplace, geometric");
        if (boundary != "smooth" && boundary != "fixed")
          throw InputError("boundary: '" + boundary + "' is not one of smooth, fixed");
        options.boundary = boundary == "fixed" ? BoundaryPolicy::Fixed : BoundaryPolicy::Smooth;
        options.iterations = iterations;
        options.lambda = lambda;
        options.mu = mu;
        options.updateNormals = false;
        options.threads = threads;
        options.neighbourhood = neighbourhoodOptions(k, candidates, maxAngleDeg, threads);
        validate(options);  // before the tile's verification
        const int steps = options.op == SmoothingOperator::Laplace ? iterations : 2 * iterations;
        std::size_t failures = 0;
        SmoothingResult r;
        double secondsVerification = 0, secondsNeighbourhoods = 0;
        {
          py::gil_scoped_release release;
          auto start = std::chrono::steady_clock::now();
          // Rings only within steps - 1 hops of the own points: the others' positions are read
          // (by the last wave's rings) but never moved, as nothing an own point depends on
          // needs them moved (a point d hops away is read at step steps - d). Every point's
          // k'-th distance comes with the search: the halo check costs no search of its own.
          std::vector<std::uint8_t> seeds(t.cloud.size());
          for (std::size_t i = 0; i < t.cloud.size(); ++i) seeds[i] = t.own[i] ? 1 : 0;
          const int hops = std::max(steps - 1, 0);
          std::vector<double> kth;
          std::vector<std::uint16_t> depth;
          const Neighbourhoods nbh = computeNeighbourhoodsWithinHops(
              KnnIndex(t.cloud.positions, threads), t.cloud.positions, options.neighbourhood, seeds,
              hops, kth, depth);
          secondsNeighbourhoods = secondsSince(start);
          start = std::chrono::steady_clock::now();
          // good[i] after s rounds: point i's position after s steps is the single-machine one
          // (for the points with rings, depth <= hops; the others are only read at step 0).
          std::vector<std::uint32_t> near;
          for (std::size_t i = 0; i < t.cloud.size(); ++i)
            if (depth[i] <= hops) near.push_back(std::uint32_t(i));
          std::vector<std::uint8_t> exact(t.cloud.size(), 1);
          for (std::uint32_t i : near) {
            const double outside = distanceToOutside(t.cloud.positions[i], t);
            exact[i] = (std::isinf(outside) || kth[i] < outside) ? 1 : 0;
          }
          std::vector<std::uint8_t> good(t.cloud.size(), 1), next(good);
          for (int s = 0; s < steps; ++s) {
            for (std::uint32_t i : near) {
              bool g = exact[i] != 0;
              for (std::uint32_t j : nbh.ring(i)) g = g && good[j];
              next[i] = g ? 1 : 0;
            }
            std::swap(good, next);
          }
          for (std::size_t i = 0; i < t.cloud.size(); ++i)
            if (t.own[i] && !good[i]) ++failures;
          options.mask.assign(t.cloud.size(), false);
          for (std::uint32_t i : near) options.mask[i] = true;
          secondsVerification = secondsSince(start);
          r = smoothPointCloud(t.cloud, nbh, options);
        }
        py::dict out;
        out["halo_failures"] = failures;
        out["positions"] = moveRowsToNumpy<double>(std::move(r.cloud.positions));
        out["fallbacks"] = r.fallbacks;
        out["ring_points"] = r.smoothedPoints;  // the points within steps - 1 hops
        out["seconds"] = py::dict(py::arg("verification") = secondsVerification,
                                  py::arg("neighbourhoods") = secondsNeighbourhoods,
                                  py::arg("smoothing") = r.secondsSmoothing);
        return out;
      },
      py::arg("positions"), py::arg("own"), py::arg("ext_lo"), py::arg("ext_hi"), py::arg("own_lo"),
      py::arg("own_hi"), py::arg("operator") = "linsen",
      py::arg("iterations") = SmoothingOptions{}.iterations, py::arg("lambda_") = kTaubinLambda,
      py::arg("mu") = kTaubinMu, py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("boundary") = "smooth",
      py::arg("threads") = 1,
      (std::string("Smoothing of one tile with neighbourhoods computed once (rebuild_every 0) "
                   "and without the normal refit: positions (m, 3) after all steps; the own "
                   "rows equal the single-machine ones when halo_failures is 0 (the halo holds "
                   "every point within 2 * iterations ring hops, no exchange between "
                   "iterations). Only the points within S - 1 ring hops of the own points (S "
                   "steps: 2 * iterations, laplace 1 * iterations) get rings and move, the "
                   "others keep their input rows; ring_points counts them.") +
       kTileArgs)
          .c_str());

  m.def(
      "tile_reduce",
      [](py::object positions, py::object own, Box extLo, Box extHi, Box ownLo, Box ownHi,
         py::object normals, py::object colors, double keep, py::object weights, int k,
         double maxAngleDeg, int threads) {
        Tile t = makeTile(positions, own, extLo, extHi, ownLo, ownHi);
        if (!normals.is_none()) t.cloud.normals = rowsFromNumpy<float>(normals, "tile normals");
        if (!colors.is_none()) t.cloud.colors = rowsFromNumpy<float>(colors, "tile colours");
        pointcloud::checkConsistent(t.cloud);
        ReductionOptions options;
        if (!weights.is_none())
          options.weights = parseInformationWeights(weights.cast<std::string>());
        options.k = k;
        options.maxAngle = maxAngleDeg * M_PI / 180.0;
        options.keepFraction = keep;  // the fraction of the own points, checked like reduce's
        validate(options);
        // Every tile point takes part in the deletion, so that the density around the own
        // points thins out as it does on one machine (a halo kept whole makes the own points
        // next to it look redundant and empties a band along every tile border); the output
        // holds own points only, so a tile never removes a point it does not own.
        const std::size_t ownKeep = std::max<std::size_t>(
            t.ownCount ? 1 : 0, std::size_t(std::llround(keep * double(t.ownCount))));
        options.targetPoints =
            std::max<std::size_t>(1, std::size_t(kReduceOvershoot * keep * double(t.cloud.size())));
        options.recordDetails = false;
        options.threads = threads;
        std::size_t failures = 0;
        ReductionResult r;
        double secondsVerification = 0;
        {
          py::gil_scoped_release release;
          auto start = std::chrono::steady_clock::now();
          failures = ownNotExact(t, verifyTile(t, k, threads).exact);
          secondsVerification = secondsSince(start);
          if (!t.cloud.empty()) r = reducePointCloud(t.cloud, options);
        }
        // The run went past the own target; the own points deleted last are the ones the
        // sequential deletion still held when exactly ownKeep own points were left.
        std::vector<std::uint32_t> keptOwn;
        for (std::uint32_t i : r.keptIds)
          if (t.own[i]) keptOwn.push_back(i);
        for (auto it = r.deletionOrder.rbegin();
             it != r.deletionOrder.rend() && keptOwn.size() < ownKeep; ++it)
          if (t.own[*it]) keptOwn.push_back(*it);
        std::sort(keptOwn.begin(), keptOwn.end());
        py::dict out;
        out["halo_failures"] = failures;
        const auto count = static_cast<py::ssize_t>(keptOwn.size());
        out["kept"] = moveToNumpy<std::uint32_t>(std::move(keptOwn), {count});
        out["seconds"] = py::dict(py::arg("verification") = secondsVerification,
                                  py::arg("neighbourhoods") = r.secondsNeighbourhoods,
                                  py::arg("reduction") = r.secondsReduction);
        return out;
      },
      py::arg("positions"), py::arg("own"), py::arg("ext_lo"), py::arg("ext_hi"), py::arg("own_lo"),
      py::arg("own_hi"), py::arg("normals") = py::none(), py::arg("colors") = py::none(),
      py::arg("keep") = 0.5, py::arg("weights") = py::none(), py::arg("k") = ReductionOptions{}.k,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("threads") = 1,
      (std::string("Reduction of one tile (Section 5.1): all tile points take part in the "
                   "deletion (the halo thins out like the own points, as on one machine), "
                   "run until round(keep * own) own points are left; kept = local indices of "
                   "those own points, ascending. Only own points are output, so no tile "
                   "removes another tile's point.") +
       kTileArgs)
          .c_str());
}

}  // namespace pf::python
