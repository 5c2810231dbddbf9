#include "pointcloud/off_io.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/progress.h"
#include "pointcloud/text_numbers.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string_view>
#include <vector>

namespace pf::pointcloud {

namespace fs = std::filesystem;

namespace {

/// Walks the lines of a text buffer, with `#` comments removed, splitting them into words.
struct Lines {
  const char* p;
  const char* end;
  std::uint64_t number = 0;  // 1-based number of the last line returned
  std::vector<std::string_view> words;

  /// The next line with at least one word; false at the end of the buffer.
  bool next() {
    while (p < end) {
      const char* start = p;
      while (p < end && *p != '\n') ++p;
      const char* stop = p;
      if (p < end) ++p;
      ++number;
      words.clear();
      const char* q = start;
      while (q < stop) {
        while (q < stop && (*q == ' ' || *q == '\t' || *q == '\r')) ++q;
        if (q == stop || *q == '#') break;
        const char* w = q;
        while (q < stop && *q != ' ' && *q != '\t' && *q != '\r' && *q != '#') ++q;
        words.emplace_back(w, static_cast<std::size_t>(q - w));
        if (q < stop && *q == '#') break;
      }
      if (!words.empty()) return true;
    }
    return false;
  }
  std::uint64_t remaining() const { return static_cast<std::uint64_t>(end - p); }
};

}  // namespace

ReadResult readOff(const fs::path& path, const ReadOptions& options) {
  const std::string file = path.string();
  FileBytes bytes(path);
  if (bytes.size() == 0) throw InputError(file + ": empty file");
  Lines lines{bytes.data(), bytes.data() + bytes.size(), 0, {}};
  if (!lines.next()) throw InputError(file + ": truncated in header (no OFF line)");
  // The keyword is [ST][C][N]OFF; the counts may follow it on the same line.
  const std::string_view key = lines.words[0];
  if (key.size() < 3 || key.substr(key.size() - 3) != "OFF")
    throw InputError(file + ": not an OFF file");
  bool texture = false, color = false, normal = false;
  std::string_view prefix = key.substr(0, key.size() - 3);
  if (prefix.substr(0, 2) == "ST") texture = true, prefix.remove_prefix(2);
  if (!prefix.empty() && prefix[0] == 'C') color = true, prefix.remove_prefix(1);
  if (!prefix.empty() && prefix[0] == 'N') normal = true, prefix.remove_prefix(1);
  if (!prefix.empty())
    throw InputError(file + ": OFF variant '" + std::string(key) + "' is not supported");
  std::vector<std::string_view> counts(lines.words.begin() + 1, lines.words.end());
  while (counts.size() < 3) {
    if (!lines.next()) throw InputError(file + ": truncated in header (no counts line)");
    counts.insert(counts.end(), lines.words.begin(), lines.words.end());
  }
  long long nv = 0, nf = 0, ne = 0;
  if (counts.size() != 3 || !parseWholeNumber(counts[0], nv) || !parseWholeNumber(counts[1], nf) ||
      !parseWholeNumber(counts[2], ne) || nv < 0 || nf < 0 || ne < 0)
    throw InputError(file + ": line " + std::to_string(lines.number) +
                     ": expected the counts 'vertices faces edges'");
  const std::size_t perVertex = 3 + (normal ? 3 : 0) + (texture ? 2 : 0);
  // Each value takes at least two bytes (a digit and a separator), each face at least four values.
  const std::uint64_t room = lines.remaining() + 1;
  if (saturatingMultiply(static_cast<std::uint64_t>(nv), 2 * perVertex) > room)
    throw InputError(file + ": header declares " + std::to_string(nv) +
                     " vertices but the file holds at most " +
                     std::to_string(room / (2 * perVertex)));
  // Saturating: a face count near 2^64 once wrapped the sum round to a small number, passed
  // this check and made reserve() throw (found by fuzz_off).
  if (saturatingAdd(saturatingMultiply(static_cast<std::uint64_t>(nv), 2 * perVertex),
                    saturatingMultiply(static_cast<std::uint64_t>(nf), 8)) > room)
    throw InputError(file + ": header declares " + std::to_string(nf) +
                     " faces but the file holds at most " +
                     std::to_string((room - static_cast<std::uint64_t>(nv) * 2 * perVertex) / 8));
  if (nv > static_cast<long long>(UINT32_MAX))
    throw InputError(file + ": more than 2^32 vertices cannot be indexed by faces");

  ReadResult result;
  result.format = "off";
  PointCloud& c = result.mesh.vertices;
  c.positions.resize(static_cast<std::size_t>(nv));
  if (normal) c.normals.resize(static_cast<std::size_t>(nv));
  if (color) c.colors.resize(static_cast<std::size_t>(nv));
  const long long step = nv / 100 + 1;
  for (long long i = 0; i < nv; ++i) {
    if (i % step == 0) reportProgress(options.progress, "reading vertices", double(i) / double(nv));
    if (!lines.next()) throw InputError(file + ": truncated in vertex " + std::to_string(i));
    const auto& w = lines.words;
    const std::string where =
        file + ": line " + std::to_string(lines.number) + ": vertex " + std::to_string(i) + ": ";
    if (w.size() < perVertex + (color ? 3 : 0))
      throw InputError(where + "expected " + std::to_string(perVertex + (color ? 3 : 0)) +
                       " values, found " + std::to_string(w.size()));
    double v[8];
    for (std::size_t k = 0; k < (normal ? 6u : 3u); ++k)
      if (!parseWholeNumber(w[k], v[k]))
        throw InputError(where + "'" + std::string(w[k].substr(0, 40)) + "' is not a number");
    c.positions[static_cast<std::size_t>(i)] = Eigen::Vector3d(v[0], v[1], v[2]);
    if (normal)
      c.normals[static_cast<std::size_t>(i)] = Eigen::Vector3f(
          static_cast<float>(v[3]), static_cast<float>(v[4]), static_cast<float>(v[5]));
    if (color) {
      // Integer colours are 0-255, decimal ones are already in [0, 1].
      const std::size_t first = normal ? 6 : 3;  // x y z [nx ny nz] r g b [a] [u v]
      bool integers = true;
      double rgb[3];
      for (std::size_t k = 0; k < 3; ++k) {
        long long iv;
        if (parseWholeNumber(w[first + k], iv))
          rgb[k] = static_cast<double>(iv);
        else if (parseWholeNumber(w[first + k], rgb[k]))
          integers = false;
        else
          throw InputError(where + "colour '" + std::string(w[first + k].substr(0, 40)) +
                           "' is not a number");
      }
      const double scale = integers ? 255.0 : 1.0;
      c.colors[static_cast<std::size_t>(i)] =
          Eigen::Vector3f(static_cast<float>(rgb[0] / scale), static_cast<float>(rgb[1] / scale),
                          static_cast<float>(rgb[2] / scale));
    }
  }
  result.mesh.faces.reserve(static_cast<std::size_t>(nf));
  const long long faceStep = nf / 100 + 1;
  for (long long f = 0; f < nf; ++f) {
    if (f % faceStep == 0)
      reportProgress(options.progress, "reading faces", double(f) / double(nf));
    if (!lines.next()) throw InputError(file + ": truncated in face " + std::to_string(f));
    const auto& w = lines.words;
    const std::string where =
        file + ": line " + std::to_string(lines.number) + ": face " + std::to_string(f) + ": ";
    long long n = 0;
    if (!parseWholeNumber(w[0], n) || n < 0)
      throw InputError(where + "bad vertex count '" + std::string(w[0].substr(0, 40)) + "'");
    if (n < 3)
      throw InputError(where + "has " + std::to_string(n) + " vertices (at least 3 needed)");
    if (static_cast<long long>(w.size()) < n + 1)
      throw InputError(where + "declares " + std::to_string(n) + " vertices but lists " +
                       std::to_string(w.size() - 1));
    std::uint32_t first = 0, previous = 0;
    for (long long k = 0; k < n; ++k) {
      long long index = 0;
      if (!parseWholeNumber(w[static_cast<std::size_t>(k + 1)], index) || index < 0 || index >= nv)
        throw InputError(where + "vertex index " +
                         std::string(w[static_cast<std::size_t>(k + 1)].substr(0, 40)) +
                         " out of range (" + std::to_string(nv) + " vertices)");
      const auto v = static_cast<std::uint32_t>(index);
      if (k == 0)
        first = v;
      else if (k >= 2)
        result.mesh.faces.push_back({first, previous, v});
      previous = v;
    }
  }
  reportProgress(options.progress, "reading vertices", 1.0);
  applyInvalidPolicy(file, result, options);
  return result;
}

void writeOff(const fs::path& path, const TriangleMesh& mesh, const WriteOptions& options) {
  const PointCloud& c = mesh.vertices;
  checkConsistent(c);
  const std::size_t n = c.size();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (auto v : mesh.faces[f])
      if (v >= n)
        throw InputError(path.string() + ": face " + std::to_string(f) + ": vertex index " +
                         std::to_string(v) + " out of range (" + std::to_string(n) + " vertices)");
  AtomicFile out(path);
  std::string text;
  text += c.hasColors() ? "C" : "";
  text += c.hasNormals() ? "NOFF\n" : "OFF\n";
  for (const auto& comment : options.comments) {
    std::string line = comment;
    std::replace(line.begin(), line.end(), '\n', ' ');
    text += "# " + line + "\n";
  }
  text += std::to_string(n) + " " + std::to_string(mesh.faces.size()) + " 0\n";
  constexpr std::size_t kFlushBytes = 1 << 20;  // large writes
  const std::size_t step = n / 100 + 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (i % step == 0) reportProgress(options.progress, "writing vertices", double(i) / double(n));
    for (int k = 0; k < 3; ++k) {
      if (k) text += ' ';
      appendShortest(text, c.positions[i][k]);
    }
    if (c.hasNormals())
      for (int k = 0; k < 3; ++k) {
        text += ' ';
        appendShortest(text, c.normals[i][k]);
      }
    if (c.hasColors()) {
      for (int k = 0; k < 3; ++k) {
        const float ch = c.colors[i][k];
        const double v = std::isfinite(ch) ? std::clamp(double(ch), 0.0, 1.0) : 0.0;
        text += ' ' + std::to_string(std::lround(v * 255.0));
      }
      text += " 255";
    }
    text += '\n';
    if (text.size() >= kFlushBytes) out.write(text), text.clear();
  }
  for (const auto& f : mesh.faces) {
    text += "3 " + std::to_string(f[0]) + ' ' + std::to_string(f[1]) + ' ' + std::to_string(f[2]) +
            '\n';
    if (text.size() >= kFlushBytes) out.write(text), text.clear();
  }
  out.write(text);
  reportProgress(options.progress, "writing vertices", 1.0);
  out.commit();
}

}  // namespace pf::pointcloud
