// Section 6.1 of Linsen (2001): multiresolution editing, and the JSON edit files.

#include "pointcloud/editing.h"

#include "pointcloud/parallel.h"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

namespace pf::pointcloud {

namespace {

// ---------------------------------------------------------------------------------------------
// A small JSON reader. The core links Eigen, nanoflann and TBB only (STYLE.md), and an edit file
// is a handful of numbers, so a recursive-descent parser of the JSON grammar is simpler than a
// new dependency and lets every message name the file, the line and the key.

struct JsonValue {
  enum class Type { Null, Bool, Number, String, Array, Object } type = Type::Null;
  bool boolean = false;
  double number = 0;
  std::string string;
  std::vector<JsonValue> array;
  std::vector<std::pair<std::string, JsonValue>> object;  // in file order
  const JsonValue* find(const std::string& key) const {
    for (const auto& kv : object)
      if (kv.first == key) return &kv.second;
    return nullptr;
  }
};

class JsonParser {
 public:
  JsonParser(const std::string& text, const std::string& source) : s_(text), source_(source) {}

  JsonValue document() {
    JsonValue v = value(0);
    skipSpace();
    if (pos_ != s_.size()) fail("unexpected text after the JSON value");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    std::size_t line = 1, column = 1;
    for (std::size_t i = 0; i < std::min(pos_, s_.size()); ++i) {
      if (s_[i] == '\n')
        ++line, column = 1;
      else
        ++column;
    }
    throw InputError(source_ + ": not valid JSON at line " + std::to_string(line) + ", column " +
                     std::to_string(column) + ": " + what);
  }
  void skipSpace() {
    while (pos_ < s_.size() &&
           (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r'))
      ++pos_;
  }
  bool literal(const char* word) {
    const std::size_t n = std::char_traits<char>::length(word);
    if (s_.compare(pos_, n, word) != 0) return false;
    pos_ += n;
    return true;
  }
  JsonValue value(int depth) {
    // Edit files are a few levels deep; the limit keeps hostile input from exhausting the stack.
    constexpr int kMaxDepth = 64;
    if (depth > kMaxDepth) fail("nested deeper than " + std::to_string(kMaxDepth) + " levels");
    skipSpace();
    if (pos_ >= s_.size()) fail("unexpected end of the text");
    JsonValue v;
    const char c = s_[pos_];
    if (c == '{') {
      v.type = JsonValue::Type::Object;
      ++pos_;
      skipSpace();
      if (pos_ < s_.size() && s_[pos_] == '}') return ++pos_, v;
      for (;;) {
        skipSpace();
        if (pos_ >= s_.size() || s_[pos_] != '"') fail("expected a key in quotes");
        std::string key = string();
        skipSpace();
        if (pos_ >= s_.size() || s_[pos_] != ':') fail("expected ':' after key \"" + key + "\"");
        ++pos_;
        for (const auto& kv : v.object)
          if (kv.first == key) fail("key \"" + key + "\" appears twice");
        v.object.emplace_back(std::move(key), value(depth + 1));
        skipSpace();
        if (pos_ < s_.size() && s_[pos_] == ',') {
          ++pos_;
          continue;
        }
        if (pos_ < s_.size() && s_[pos_] == '}') return ++pos_, v;
        fail("expected ',' or '}' in an object");
      }
    }
    if (c == '[') {
      v.type = JsonValue::Type::Array;
      ++pos_;
      skipSpace();
      if (pos_ < s_.size() && s_[pos_] == ']') return ++pos_, v;
      for (;;) {
        v.array.push_back(value(depth + 1));
        skipSpace();
        if (pos_ < s_.size() && s_[pos_] == ',') {
          ++pos_;
          continue;
        }
        if (pos_ < s_.size() && s_[pos_] == ']') return ++pos_, v;
        fail("expected ',' or ']' in an array");
      }
    }
    if (c == '"') {
      v.type = JsonValue::Type::String;
      v.string = string();
      return v;
    }
    if (literal("true")) return v.type = JsonValue::Type::Bool, v.boolean = true, v;
    if (literal("false")) return v.type = JsonValue::Type::Bool, v;
    if (literal("null")) return v;
    if (c == '-' || (c >= '0' && c <= '9')) {
      // The JSON number grammar: -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?
      const std::size_t start = pos_;
      auto digits = [&] {
        const std::size_t from = pos_;
        while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
        return pos_ > from;
      };
      if (s_[pos_] == '-') ++pos_;
      if (pos_ < s_.size() && s_[pos_] == '0')
        ++pos_;
      else if (!digits())
        fail("expected digits in a number");
      if (pos_ < s_.size() && s_[pos_] == '.') {
        ++pos_;
        if (!digits()) fail("expected digits after '.'");
      }
      if (pos_ < s_.size() && (s_[pos_] == 'e' || s_[pos_] == 'E')) {
        ++pos_;
        if (pos_ < s_.size() && (s_[pos_] == '+' || s_[pos_] == '-')) ++pos_;
        if (!digits()) fail("expected digits in the exponent");
      }
      v.type = JsonValue::Type::Number;
      const auto parsed = std::from_chars(s_.data() + start, s_.data() + pos_, v.number);
      if (parsed.ec != std::errc() || !std::isfinite(v.number)) {
        pos_ = start;
        fail("number out of range");
      }
      return v;
    }
    fail(std::string("unexpected character '") + c + "'");
  }
  std::string string() {
    ++pos_;  // the opening quote
    std::string out;
    while (pos_ < s_.size() && s_[pos_] != '"') {
      char c = s_[pos_++];
      if (static_cast<unsigned char>(c) < 0x20) fail("control character in a string");
      if (c == '\\') {
        if (pos_ >= s_.size()) break;
        c = s_[pos_++];
        switch (c) {
          case '"':
          case '\\':
          case '/':
            out += c;
            break;
          case 'b':
            out += '\b';
            break;
          case 'f':
            out += '\f';
            break;
          case 'n':
            out += '\n';
            break;
          case 'r':
            out += '\r';
            break;
          case 't':
            out += '\t';
            break;
          case 'u': {
            if (pos_ + 4 > s_.size()) fail("short \\u escape");
            unsigned code = 0;
            for (int i = 0; i < 4; ++i) {
              const char h = s_[pos_++];
              code <<= 4;
              if (h >= '0' && h <= '9')
                code |= unsigned(h - '0');
              else if (h >= 'a' && h <= 'f')
                code |= unsigned(h - 'a' + 10);
              else if (h >= 'A' && h <= 'F')
                code |= unsigned(h - 'A' + 10);
              else
                fail("bad \\u escape");
            }
            // Keys and values of edit files are ASCII; other code points are kept as UTF-8.
            if (code < 0x80) {
              out += char(code);
            } else if (code < 0x800) {
              out += char(0xC0 | (code >> 6));
              out += char(0x80 | (code & 0x3F));
            } else {
              out += char(0xE0 | (code >> 12));
              out += char(0x80 | ((code >> 6) & 0x3F));
              out += char(0x80 | (code & 0x3F));
            }
            break;
          }
          default:
            fail(std::string("bad escape '\\") + c + "'");
        }
      } else {
        out += c;
      }
    }
    if (pos_ >= s_.size()) fail("unterminated string");
    ++pos_;  // the closing quote
    return out;
  }

  const std::string& s_;
  const std::string& source_;
  std::size_t pos_ = 0;
};

// Typed access with messages naming the file and the key path ("region.radius").
class EditReader {
 public:
  explicit EditReader(const std::string& source) : source_(source) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw InputError(source_ + ": key \"" + key + "\": " + what);
  }
  static const char* typeName(const JsonValue& v) {
    switch (v.type) {
      case JsonValue::Type::Null:
        return "null";
      case JsonValue::Type::Bool:
        return "a boolean";
      case JsonValue::Type::Number:
        return "a number";
      case JsonValue::Type::String:
        return "a string";
      case JsonValue::Type::Array:
        return "an array";
      case JsonValue::Type::Object:
        return "an object";
    }
    return "?";
  }
  void onlyKeys(const JsonValue& object, const std::string& path,
                std::initializer_list<const char*> allowed) const {
    for (const auto& kv : object.object) {
      bool known = false;
      for (const char* a : allowed) known = known || kv.first == a;
      if (!known) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        fail(path + kv.first, "unknown key (expected one of: " + list + ")");
      }
    }
  }
  double number(const JsonValue& v, const std::string& key) const {
    if (v.type != JsonValue::Type::Number)
      fail(key, std::string("must be a number, got ") + typeName(v));
    return v.number;
  }
  double nonNegative(const JsonValue& v, const std::string& key) const {
    const double x = number(v, key);
    if (!(x >= 0)) fail(key, "must be >= 0, got " + std::to_string(x));
    return x;
  }
  double positive(const JsonValue& v, const std::string& key) const {
    const double x = number(v, key);
    if (!(x > 0)) fail(key, "must be > 0, got " + std::to_string(x));
    return x;
  }
  std::vector<double> numbers(const JsonValue& v, const std::string& key, std::size_t n) const {
    if (v.type != JsonValue::Type::Array || v.array.size() != n)
      fail(key,
           "must be an array of " + std::to_string(n) + " numbers, got " +
               (v.type == JsonValue::Type::Array ? "an array of " + std::to_string(v.array.size())
                                                 : std::string(typeName(v))));
    std::vector<double> out;
    for (std::size_t i = 0; i < n; ++i)
      out.push_back(number(v.array[i], key + "[" + std::to_string(i) + "]"));
    return out;
  }
  Eigen::Vector3d vector3(const JsonValue& v, const std::string& key) const {
    const auto x = numbers(v, key, 3);
    return {x[0], x[1], x[2]};
  }
  const JsonValue& required(const JsonValue& object, const std::string& path,
                            const std::string& key) const {
    const JsonValue* v = object.find(key);
    if (!v) fail(path + key, "missing");
    return *v;
  }

