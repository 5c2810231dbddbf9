// Section 5.2 of Linsen (2001): the multiresolution hierarchy, reinsertion and the .pfh file.

#include "pointcloud/hierarchy.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/progress.h"

#include <zlib.h>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <unordered_set>

namespace pf::pointcloud {

namespace {

constexpr char kMagic[4] = {'P', 'F', 'H', '\x1a'};
constexpr std::uint32_t kVersion = 1;
constexpr std::uint32_t kFlagNormals = 1u << 0;
constexpr std::uint32_t kFlagColors = 1u << 1;
constexpr std::uint32_t kFlagScanIds = 1u << 2;
// A header may name at most this many scalar fields and scanners, and a name this long: more is
// not a file this writer produced, and refusing early keeps a damaged count from allocating.
constexpr std::uint32_t kMaxFields = 4096;
constexpr std::uint32_t kMaxNameLength = 4096;
constexpr std::uint32_t kMaxScanners = 1u << 20;

// Per-point state indexed by a point's original id. A hierarchy read from a truncated file
// still announces every original point (up to 2^32) while holding a few: indexing by id would
// make memory follow the announced count. Dense (index = id) when the ids present fill a good
// part of 0..total-1, as in every complete or mildly truncated file; otherwise the ids present,
// sorted, and a binary search, so memory follows the points present.
bool denseIds(std::size_t total, std::size_t present) {
  return total <= 8 * present + (std::size_t(1) << 16);
}

class IdSlots {
 public:
  /// Dense: a slot per id 0 .. total - 1.
  explicit IdSlots(std::size_t total) : slots_(total) {}
  /// Sparse: a slot per distinct id of `ids`.
  explicit IdSlots(std::vector<std::uint32_t> ids) {
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    sparse_ = std::move(ids);
    slots_ = sparse_.size();
  }
  std::size_t size() const { return slots_; }
  /// The slot of `id`, or size() when `id` is not one of the ids given.
  std::size_t slot(std::uint32_t id) const {
    if (sparse_.empty()) return id < slots_ ? id : slots_;
    const auto it = std::lower_bound(sparse_.begin(), sparse_.end(), id);
    return it != sparse_.end() && *it == id ? std::size_t(it - sparse_.begin()) : slots_;
  }
  /// The id in `slot` (slots run in increasing id order).
  std::uint32_t id(std::size_t slot) const {
    return sparse_.empty() ? std::uint32_t(slot) : sparse_[slot];
  }

 private:
  std::size_t slots_ = 0;
  std::vector<std::uint32_t> sparse_;
};

// The ids seen so far while reading, for the same reason: a byte per announced point when the
// file can hold a good part of them, a hash set of the ids read otherwise.
class SeenIds {
 public:
  SeenIds(std::size_t total, std::size_t canHold) {
    if (denseIds(total, canHold))
      dense_.assign(total, 0);
    else
      sparse_ = true;
  }
  bool contains(std::uint32_t id) const { return sparse_ ? set_.count(id) != 0 : dense_[id] != 0; }
  void insert(std::uint32_t id) {
    if (sparse_)
      set_.insert(id);
    else
      dense_[id] = 1;
  }

