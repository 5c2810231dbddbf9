#include "apps/pointfan/report_inputs.h"

#include "pointcloud/progress.h"

#include <algorithm>
#include <fstream>
#include <sstream>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

bool hasAll(const nlohmann::json& j, std::initializer_list<const char*> keys) {
  return std::all_of(keys.begin(), keys.end(), [&](const char* k) { return j.contains(k); });
}

bool isEvaluation(const nlohmann::json& j) {
  if (!hasAll(j, {"candidates", "views"}) || !j["candidates"].is_object() ||
      j["candidates"].empty())
    return false;
  for (const auto& [name, c] : j["candidates"].items())
    if (!c.is_object() || !(c.contains("psnr") || c.contains("chamfer"))) return false;
  return true;
}
bool isTable1(const nlohmann::json& j) {
  return hasAll(j, {"machine", "rows", "sizes"}) && j["rows"].is_array();
}
bool isMerge(const nlohmann::json& j) {
  return hasAll(j, {"scans", "points_out", "converged"}) && j["scans"].is_array();
}
bool isReconstruct(const nlohmann::json& j) {
  return hasAll(j, {"method", "vertices", "faces"}) && j["method"].is_string();
}
bool isFans(const nlohmann::json& j) {
  return hasAll(j, {"triangles", "triangles_before_dedup", "boundary_points"});
}
bool isMeasuredReduction(const nlohmann::json& j) {
  return hasAll(j, {"fan_distance_mean", "weights", "points_in", "points_out"}) &&
         j["weights"].is_object();
}

// Figure 7's two reductions: M_d alone (the distance weight only) or the full M (every weight).
enum class Weights { DistanceOnly, Full, Other };
Weights weightsOf(const nlohmann::json& j) {
  bool others = false, allOne = true;
  for (const auto& [key, w] : j["weights"].items()) {
    const double v = w.is_number() ? w.get<double>() : -1;
    if (key != "d" && v != 0) others = true;
    if (v != 1) allOne = false;
  }
  if (allOne) return Weights::Full;
  return !others && j["weights"].value("d", 0.0) > 0 ? Weights::DistanceOnly : Weights::Other;
}

nlohmann::json parseJsonFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  try {
    return nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path.string() + ": not valid JSON (" + e.what() +
                     "); remove it or run its command again");
  }
}

bool sameFolder(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  return !b.empty() && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

// The first of `candidates` that is a file, or empty.
fs::path firstFile(std::initializer_list<fs::path> candidates) {
  std::error_code ec;
  for (const auto& p : candidates)
    if (!p.empty() && fs::is_regular_file(p, ec)) return p;
  return {};
}

// A file a run recorded (as its command line named it, relative to where it ran): as recorded,
// else by its name in `dir`, beside the JSON, or one folder above the JSON.
fs::path locate(const std::string& recorded, const fs::path& dir, const fs::path& json) {
  if (recorded.empty()) return {};
  const fs::path p(recorded);
  return firstFile({p, dir / p.filename(), json.parent_path() / p.filename(),
                    json.parent_path().parent_path() / p.filename()});
}

// A folder with its own page (a sweep, the paper's figures, an earlier report): its JSON files
// are its own results, not the ones reported on here.
bool isOtherPage(const fs::path& folder) {
  std::error_code ec;
  for (const char* file : {"sweep.json", "index.html", "report.html"})
    if (fs::exists(folder / file, ec)) return true;
  return false;
}

}  // namespace