 private:
  const std::string& source_;
};

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// Distance from p to the region (0 inside).
double distanceOutside(const EditRegion& r, const Eigen::Vector3d& p) {
  switch (r.shape) {
    case RegionShape::Everything:
      return 0;
    case RegionShape::Sphere:
      return std::max(0.0, (p - r.center).norm() - r.radius);
    case RegionShape::Box: {
      const Eigen::Vector3d below = (r.min - p).cwiseMax(0.0);
      const Eigen::Vector3d above = (p - r.max).cwiseMax(0.0);
      return (below + above).norm();
    }
  }
  return 0;
}

// The edits' map and its Jacobian by central differences: exact for affine maps up to rounding,
// and a step of 1e-6 of the point's scale keeps the truncation and rounding errors of the
// smooth (C^1) transitions both near 1e-6 relative, ample for a normal's direction.
Eigen::Matrix3d jacobian(const std::vector<Edit>& edits, const Eigen::Vector3d& p) {
  auto map = [&](Eigen::Vector3d x) {
    for (const Edit& e : edits) x = applyEdit(e, x);
    return x;
  };
  const double h = 1e-6 * std::max(1.0, p.cwiseAbs().maxCoeff());
  Eigen::Matrix3d J;
  for (int a = 0; a < 3; ++a) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[a] = h;
    J.col(a) = (map(p + d) - map(p - d)) / (2 * h);
  }
  return J;
}

// Points per parallel task: an edit of one point is a few tens of nanoseconds.
constexpr std::size_t kPointsPerTask = 4096;

double secondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The hierarchy whose coarse level is `level` (a finer level of `h`) and whose records are the
// ones of `h` not yet reinserted at that level.
MultiresolutionHierarchy truncatedAt(const MultiresolutionHierarchy& h, LevelCloud level) {
  MultiresolutionHierarchy t;
  const std::size_t inserted = level.cloud.size() - h.coarse.size();
  const std::size_t keep = h.records() - inserted;  // records 0 .. keep-1 stay records
  t.totalPoints = h.totalPoints;
  t.coarse = std::move(level.cloud);
  t.coarseIds = std::move(level.ids);
  t.recordIds.assign(h.recordIds.begin(), h.recordIds.begin() + keep);
  t.recordClosed.assign(h.recordClosed.begin(), h.recordClosed.begin() + keep);
  t.ringOffsets.assign(h.ringOffsets.begin(), h.ringOffsets.begin() + keep + 1);
  t.ringIds.assign(h.ringIds.begin(), h.ringIds.begin() + t.ringOffsets.back());
  t.gammas.assign(h.gammas.begin(), h.gammas.begin() + t.ringOffsets.back());
  t.details.assign(h.details.begin(), h.details.begin() + keep);
  auto prefix = [keep](const auto& v) {
    using V = std::decay_t<decltype(v)>;
    return v.empty() ? V() : V(v.begin(), v.begin() + keep);
  };
  t.recordNormals = prefix(h.recordNormals);
  t.recordColors = prefix(h.recordColors);
  t.recordScanIds = prefix(h.recordScanIds);
  for (const auto& field : h.recordScalars) t.recordScalars.push_back(prefix(field));
  return t;
}

// editHierarchy, with the unedited positions of every point when the caller has them (else
// they are rebuilt by reinsertion, for the normals' Jacobians).
EditResult editLevel(const MultiresolutionHierarchy& hierarchy, double level,
                     const std::vector<Edit>& edits, int threads,
                     const std::vector<Eigen::Vector3d>* originalPositions);

}  // namespace