 private:
  bool sparse_ = false;
  std::vector<char> dense_;
  std::unordered_set<std::uint32_t> set_;
};

// zlib's CRC-32 (the same polynomial, 0xEDB88320 reflected, as the table this replaced): .pfh
// files written before read and compare unchanged.
std::uint32_t crc32Of(const unsigned char* data, std::size_t size) {
  return static_cast<std::uint32_t>(::crc32_z(0L, data, size));
}

// Little-endian encoding, independent of the host's byte order.
class Writer {
 public:
  std::string bytes;
  template <typename T>
  void put(T value) {
    static_assert(std::is_trivially_copyable_v<T>);
    unsigned char raw[sizeof(T)];
    std::memcpy(raw, &value, sizeof(T));
    if (!littleEndian()) std::reverse(raw, raw + sizeof(T));
    bytes.append(reinterpret_cast<const char*>(raw), sizeof(T));
  }
  void putString(const std::string& s) {
    put<std::uint32_t>(std::uint32_t(s.size()));
    bytes += s;
  }
  void putCrc() {
    put<std::uint32_t>(crc32Of(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()));
  }
  static bool littleEndian() {
    const std::uint16_t one = 1;
    unsigned char b;
    std::memcpy(&b, &one, 1);
    return b == 1;
  }
};

class Reader {
 public:
  Reader(const std::string& data, std::size_t begin) : data_(data), pos_(begin), start_(begin) {}
  bool has(std::size_t n) const { return data_.size() - pos_ >= n; }
  template <typename T>
  T get() {
    unsigned char raw[sizeof(T)];
    std::memcpy(raw, data_.data() + pos_, sizeof(T));
    if (!Writer::littleEndian()) std::reverse(raw, raw + sizeof(T));
    pos_ += sizeof(T);
    T v;
    std::memcpy(&v, raw, sizeof(T));
    return v;
  }
  std::string getBytes(std::size_t n) {
    std::string s = data_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  // Checks the CRC stored after the bytes read since the last mark.
  bool checkCrc() {
    if (!has(4)) return false;
    const std::uint32_t expected =
        crc32Of(reinterpret_cast<const unsigned char*>(data_.data()) + start_, pos_ - start_);
    const std::uint32_t stored = get<std::uint32_t>();
    start_ = pos_;
    return stored == expected;
  }
  std::size_t position() const { return pos_; }

 private:
  const std::string& data_;
  std::size_t pos_;
  std::size_t start_;
};

struct Layout {
  bool normals = false, colors = false, scanIds = false;
  std::size_t scalars = 0;
  // Bytes of the optional attributes of one point.
  std::size_t attributeBytes() const {
    return (normals ? 12 : 0) + (colors ? 12 : 0) + (scanIds ? 4 : 0) + 8 * scalars;
  }
};

template <typename V>
void putVector3f(Writer& w, const V& v) {
  for (int i = 0; i < 3; ++i) w.put<float>(float(v[i]));
}

}  // namespace

DetailFrame detailFrame(const std::vector<Eigen::Vector3d>& ring) {
  DetailFrame f;
  const std::size_t m = ring.size();
  if (m == 0) return f;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const auto& q : ring) origin += q - ring[0];
  f.origin = ring[0] + origin / double(m);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double scale2 = 0;
  for (const auto& q : ring) {
    const Eigen::Vector3d d = q - f.origin;
    cov.noalias() += d * d.transpose();
    scale2 = std::max(scale2, d.squaredNorm());
  }
  if (!(scale2 > 0) || !cov.allFinite()) return f;  // one position only: identity axes
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov / scale2);
  Eigen::Vector3d w = eig.eigenvectors().col(0).normalized();
  // The sign of w: the ring runs counter-clockwise about it. A rigid motion keeps the ring
  // order and the orientation of the cross products, so it keeps this choice.
  Eigen::Vector3d turn = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < m; ++i)
    turn += (ring[i] - f.origin).cross(ring[(i + 1) % m] - f.origin);
  if (turn.dot(w) < 0) w = -w;
  // u towards the first ring member that lies clearly off the origin within the plane; the
  // relative threshold keeps rounding from choosing.
  constexpr double kNegligible = 1e-12;
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
  for (const auto& q : ring) {
    const Eigen::Vector3d d = q - f.origin;
    const Eigen::Vector3d t = d - d.dot(w) * w;
    if (t.squaredNorm() > kNegligible * scale2) {
      u = t.normalized();
      break;
    }
  }
  if (u.squaredNorm() == 0) u = w.unitOrthogonal();
  const Eigen::Vector3d v = w.cross(u);
  f.axes.col(0) = u;
  f.axes.col(1) = v;
  f.axes.col(2) = w;
  return f;
}

Eigen::Vector3d detailBasePoint(const DetailFrame& frame, const std::vector<Eigen::Vector3d>& ring,
                                const float* gamma) {
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < ring.size(); ++i)
    offset += double(gamma[i]) * (ring[i] - frame.origin);
  return frame.origin + offset;
}

std::size_t levelPoints(const MultiresolutionHierarchy& h, double fraction) {
  const std::size_t lo = h.coarse.size();
  const std::size_t hi = h.coarse.size() + h.records();
  if (!std::isfinite(fraction)) return hi;
  const double want = std::round(std::clamp(fraction, 0.0, 1.0) * double(h.totalPoints));
  return std::clamp<std::size_t>(std::size_t(want), lo, hi);
}

