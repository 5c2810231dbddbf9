// pointfan normals: neighbourhoods with the angle criterion and normals oriented by a minimal
// spanning tree, towards the scanner, or not at all (Linsen 2001, Section 3).

#include "apps/pointfan/cli.h"
#include "apps/pointfan/neighbourhood_options.h"

#include "pointcloud/normals.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>

namespace pf::cli {

namespace {

struct NormalsArgs {
  NeighbourhoodArgs nb;
  std::string input;
  std::string out;
  std::string orient = "mst";
  std::vector<double> scanner;
  bool ascii = false;
};

int runNormals(const NormalsArgs& a, Cli& cli) {
  pointcloud::NormalOptions options;
  options.neighbourhood = neighbourhoodOptions(a.nb, cli);  // first, as in smooth
  requireInputAndOutput(a.input, a.out);
  options.orientation = a.orient == "mst"       ? pointcloud::Orientation::MinimalSpanningTree
                        : a.orient == "scanner" ? pointcloud::Orientation::TowardsScanner
                                                : pointcloud::Orientation::None;
  cli.declareOutput(a.out);
  pointcloud::PointCloud cloud = cli.timed("read", [&] { return cli.read(a.input); }).mesh.vertices;
  if (!a.scanner.empty()) {
    cloud.scanners = {Eigen::Vector3d(a.scanner[0], a.scanner[1], a.scanner[2])};
    cloud.scanIds.clear();
  }
  if (options.orientation == pointcloud::Orientation::TowardsScanner && cloud.scanners.empty())
    throw InputError(a.input +
                     ": no scanner position in the file; give --scanner X Y Z or use "
                     "--orient mst");
  pointcloud::NormalResult r = pointcloud::computeOrientedNormals(cloud, options);
  cli.time("neighbourhoods", r.secondsNeighbourhoods);
  cli.time("normals", r.secondsNormals);
  cli.time("orientation", r.secondsOrientation);
  const auto& boundary = r.neighbourhoods.boundary;
  const std::size_t boundaryPoints = std::size_t(std::count(boundary.begin(), boundary.end(), 1));
  r.neighbourhoods = {};  // not written: free it before the output is built
  const std::size_t points = cloud.size();
  cloud.normals = std::move(r.normals);
  pointcloud::WriteOptions w;
  w.ascii = a.ascii;
  w.progress = cli.progress();
  w.comments = {"pointfan normals k=" + std::to_string(a.nb.k) + " orient=" + a.orient};
  cli.timed("write", [&] {
    pointcloud::writeFile(a.out, pointcloud::TriangleMesh{std::move(cloud), {}}, w);
  });
  cli.json["points"] = points;
  cli.json["boundary_points"] = boundaryPoints;
  if (options.orientation == pointcloud::Orientation::MinimalSpanningTree)
    cli.json["components"] = r.components;
  cli.json["peak_rss_bytes"] = peakResidentBytes();
  cli.out() << a.out << ": " << points << " points with normals (" << a.orient << ")\n";
  return kOk;
}

}  // namespace

void add_normals_command(CLI::App& app, Cli& cli) {
  auto a = std::make_shared<NormalsArgs>();
  CLI::App* cmd = app.add_subcommand(
      "normals",
      "Normals of the least-squares planes of the angle-criterion neighbourhoods, oriented by "
      "a minimal spanning tree (Hoppe et al. 1992), towards the scanner, or not at all");
  cmd->add_option("input", a->input, "Point cloud (.ply, .off, .xyz, .pcd; a mesh's vertices)")
      ->required();
  cmd->add_option("--out", a->out, "Output point cloud with normals (.ply, .xyz)")->required();
  addNeighbourhoodOptions(*cmd, a->nb);
  cmd->add_option("--orient", a->orient, "mst | scanner | none")
      ->capture_default_str()
      ->check(CLI::IsMember({"mst", "scanner", "none"}));
  cmd->add_option("--scanner", a->scanner, "Scanner position X Y Z for --orient scanner")
      ->expected(3);
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runNormals(*a, cli); }); });
}

}  // namespace pf::cli