double regionWeight(const EditRegion& region, const Eigen::Vector3d& p) {
  const double d = distanceOutside(region, p);
  if (d <= 0) return 1.0;
  if (!(region.falloff > 0)) return 0.0;
  return smoothstep(1.0 - d / region.falloff);
}

Eigen::Vector3d applyEdit(const Edit& edit, const Eigen::Vector3d& p) {
  const double s = regionWeight(edit.region, p);
  if (s <= 0) return p;
  switch (edit.kind) {
    case EditKind::Transform: {
      const Eigen::Vector3d q =
          edit.transform.topLeftCorner<3, 3>() * p + edit.transform.topRightCorner<3, 1>();
      return s == 1.0 ? q : Eigen::Vector3d(p + s * (q - p));
    }
    case EditKind::Rotation: {
      // Blending the angle (not the displacement) keeps the transition zone from shrinking.
      const Eigen::AngleAxisd turn(s * edit.angle, edit.axis);
      return edit.origin + turn * (p - edit.origin);
    }
    case EditKind::Handles: {
      Eigen::Vector3d q = p;
      for (const EditHandle& h : edit.handles) {
        const double t2 = (p - h.point).squaredNorm() / (h.radius * h.radius);
        if (t2 >= 1) continue;
        const double w = (1 - t2) * (1 - t2) * (1 - t2);
        q += s * w * h.displacement;
      }
      return q;
    }
  }
  return p;
}