LevelCloud reinsert(const MultiresolutionHierarchy& h, std::size_t targetPoints,
                    const std::vector<Eigen::Vector3d>* coarsePositions) {
  const std::size_t n = h.totalPoints;
  const std::size_t coarseCount = h.coarse.size();
  if (coarsePositions && coarsePositions->size() != coarseCount)
    throw InputError("reinsert: " + std::to_string(coarsePositions->size()) +
                     " coarse positions given for a coarse level of " +
                     std::to_string(coarseCount) + " points");
  targetPoints = std::clamp(targetPoints, coarseCount, coarseCount + h.records());
  const std::size_t toInsert = targetPoints - coarseCount;
  const IdSlots slots = [&] {
    if (denseIds(n, coarseCount + toInsert)) return IdSlots(n);
    std::vector<std::uint32_t> ids(h.coarseIds.begin(), h.coarseIds.end());
    for (std::size_t step = 0; step < toInsert; ++step)
      ids.push_back(h.recordIds[h.records() - 1 - step]);
    return IdSlots(std::move(ids));
  }();
  std::vector<Eigen::Vector3d> pos(slots.size(), Eigen::Vector3d::Zero());
  std::vector<char> present(slots.size(), 0);
  // Which coarse point / record holds each point, for the attributes.
  std::vector<std::int64_t> source(slots.size(), -1);
  auto place = [&](std::uint32_t id, const Eigen::Vector3d& p, std::int64_t from) {
    const std::size_t s = slots.slot(id);
    if (s == slots.size())
      throw InputError("reinsert: point " + std::to_string(id) + " is beyond the " +
                       std::to_string(n) + " points of the hierarchy");
    pos[s] = p;
    present[s] = 1;
    source[s] = from;
  };
  for (std::size_t i = 0; i < coarseCount; ++i)
    place(h.coarseIds[i], coarsePositions ? (*coarsePositions)[i] : h.coarse.positions[i],
          std::int64_t(i));
  std::vector<Eigen::Vector3d> ring;
  for (std::size_t step = 0; step < toInsert; ++step) {
    const std::size_t r = h.records() - 1 - step;
    ring.clear();
    for (std::uint64_t j = h.ringOffsets[r]; j < h.ringOffsets[r + 1]; ++j) {
      const std::uint32_t q = h.ringIds[j];
      const std::size_t s = slots.slot(q);
      if (s == slots.size() || !present[s])
        throw InputError("reinsert: record of point " + std::to_string(h.recordIds[r]) +
                         " refers to point " + std::to_string(q) + ", which is not present");
      ring.push_back(pos[s]);
    }
    const DetailFrame frame = detailFrame(ring);
    const Eigen::Vector3d base = detailBasePoint(frame, ring, h.gammas.data() + h.ringOffsets[r]);
    place(h.recordIds[r], base + frame.axes * h.details[r], std::int64_t(coarseCount + r));
  }

  LevelCloud out;
  const PointCloud& c = h.coarse;
  const bool normals = c.hasNormals(), colors = c.hasColors(), scanIds = c.hasScanIds();
  out.cloud.scanners = c.scanners;
  for (const auto& field : c.scalars) out.cloud.scalars.push_back({field.name, field.plyType, {}});
  out.ids.reserve(targetPoints);
  out.cloud.positions.reserve(targetPoints);
  for (std::size_t slot = 0; slot < slots.size(); ++slot) {
    if (!present[slot]) continue;
    out.ids.push_back(slots.id(slot));
    out.cloud.positions.push_back(pos[slot]);
    const std::int64_t s = source[slot];
    const bool fromCoarse = std::size_t(s) < coarseCount;
    const std::size_t r = fromCoarse ? 0 : std::size_t(s) - coarseCount;
    if (normals) out.cloud.normals.push_back(fromCoarse ? c.normals[s] : h.recordNormals[r]);
    if (colors) out.cloud.colors.push_back(fromCoarse ? c.colors[s] : h.recordColors[r]);
    if (scanIds) out.cloud.scanIds.push_back(fromCoarse ? c.scanIds[s] : h.recordScanIds[r]);
    for (std::size_t f = 0; f < c.scalars.size(); ++f)
      out.cloud.scalars[f].values.push_back(fromCoarse ? c.scalars[f].values[s]
                                                       : h.recordScalars[f][r]);
  }
  return out;
}

