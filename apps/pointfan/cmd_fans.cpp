// pointfan fans: neighbourhoods with the angle criterion, oriented normals and deduplicated
// triangle fans (Linsen 2001, Section 3); `pointfan normals`: the same up to the normals.

#include "apps/pointfan/cli.h"
#include "apps/pointfan/neighbourhood_options.h"
#include "pointcloud/fans.h"

#include <cmath>
#include <filesystem>
#include <memory>

namespace pf::cli {

namespace {

struct FansArgs {
  NeighbourhoodArgs nb;
  std::string input;
  std::string out;
  bool ascii = false;
  std::string triangles = "select";
  bool cover = false;
  bool allFans = false;
};

int runFans(const FansArgs& a, Cli& cli) {
  pointcloud::FanOptions options;
  options.normals.neighbourhood = neighbourhoodOptions(a.nb, cli);  // first, as in smooth
  options.triangles = a.allFans ? pointcloud::FanTriangleSet::kAll
                      : a.cover ? pointcloud::FanTriangleSet::kCovered
                                : pointcloud::fanTriangleSetOf(a.triangles);
  const bool cover = options.triangles == pointcloud::FanTriangleSet::kCovered;
  const bool selected = options.triangles == pointcloud::FanTriangleSet::kSelected;
  requireInputAndOutput(a.input, a.out);
  cli.declareOutput(a.out);
  pointcloud::PointCloud cloud = cli.timed("read", [&] { return cli.read(a.input); }).mesh.vertices;
  const std::size_t points = cloud.size();
  pointcloud::FanResult r = pointcloud::computeFans(std::move(cloud), options);
  cli.time("neighbourhoods", r.secondsNeighbourhoods);
  cli.time("normals", r.secondsNormals);
  cli.time("orientation", r.secondsOrientation);
  cli.time("fans", r.secondsFans);
  if (cover) cli.time("cover", r.secondsCover);
  if (selected) cli.time("selection", r.secondsCover);
  pointcloud::WriteOptions w;
  w.ascii = a.ascii;
  w.progress = cli.progress();
  w.comments = {"pointfan fans k=" + std::to_string(a.nb.k) +
                " max-angle-deg=" + std::to_string(a.nb.maxAngleDeg)};
  cli.timed("write", [&] { pointcloud::writeFile(a.out, r.mesh, w); });
  cli.json["points"] = points;
  cli.json["triangles"] = r.mesh.faces.size();
  cli.json["triangles_before_dedup"] = r.trianglesBeforeDedup;
  cli.json["triangles_before_cover"] = r.trianglesBeforeCover;
  cli.json["triangle_set"] = pointcloud::fanTriangleSetName(options.triangles);
  cli.json["cover"] = cover;
  if (selected) {
    cli.json["selection_greedy"] = r.selectionGreedy;
    cli.json["selection_filled"] = r.selectionFilled;
    cli.json["selection_folded"] = r.selectionFolded;
    cli.json["selection_passes"] = r.selectionPasses;
  }
  if (cover) {
    cli.json["cover_dropped"] = r.trianglesBeforeCover - r.mesh.faces.size();
    cli.json["cover_dropped_by_two"] = r.coverDroppedByTwo;
    cli.json["cover_dropped_slivers"] = r.coverDroppedSlivers;
  }
  cli.json["triangles_per_point"] = points > 0 ? double(r.mesh.faces.size()) / double(points) : 0.0;
  cli.json["boundary_points"] = r.boundaryPoints;
  cli.json["components"] = r.components;
  cli.json["peak_rss_bytes"] = peakResidentBytes();
  cli.out() << a.out << ": " << points << " points, " << r.mesh.faces.size() << " triangles ("
            << r.trianglesBeforeDedup << " before removing duplicates, " << r.trianglesBeforeCover
            << (selected ? " before the selection"
                : cover  ? " before removing covered ones"
                         : " distinct")
            << "), " << r.boundaryPoints << " boundary points, " << r.components << " components\n";
  return kOk;
}

}  // namespace

void add_fans_command(CLI::App& app, Cli& cli) {
  auto a = std::make_shared<FansArgs>();
  CLI::App* cmd = app.add_subcommand(
      "fans",
      "Neighbourhoods (angle criterion), oriented normals and triangle fans with duplicates "
      "removed (Linsen 2001, Section 3); output vertices carry the normals");
  cmd->add_option("input", a->input, "Point cloud (.ply, .off, .xyz, .pcd; a mesh's vertices)")
      ->required();
  cmd->add_option("--out", a->out, "Output mesh (.ply, .off)")->required();
  addNeighbourhoodOptions(*cmd, a->nb);
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  CLI::Option* set =
      cmd->add_option("--triangles", a->triangles,
                      "Which fan triangles: select = no two overlapping at a shared corner, the "
                      "gaps closed (near a triangulation, about 2.2 n), cover = those that better "
                      "ones do not cover (the same union, about 2.7 n, slower), all = every "
                      "distinct fan triangle, the paper's fans (about 5 n)")
          ->check(CLI::IsMember({"select", "cover", "all"}))
          ->capture_default_str();
  CLI::Option* cover =
      cmd->add_flag("--cover", a->cover, "The same as --triangles cover")->excludes(set);
  cmd->add_flag("--all-fans", a->allFans, "The same as --triangles all: the paper's fans")
      ->excludes(cover)
      ->excludes(set);
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runFans(*a, cli); }); });
}

}  // namespace pf::cli
