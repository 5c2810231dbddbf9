#pragma once
// What `pointfan report DIR` (and the demo's page) is made from: the --json figures of earlier
// runs found in a folder, each recognised by its keys (see findReportInputs), with the files
// they refer to.

#include <nlohmann/json.hpp>

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace pf::cli {

/// One JSON file found: where it is and what it holds.
struct FoundJson {
  std::filesystem::path path;
  nlohmann::json json;
};

/// The results found in a folder.
struct ReportInputs {
  std::filesystem::path dir;  ///< the folder searched; pictures are linked relative to it
  /// The demo's record of its steps (pipeline.json: `pipeline`, `registration_errors`, ...).
  std::optional<FoundJson> pipeline;
  std::optional<FoundJson> evaluation;  ///< `pointfan evaluate`: the one with most candidates
  std::filesystem::path evalDir;        ///< the folder of its pictures and NAME-distances.ply
  std::filesystem::path reference;      ///< its reference mesh, when known and present
  /// Per evaluated candidate: the reconstruct or fans run that made it (its timing).
  std::map<std::string, FoundJson> timings;
  /// Per evaluated candidate: the candidate's file, when it is still there (the viewer's mesh).
  std::map<std::string, std::filesystem::path> candidateFiles;
  std::vector<FoundJson> runs;      ///< every reconstruct and fans run found, by path
  std::optional<FoundJson> table1;  ///< `pointfan table1` (table1.json beside table1.svg)
  std::optional<FoundJson> merge;   ///< `pointfan merge`
  /// `pointfan reduce --measure` by M_d alone (weights d=1, others 0) and by the full M (all 1):
  /// the paper's Figure 7.
  std::optional<FoundJson> figure7Distances, figure7Information;
  std::filesystem::path modelling;  ///< the demo's modelling/ folder, when its pictures are there
  std::filesystem::path figure7;    ///< the demo's figure7/ folder, when its pictures are there
  std::filesystem::path sweep;      ///< a `pointfan sweep` folder (sweep.json, index.html)
  std::filesystem::path figures;    ///< a `pointfan figures` folder (index.html)
};

/// What findReportInputs skips and where else it looks.
struct FindOptions {
  std::filesystem::path skip;       ///< a folder not to search (the report's own output)
  std::filesystem::path reference;  ///< the reference mesh, overriding what evaluate recorded
  std::filesystem::path sweep;      ///< a sweep folder outside `dir`
  std::filesystem::path figures;    ///< a figures folder outside `dir`
  int maxDepth = 4;                 ///< folder levels searched below `dir`
};

/// Searches `dir` (and its folders, `maxDepth` levels, hidden ones skipped) for *.json files
/// and recognises each by its keys: evaluate (`candidates` of objects with `psnr` or `chamfer`,
/// and `views`), table1 (`machine`, `rows`, `sizes`), merge (`scans`, `points_out`,
/// `converged`), reconstruct (`method`, `vertices`, `faces`), fans (`triangles`,
/// `triangles_before_dedup`, `boundary_points`), reduce --measure (`fan_distance_mean`,
/// `weights`) and the demo's pipeline.json (`pipeline`). A candidate NAME=FILE of evaluate is
/// timed by the reconstruct or fans JSON named NAME.json or after FILE's stem. Throws
/// InputError naming the folder when it is missing or holds none of these, and naming the file
/// when a .json file is not valid JSON.
ReportInputs findReportInputs(const std::filesystem::path& dir, const FindOptions& options = {});

}  // namespace pf::cli