void writeHierarchy(const std::filesystem::path& path, const MultiresolutionHierarchy& h) {
  const PointCloud& c = h.coarse;
  Layout layout{c.hasNormals(), c.hasColors(), c.hasScanIds(), c.scalars.size()};
  for (std::size_t r = 0; r < h.records(); ++r)
    if (h.ringOffsets[r + 1] - h.ringOffsets[r] > 255)
      throw InputError(path.string() + ": record of point " + std::to_string(h.recordIds[r]) +
                       " has more than 255 ring members");
  AtomicFile file(path);
  Writer w;
  w.bytes.append(kMagic, 4);
  w.put<std::uint32_t>(kVersion);
  w.put<std::uint64_t>(h.totalPoints);
  w.put<std::uint64_t>(c.size());
  w.put<std::uint64_t>(h.records());
  w.put<std::uint32_t>((layout.normals ? kFlagNormals : 0) | (layout.colors ? kFlagColors : 0) |
                       (layout.scanIds ? kFlagScanIds : 0));
  w.put<std::uint32_t>(std::uint32_t(c.scalars.size()));
  w.put<std::uint32_t>(std::uint32_t(c.scanners.size()));
  for (const auto& f : c.scalars) {
    w.putString(f.name);
    w.putString(f.plyType);
  }
  for (const auto& s : c.scanners)
    for (int i = 0; i < 3; ++i) w.put<double>(s[i]);
  w.putCrc();
  file.write(w.bytes);

  w.bytes.clear();
  for (std::size_t i = 0; i < c.size(); ++i) {
    w.put<std::uint32_t>(h.coarseIds[i]);
    for (int a = 0; a < 3; ++a) w.put<double>(c.positions[i][a]);
    if (layout.normals) putVector3f(w, c.normals[i]);
    if (layout.colors) putVector3f(w, c.colors[i]);
    if (layout.scanIds) w.put<std::uint32_t>(c.scanIds[i]);
    for (const auto& f : c.scalars) w.put<double>(f.values[i]);
  }
  w.putCrc();
  file.write(w.bytes);

  for (std::size_t step = 0; step < h.records(); ++step) {
    const std::size_t r = h.records() - 1 - step;
    w.bytes.clear();
    const std::uint64_t b = h.ringOffsets[r], e = h.ringOffsets[r + 1];
    w.put<std::uint32_t>(h.recordIds[r]);
    w.put<std::uint8_t>(h.recordClosed[r] ? 1 : 0);
    w.put<std::uint8_t>(std::uint8_t(e - b));
    for (std::uint64_t j = b; j < e; ++j) w.put<std::uint32_t>(h.ringIds[j]);
    for (std::uint64_t j = b; j < e; ++j) w.put<float>(h.gammas[j]);
    for (int a = 0; a < 3; ++a) w.put<double>(h.details[r][a]);
    if (layout.normals) putVector3f(w, h.recordNormals[r]);
    if (layout.colors) putVector3f(w, h.recordColors[r]);
    if (layout.scanIds) w.put<std::uint32_t>(h.recordScanIds[r]);
    for (std::size_t f = 0; f < layout.scalars; ++f) w.put<double>(h.recordScalars[f][r]);
    w.putCrc();
    file.write(w.bytes);
  }
  file.commit();
}

