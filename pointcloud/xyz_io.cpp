#include "pointcloud/xyz_io.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/text_numbers.h"

#include <charconv>
#include <string_view>
#include <vector>

namespace pf::pointcloud {

namespace fs = std::filesystem;

namespace {

bool isSeparator(char ch) {
  return ch == ' ' || ch == '\t' || ch == '\r' || ch == ',';
}

}  // namespace

ReadResult readXyz(const fs::path& path, const ReadOptions& options) {
  const std::string file = path.string();
  FileBytes bytes(path);
  if (bytes.size() == 0) throw InputError(file + ": empty file");
  ReadResult result;
  result.format = "xyz";
  PointCloud& c = result.mesh.vertices;
  const char* p = bytes.data();
  const char* end = p + bytes.size();
  std::size_t columns = 0;
  std::uint64_t line = 0;
  std::string_view words[7];
  const std::size_t progressBytes = bytes.size() / 100 + 1;
  std::size_t nextReport = 0;
  while (p < end) {
    const auto offset = static_cast<std::size_t>(p - bytes.data());
    if (offset >= nextReport) {
      reportProgress(options.progress, "reading points", double(offset) / double(bytes.size()));
      nextReport = offset + progressBytes;
    }
    const char* start = p;
    while (p < end && *p != '\n') ++p;
    const char* stop = p;
    if (p < end) ++p;
    ++line;
    std::size_t n = 0;
    for (const char* q = start; q < stop;) {
      while (q < stop && isSeparator(*q)) ++q;
      if (q == stop || *q == '#') break;
      const char* w = q;
      while (q < stop && !isSeparator(*q) && *q != '#') ++q;
      if (n < 7) words[n] = std::string_view(w, static_cast<std::size_t>(q - w));
      ++n;
    }
    if (n == 0) continue;
    const std::string where = file + ": line " + std::to_string(line) + ": ";
    if (n != 3 && n != 6)
      throw InputError(where + std::to_string(n) + " columns (expected x y z or x y z nx ny nz)");
    if (columns == 0) columns = n;
    if (n != columns)
      throw InputError(where + std::to_string(n) + " columns, but earlier lines have " +
                       std::to_string(columns));
    double v[6];
    for (std::size_t k = 0; k < n; ++k)
      if (!parseWholeNumber(words[k], v[k]))
        throw InputError(where + "'" + std::string(words[k].substr(0, 40)) + "' is not a number");
    c.positions.emplace_back(v[0], v[1], v[2]);
    if (n == 6)
      c.normals.emplace_back(static_cast<float>(v[3]), static_cast<float>(v[4]),
                             static_cast<float>(v[5]));
  }
  reportProgress(options.progress, "reading points", 1.0);
  applyInvalidPolicy(file, result, options);
  return result;
}

void writeXyz(const fs::path& path, const PointCloud& cloud, const WriteOptions& options) {
  checkConsistent(cloud);
  AtomicFile out(path);
  std::string text;
  for (const auto& comment : options.comments) {
    std::string lineText = comment;
    for (char& ch : lineText)
      if (ch == '\n') ch = ' ';
    text += "# " + lineText + "\n";
  }
  constexpr std::size_t kFlushBytes = 1 << 20;  // large writes
  const std::size_t n = cloud.size();
  const std::size_t step = n / 100 + 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (i % step == 0) reportProgress(options.progress, "writing points", double(i) / double(n));
    for (int k = 0; k < 3; ++k) {
      if (k) text += ' ';
      appendShortest(text, cloud.positions[i][k]);
    }
    if (cloud.hasNormals())
      for (int k = 0; k < 3; ++k) {
        text += ' ';
        appendShortest(text, cloud.normals[i][k]);
      }
    text += '\n';
    if (text.size() >= kFlushBytes) out.write(text), text.clear();
  }
  out.write(text);
  reportProgress(options.progress, "writing points", 1.0);
  out.commit();
}

}  // namespace pf::pointcloud