void applyEdits(const std::vector<Edit>& edits, std::vector<Eigen::Vector3d>& positions,
                int threads) {
  if (edits.empty()) return;
  parallelFor(
      positions.size(), threads,
      [&](std::size_t i) {
        for (const Edit& e : edits) positions[i] = applyEdit(e, positions[i]);
      },
      kPointsPerTask);
}

Edit parseEdit(const std::string& json, const std::string& source) {
  const JsonValue doc = JsonParser(json, source).document();
  const EditReader r(source);
  if (doc.type != JsonValue::Type::Object)
    throw InputError(source + ": an edit must be a JSON object, got " + EditReader::typeName(doc));
  r.onlyKeys(doc, "", {"transform", "rotation", "handles", "region", "falloff"});
  Edit e;
  const JsonValue* transform = doc.find("transform");
  const JsonValue* rotation = doc.find("rotation");
  const JsonValue* handles = doc.find("handles");
  const int kinds = int(transform != nullptr) + int(rotation != nullptr) + int(handles != nullptr);
  if (kinds != 1)
    throw InputError(source +
                     ": an edit needs exactly one of the keys \"transform\", "
                     "\"rotation\", \"handles\" (found " +
                     std::to_string(kinds) + ")");
  if (transform) {
    e.kind = EditKind::Transform;
    const auto m = r.numbers(*transform, "transform", 16);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) e.transform(i, j) = m[std::size_t(4 * i + j)];
    if (e.transform.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
      r.fail("transform", "must be affine: the last row must be 0 0 0 1");
  } else if (rotation) {
    e.kind = EditKind::Rotation;
    if (rotation->type != JsonValue::Type::Object)
      r.fail("rotation", std::string("must be an object, got ") + EditReader::typeName(*rotation));
    r.onlyKeys(*rotation, "rotation.", {"axis", "origin", "angle", "angle_deg"});
    const Eigen::Vector3d axis =
        r.vector3(r.required(*rotation, "rotation.", "axis"), "rotation.axis");
    if (!(axis.norm() > 0)) r.fail("rotation.axis", "must not be the zero vector");
    e.axis = axis.normalized();
    if (const JsonValue* o = rotation->find("origin")) e.origin = r.vector3(*o, "rotation.origin");
    const JsonValue* rad = rotation->find("angle");
    const JsonValue* deg = rotation->find("angle_deg");
    if ((rad != nullptr) == (deg != nullptr))
      r.fail("rotation.angle", "give exactly one of \"angle\" (radians) and \"angle_deg\"");
    e.angle = rad ? r.number(*rad, "rotation.angle")
                  : r.number(*deg, "rotation.angle_deg") * M_PI / 180.0;
  } else {
    e.kind = EditKind::Handles;
    if (handles->type != JsonValue::Type::Array || handles->array.empty())
      r.fail("handles", "must be a non-empty array of {\"point\", \"displacement\", \"radius\"}");
    for (std::size_t i = 0; i < handles->array.size(); ++i) {
      const JsonValue& h = handles->array[i];
      const std::string path = "handles[" + std::to_string(i) + "].";
      if (h.type != JsonValue::Type::Object)
        r.fail(path.substr(0, path.size() - 1),
               std::string("must be an object, got ") + EditReader::typeName(h));
      r.onlyKeys(h, path, {"point", "displacement", "radius"});
      EditHandle handle;
      handle.point = r.vector3(r.required(h, path, "point"), path + "point");
      handle.displacement = r.vector3(r.required(h, path, "displacement"), path + "displacement");
      handle.radius = r.positive(r.required(h, path, "radius"), path + "radius");
      e.handles.push_back(handle);
    }
  }
  if (const JsonValue* region = doc.find("region")) {
    if (region->type != JsonValue::Type::Object)
      r.fail("region", std::string("must be an object, got ") + EditReader::typeName(*region));
    r.onlyKeys(*region, "region.", {"center", "radius", "min", "max"});
    const bool sphere = region->find("center") || region->find("radius");
    const bool box = region->find("min") || region->find("max");
    if (sphere == box)
      r.fail("region",
             "give either \"center\" and \"radius\" (a sphere) or \"min\" and \"max\" "
             "(a box)");
    if (sphere) {
      e.region.shape = RegionShape::Sphere;
      e.region.center = r.vector3(r.required(*region, "region.", "center"), "region.center");
      e.region.radius = r.positive(r.required(*region, "region.", "radius"), "region.radius");
    } else {
      e.region.shape = RegionShape::Box;
      e.region.min = r.vector3(r.required(*region, "region.", "min"), "region.min");
      e.region.max = r.vector3(r.required(*region, "region.", "max"), "region.max");
      if (!(e.region.min.array() <= e.region.max.array()).all())
        r.fail("region.max", "must be >= region.min in every coordinate");
    }
  }
  if (const JsonValue* f = doc.find("falloff")) e.region.falloff = r.nonNegative(*f, "falloff");
  return e;
}