HierarchyReadResult readHierarchy(const std::filesystem::path& path, std::size_t maxRecords) {
  const std::string name = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(name + ": no such file or not readable");
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (data.size() < 4 || std::memcmp(data.data(), kMagic, 4) != 0)
    throw InputError(name + ": not a .pfh file (magic 'PFH\\x1a' missing)");
  constexpr std::size_t kFixedHeader = 4 + 4 + 8 + 8 + 8 + 4 + 4 + 4;
  if (data.size() < kFixedHeader + 4) throw InputError(name + ": truncated in the header");
  Reader rd(data, 0);
  rd.getBytes(4);
  const auto version = rd.get<std::uint32_t>();
  if (version != kVersion)
    throw InputError(name + ": .pfh version " + std::to_string(version) +
                     " is not supported (this program reads version 1)");
  HierarchyReadResult result;
  MultiresolutionHierarchy& h = result.hierarchy;
  const auto total = rd.get<std::uint64_t>();
  const auto coarseCount = rd.get<std::uint64_t>();
  const auto records = rd.get<std::uint64_t>();
  const auto flags = rd.get<std::uint32_t>();
  const auto fields = rd.get<std::uint32_t>();
  const auto scanners = rd.get<std::uint32_t>();
  // Every point is either coarse or deleted with a record (a truncated file still announces
  // them all); written without the sum, which a damaged count could make wrap around.
  if (fields > kMaxFields || scanners > kMaxScanners || coarseCount > total ||
      records != total - coarseCount || total > std::numeric_limits<std::uint32_t>::max() ||
      (flags & ~(kFlagNormals | kFlagColors | kFlagScanIds)) != 0)
    throw InputError(name + ": damaged header (counts " + std::to_string(total) + " = " +
                     std::to_string(coarseCount) + " + " + std::to_string(records) + ", flags " +
                     std::to_string(flags) + ", " + std::to_string(fields) + " scalar fields)");
  Layout layout{(flags & kFlagNormals) != 0, (flags & kFlagColors) != 0,
                (flags & kFlagScanIds) != 0, fields};
  PointCloud& c = h.coarse;
  for (std::uint32_t f = 0; f < fields; ++f) {
    ScalarField field;
    for (std::string* s : {&field.name, &field.plyType}) {
      if (!rd.has(4)) throw InputError(name + ": truncated in the header");
      const auto len = rd.get<std::uint32_t>();
      if (len > kMaxNameLength || !rd.has(len)) throw InputError(name + ": damaged header");
      *s = rd.getBytes(len);
    }
    c.scalars.push_back(field);
  }
  if (!rd.has(std::size_t(scanners) * 24)) throw InputError(name + ": truncated in the header");
  for (std::uint32_t s = 0; s < scanners; ++s) {
    Eigen::Vector3d v;
    for (int a = 0; a < 3; ++a) v[a] = rd.get<double>();
    c.scanners.push_back(v);
  }
  if (!rd.checkCrc()) throw InputError(name + ": header checksum mismatch (damaged or truncated)");

  h.totalPoints = total;
  const std::size_t pointBytes = 4 + 24 + layout.attributeBytes();
  if ((data.size() - rd.position()) / pointBytes < coarseCount)
    throw InputError(name + ": truncated in the coarse level (" + std::to_string(coarseCount) +
                     " points announced)");
  // Each record takes at least 34 bytes (id, flags, ring size, detail, attributes, checksum).
  const std::size_t recordBytesAtLeast = 34 + layout.attributeBytes();
  const std::size_t canHold =
      coarseCount + std::min<std::size_t>(
                        {records, maxRecords, (data.size() - rd.position()) / recordBytesAtLeast});
  SeenIds present(total, canHold);
  c.positions.resize(coarseCount);
  h.coarseIds.resize(coarseCount);
  if (layout.normals) c.normals.resize(coarseCount);
  if (layout.colors) c.colors.resize(coarseCount);
  if (layout.scanIds) c.scanIds.resize(coarseCount);
  for (auto& f : c.scalars) f.values.resize(coarseCount);
  auto getVector3f = [&rd] {
    Eigen::Vector3f v;
    for (int a = 0; a < 3; ++a) v[a] = rd.get<float>();
    return v;
  };
  for (std::size_t i = 0; i < coarseCount; ++i) {
    h.coarseIds[i] = rd.get<std::uint32_t>();
    for (int a = 0; a < 3; ++a) c.positions[i][a] = rd.get<double>();
    if (layout.normals) c.normals[i] = getVector3f();
    if (layout.colors) c.colors[i] = getVector3f();
    if (layout.scanIds) c.scanIds[i] = rd.get<std::uint32_t>();
    for (auto& f : c.scalars) f.values[i] = rd.get<double>();
  }
  if (!rd.checkCrc())
    throw InputError(name + ": coarse level checksum mismatch (damaged or truncated)");
  for (std::size_t i = 0; i < coarseCount; ++i) {
    const std::uint32_t id = h.coarseIds[i];
    if (id >= total || present.contains(id) || !c.positions[i].allFinite())
      throw InputError(name + ": coarse point " + std::to_string(i) + " has a bad index " +
                       std::to_string(id) + " or a non-finite position");
    present.insert(id);
  }

  // Records, coarse first; gathered in file order and reversed into deletion order at the end.
  result.recordsInHeader = records;
  MultiresolutionHierarchy fileOrder;
  fileOrder.recordScalars.resize(fields);
  std::size_t read = 0;
  const std::size_t limit = std::min<std::size_t>(records, maxRecords);
  std::vector<std::uint32_t> ring;
  while (read < limit) {
    if (!rd.has(6)) {
      result.warning =
          "file ends after " + std::to_string(read) + " of " + std::to_string(records) + " records";
      break;
    }
    const auto id = rd.get<std::uint32_t>();
    const auto recordFlags = rd.get<std::uint8_t>();
    const auto m = rd.get<std::uint8_t>();
    const std::size_t bytes = std::size_t(m) * 8 + 24 + layout.attributeBytes();
    if (!rd.has(bytes + 4)) {
      result.warning = "record " + std::to_string(read) + " is truncated";
      break;
    }
    ring.resize(m);
    for (auto& q : ring) q = rd.get<std::uint32_t>();
    std::vector<float> gamma(m);
    for (auto& g : gamma) g = rd.get<float>();
    Eigen::Vector3d detail;
    for (int a = 0; a < 3; ++a) detail[a] = rd.get<double>();
    Eigen::Vector3f normal, colour;
    std::uint32_t scanId = 0;
    std::vector<double> scalars(fields);
    if (layout.normals) normal = getVector3f();
    if (layout.colors) colour = getVector3f();
    if (layout.scanIds) scanId = rd.get<std::uint32_t>();
    for (auto& s : scalars) s = rd.get<double>();
    if (!rd.checkCrc()) {
      result.warning = "record " + std::to_string(read) + " is damaged (checksum mismatch)";
      break;
    }
    // A record with a good checksum that does not fit the points present was not written by
    // this format: refuse rather than build a wrong cloud.
    bool fits = id < total && !present.contains(id) && detail.allFinite();
    for (std::uint32_t q : ring) fits = fits && q < total && present.contains(q);
    for (float g : gamma) fits = fits && std::isfinite(g);
    if (!fits)
      throw InputError(name + ": record " + std::to_string(read) + " (point " + std::to_string(id) +
                       ") refers to points that are not present");
    present.insert(id);
    fileOrder.recordIds.push_back(id);
    fileOrder.recordClosed.push_back(recordFlags & 1);
    fileOrder.ringOffsets.push_back(fileOrder.ringOffsets.back() + m);
    fileOrder.ringIds.insert(fileOrder.ringIds.end(), ring.begin(), ring.end());
    fileOrder.gammas.insert(fileOrder.gammas.end(), gamma.begin(), gamma.end());
    fileOrder.details.push_back(detail);
    if (layout.normals) fileOrder.recordNormals.push_back(normal);
    if (layout.colors) fileOrder.recordColors.push_back(colour);
    if (layout.scanIds) fileOrder.recordScanIds.push_back(scanId);
    for (std::size_t f = 0; f < fields; ++f) fileOrder.recordScalars[f].push_back(scalars[f]);
    ++read;
  }
  result.recordsMissing = records - read;
  if (read == limit && limit < records && result.warning.empty())
    result.warning = "stopped after " + std::to_string(read) + " of " + std::to_string(records) +
                     " records as asked";

  // Reverse into deletion order.
  h.recordScalars.assign(fields, {});
  for (std::size_t s = 0; s < read; ++s) {
    const std::size_t r = read - 1 - s;
    const std::uint64_t b = fileOrder.ringOffsets[r], e = fileOrder.ringOffsets[r + 1];
    h.recordIds.push_back(fileOrder.recordIds[r]);
    h.recordClosed.push_back(fileOrder.recordClosed[r]);
    h.ringOffsets.push_back(h.ringOffsets.back() + (e - b));
    h.ringIds.insert(h.ringIds.end(), fileOrder.ringIds.begin() + b, fileOrder.ringIds.begin() + e);
    h.gammas.insert(h.gammas.end(), fileOrder.gammas.begin() + b, fileOrder.gammas.begin() + e);
    h.details.push_back(fileOrder.details[r]);
    if (layout.normals) h.recordNormals.push_back(fileOrder.recordNormals[r]);
    if (layout.colors) h.recordColors.push_back(fileOrder.recordColors[r]);
    if (layout.scanIds) h.recordScanIds.push_back(fileOrder.recordScanIds[r]);
    for (std::size_t f = 0; f < fields; ++f)
      h.recordScalars[f].push_back(fileOrder.recordScalars[f][r]);
  }
  return result;
}

}  // namespace pf::pointcloud
