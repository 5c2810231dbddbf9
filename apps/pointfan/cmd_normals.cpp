// pointfan normals: neighbourhoods with the angle criterion and normals oriented by a minimal
// spanning tree, towards the scanner, or not at all (Linsen 2001, Section 3).

#include "apps/pointfan/cli.h"

#include "pointcloud/normals.h"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>

namespace pf::cli {

namespace {

// Options shared with cmd_normals.cpp (kept in each file: the command files are the only
// sources this command may add).
struct NeighbourhoodArgs {
  int k = 8;
  int candidates = 0;
  double maxAngleDeg = 90.0;
};

void addNeighbourhoodOptions(CLI::App& cmd, NeighbourhoodArgs& a) {
  cmd.add_option("--k", a.k, "Neighbours per point")->capture_default_str();
  cmd.add_option("--candidates", a.candidates, "Nearest points searched per point (> k; 0 = 3k)")
      ->capture_default_str();
  cmd.add_option("--max-angle-deg", a.maxAngleDeg,
                 "Angle criterion: largest angle between successive neighbours, degrees")
      ->capture_default_str();
}

pointcloud::NeighbourhoodOptions neighbourhoodOptions(const NeighbourhoodArgs& a, const Cli& cli) {
  if (a.k < 3 || a.k > 255) throw InputError("--k " + std::to_string(a.k) + ": must be 3 to 255");
  if (a.candidates != 0 && (a.candidates <= a.k || a.candidates > 1024))
    throw InputError("--candidates " + std::to_string(a.candidates) +
                     ": must exceed --k and be at most 1024 (or 0 for 3k)");
  if (!(a.maxAngleDeg > 0 && a.maxAngleDeg < 180))
    throw InputError("--max-angle-deg " + std::to_string(a.maxAngleDeg) +
                     ": must lie strictly between 0 and 180");
  pointcloud::NeighbourhoodOptions o;
  o.k = a.k;
  o.candidates = a.candidates;
  o.maxAngle = a.maxAngleDeg * M_PI / 180.0;
  o.threads = cli.threads;
  o.progress = cli.progress();
  return o;
}

// Peak resident memory of this process so far, bytes (Linux reports kilobytes).
std::size_t peakRssBytes() {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  return std::size_t(usage.ru_maxrss) * 1024;
}

struct NormalsArgs {
  NeighbourhoodArgs nb;
  std::string input;
  std::string out;
  std::string orient = "mst";
  std::vector<double> scanner;
  bool ascii = false;
};

int runNormals(const NormalsArgs& a, Cli& cli) {
  requireInputAndOutput(a.input, a.out);
  pointcloud::NormalOptions options;
  options.neighbourhood = neighbourhoodOptions(a.nb, cli);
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
  cli.json["peak_rss_bytes"] = peakRssBytes();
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