ReportInputs findReportInputs(const fs::path& dir, const FindOptions& options) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw InputError(dir.string() + ": no such folder");
  if (!fs::is_directory(dir, ec)) throw InputError(dir.string() + ": not a folder");
  ReportInputs in;
  in.dir = dir;

  std::vector<fs::path> files, folders = {dir};
  for (fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec),
       end;
       !ec && it != end; it.increment(ec)) {
    const fs::path& p = it->path();
    const std::string name = p.filename().string();
    if (it->is_directory(ec)) {
      if (name.rfind('.', 0) == 0 || it.depth() >= options.maxDepth ||
          sameFolder(p, options.skip) || name == "viewer" || isOtherPage(p)) {
        it.disable_recursion_pending();
        continue;
      }
      folders.push_back(p);
    } else if (p.extension() == ".json" && name.rfind('.', 0) != 0 && it->is_regular_file(ec)) {
      files.push_back(p);
    }
  }
  if (ec) throw InputError(dir.string() + ": cannot be searched (" + ec.message() + ")");
  std::sort(files.begin(), files.end());  // the same choice on every run

  std::vector<FoundJson>& runs = in.runs;
  for (const auto& path : files) {
    FoundJson f{path, parseJsonFile(path)};
    const auto& j = f.json;
    if (!j.is_object()) continue;
    if (isEvaluation(j)) {
      if (!in.evaluation || j["candidates"].size() > in.evaluation->json["candidates"].size())
        in.evaluation = f;
    } else if (isTable1(j)) {
      // The one beside its plot (the demo's steps/table1.json is a copy of table1/table1.json).
      if (!in.table1 || (!fs::exists(in.table1->path.parent_path() / "table1.svg", ec) &&
                         fs::exists(path.parent_path() / "table1.svg", ec)))
        in.table1 = f;
    } else if (isMerge(j)) {
      if (!in.merge) in.merge = f;
    } else if (j.contains("pipeline") && j["pipeline"].is_array()) {
      if (!in.pipeline) in.pipeline = f;
    } else if (isReconstruct(j) || isFans(j)) {
      runs.push_back(f);
    } else if (isMeasuredReduction(j)) {
      const Weights w = weightsOf(j);
      if (w == Weights::DistanceOnly && !in.figure7Distances) in.figure7Distances = f;
      if (w == Weights::Full && !in.figure7Information) in.figure7Information = f;
    }
  }
  if (!in.evaluation && !in.table1 && !in.merge && runs.empty())
    throw InputError(dir.string() +
                     ": no results found (the --json files of pointfan evaluate, table1, merge, "
                     "reconstruct or fans; see pointfan report --help)");

  const nlohmann::json pipeline = in.pipeline ? in.pipeline->json : nlohmann::json::object();
  if (in.evaluation) {
    const fs::path& at = in.evaluation->path;
    const auto& candidates = in.evaluation->json["candidates"];
    for (const auto& [name, c] : candidates.items()) {
      const std::string file = c.value("file", std::string());
      const fs::path located = locate(file, dir, at);
      if (!located.empty()) in.candidateFiles[name] = located;
      // The run that made the candidate: its JSON named after the candidate or its file.
      const std::string stem = fs::path(file).stem().string();
      for (const auto& r : runs) {
        const std::string s = r.path.stem().string();
        if (s == name || (!stem.empty() && s == stem)) {
          in.timings[name] = r;
          if (s == name) break;
        }
      }
    }
    // The pictures: beside the JSON, in DIR/eval, or in any folder searched, whichever holds
    // the distances of the first candidate.
    const std::string probe = candidates.begin().key() + "-distances.ply";
    std::vector<fs::path> places = {at.parent_path(), dir / "eval"};
    places.insert(places.end(), folders.begin(), folders.end());
    for (const auto& place : places)
      if (fs::is_regular_file(place / probe, ec)) {
        in.evalDir = place;
        break;
      }
    const std::string recorded =
        !options.reference.empty()
            ? options.reference.string()
            : pipeline.value("reference", in.evaluation->json.value("reference", std::string()));
    in.reference = locate(recorded, dir, at);
    if (!options.reference.empty() && in.reference.empty())
      throw InputError(options.reference.string() + ": no such file");
  }
  if (fs::exists(dir / "modelling" / "images" / "0-fans-v00-shaded.png", ec))
    in.modelling = dir / "modelling";
  if (in.figure7Distances && in.figure7Information &&
      fs::exists(dir / "figure7" / "images" / "0-distances-fans-v00-shaded.png", ec))
    in.figure7 = dir / "figure7";
  auto folderWith = [&](const fs::path& given, const char* key, const fs::path& inside,
                        const char* file) -> fs::path {
    for (const fs::path& p : {given, fs::path(pipeline.value(key, std::string())), inside})
      if (!p.empty() && fs::is_regular_file(p / file, ec)) return p;
    return {};
  };
  in.sweep = folderWith(options.sweep, "sweep", dir / "sweep", "sweep.json");
  if (!in.sweep.empty() && !fs::exists(in.sweep / "index.html", ec)) in.sweep.clear();
  in.figures = folderWith(options.figures, "figures", dir / "figures", "index.html");
  return in;
}

}  // namespace pf::cli