Edit readEdit(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path.string() + ": no such file");
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path.string() + ": is a directory, not an edit file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  return parseEdit(text.str(), path.string());
}

EditResult editHierarchy(const MultiresolutionHierarchy& hierarchy, double level,
                         const std::vector<Edit>& edits, int threads) {
  return editLevel(hierarchy, level, edits, threads, nullptr);
}

namespace {

EditResult editLevel(const MultiresolutionHierarchy& hierarchy, double level,
                     const std::vector<Edit>& edits, int threads,
                     const std::vector<Eigen::Vector3d>* originalPositions) {
  EditResult result;
  const auto start = std::chrono::steady_clock::now();
  const std::size_t target = levelPoints(hierarchy, std::isfinite(level) ? level : 0.0);
  // A level finer than the coarse one becomes the coarse level of a shorter hierarchy; the
  // coarse level itself is edited in place.
  std::unique_ptr<MultiresolutionHierarchy> finer;
  if (target > hierarchy.coarse.size())
    finer = std::make_unique<MultiresolutionHierarchy>(
        truncatedAt(hierarchy, reinsert(hierarchy, target)));
  const MultiresolutionHierarchy& h = finer ? *finer : hierarchy;
  std::vector<Eigen::Vector3d> moved = h.coarse.positions;
  applyEdits(edits, moved, threads);
  result.levelPoints = moved.size();
  for (std::size_t i = 0; i < moved.size(); ++i)
    result.movedPoints += moved[i] != h.coarse.positions[i] ? 1 : 0;
  result.secondsEdit = secondsSince(start);

  const auto reinsertion = std::chrono::steady_clock::now();
  LevelCloud out = reinsert(h, h.coarse.size() + h.records(), &moved);
  result.secondsReinsertion = secondsSince(reinsertion);
  // With every record reinserted the ids are 0 .. n-1: out.cloud is in the original order.
  result.cloud = std::move(out.cloud);
  if (result.cloud.hasNormals() && !edits.empty()) {
    // The Jacobian is taken where the point was before the edit.
    LevelCloud rebuilt;
    if (!originalPositions || originalPositions->size() != result.cloud.size()) {
      rebuilt = reinsert(hierarchy, hierarchy.coarse.size() + hierarchy.records());
      originalPositions = &rebuilt.cloud.positions;
    }
    parallelFor(
        result.cloud.size(), threads,
        [&](std::size_t i) {
          const Eigen::Matrix3d J = jacobian(edits, (*originalPositions)[i]);
          const double det = J.determinant();
          if (!(std::abs(det) > 0) || !std::isfinite(det)) return;  // a collapsing edit: keep it
          Eigen::Vector3d n = J.inverse().transpose() * result.cloud.normals[i].cast<double>();
          if (n.norm() > 0) result.cloud.normals[i] = n.normalized().cast<float>();
        },
        kPointsPerTask);
  }
  return result;
}

}  // namespace

EditResult editPointCloud(const PointCloud& cloud, double level, const std::vector<Edit>& edits,
                          const EditOptions& options) {
  if (!(level > 0 && level <= 1))
    throw InputError("edit: level " + std::to_string(level) + " must be in (0, 1]");
  const auto start = std::chrono::steady_clock::now();
  ReductionOptions reduction = options.reduction;
  reduction.targetPoints = 0;
  reduction.keepFraction = level;
  reduction.recordDetails = true;
  if (options.progress) reduction.progress = options.progress;
  if (options.threads != 0) reduction.threads = options.threads;
  const ReductionResult reduced = reducePointCloud(cloud, reduction);
  const double secondsReduction = secondsSince(start);
  EditResult result = editLevel(reduced.hierarchy, 0.0, edits, options.threads, &cloud.positions);
  result.secondsReduction = secondsReduction;
  return result;
}

}  // namespace pf::pointcloud
