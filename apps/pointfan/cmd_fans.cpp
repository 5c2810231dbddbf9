// pointfan fans: neighbourhoods with the angle criterion, oriented normals and deduplicated
// triangle fans (Linsen 2001, Section 3); `pointfan normals`: the same up to the normals.

#include "apps/pointfan/cli.h"
#include "pointcloud/fans.h"

#include <sys/resource.h>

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

struct FansArgs {
  NeighbourhoodArgs nb;
  std::string input;
  std::string out;
  bool ascii = false;
};

int runFans(const FansArgs& a, Cli& cli) {
  requireInputAndOutput(a.input, a.out);
  pointcloud::FanOptions options;
  options.normals.neighbourhood = neighbourhoodOptions(a.nb, cli);
  cli.declareOutput(a.out);
  pointcloud::PointCloud cloud = cli.timed("read", [&] { return cli.read(a.input); }).mesh.vertices;
  const std::size_t points = cloud.size();
  pointcloud::FanResult r = pointcloud::computeFans(std::move(cloud), options);
  cli.time("neighbourhoods", r.secondsNeighbourhoods);
  cli.time("normals", r.secondsNormals);
  cli.time("orientation", r.secondsOrientation);
  cli.time("fans", r.secondsFans);
  pointcloud::WriteOptions w;
  w.ascii = a.ascii;
  w.progress = cli.progress();
  w.comments = {"pointfan fans k=" + std::to_string(a.nb.k) +
                " max-angle-deg=" + std::to_string(a.nb.maxAngleDeg)};
  cli.timed("write", [&] { pointcloud::writeFile(a.out, r.mesh, w); });
  cli.json["points"] = points;
  cli.json["triangles"] = r.mesh.faces.size();
  cli.json["triangles_before_dedup"] = r.trianglesBeforeDedup;
  cli.json["boundary_points"] = r.boundaryPoints;
  cli.json["components"] = r.components;
  cli.json["peak_rss_bytes"] = peakRssBytes();
  cli.out() << a.out << ": " << points << " points, " << r.mesh.faces.size() << " triangles ("
            << r.trianglesBeforeDedup << " before removing duplicates), " << r.boundaryPoints
            << " boundary points, " << r.components << " components\n";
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
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runFans(*a, cli); }); });
}

}  // namespace pf::cli
