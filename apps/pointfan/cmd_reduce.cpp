// pointfan reduce: Sections 5.1-5.2 of Linsen (2001) — delete the points of least information
// content, optionally keeping the detail vectors as a multiresolution hierarchy (.pfh).

#include "apps/pointfan/cli.h"

#include "pointcloud/fan_distance.h"
#include "pointcloud/hierarchy.h"
#include "pointcloud/reduction.h"

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

namespace pf::cli {

namespace {

struct ReduceArgs {
  std::string input;
  std::string out;
  double keep = 0;
  std::size_t points = 0;
  std::string weights = "d=1,p=1,c=1,u=1,colour=1";
  std::string hierarchy;
  int k = 8;
  std::string rings = pointcloud::ringsName(pointcloud::ReductionOptions{}.rings);
  bool measure = false;
  bool ascii = false;
};

int runReduce(const ReduceArgs& a, Cli& cli) {
  if ((a.keep > 0) == (a.points > 0))
    throw InputError("reduce: give exactly one of --keep FRACTION and --points N");
  if (a.keep != 0 && !(a.keep > 0 && a.keep <= 1))
    throw InputError("--keep " + std::to_string(a.keep) + ": must be in (0, 1]");
  pointcloud::ReductionOptions o;
  o.weights = pointcloud::parseInformationWeights(a.weights);
  o.k = a.k;
  o.rings = pointcloud::parseReductionRings(a.rings);
  o.keepFraction = a.keep > 0 ? a.keep : 1.0;
  o.targetPoints = a.points;
  o.recordDetails = !a.hierarchy.empty();
  o.threads = cli.threads;
  o.progress = cli.progress();
  pointcloud::validate(o);  // the core's limits and words (k = 300: must be 1 to 255), as in Python
  requireInputFile(a.input);
  checkOutputPath(a.input, a.out);
  if (!a.hierarchy.empty()) checkOutputPath(a.input, a.hierarchy);
  cli.declareOutput(a.out);
  if (!a.hierarchy.empty()) cli.declareOutput(a.hierarchy);
  const pointcloud::PointCloud cloud =
      cli.timed("read", [&] { return cli.read(a.input); }).mesh.vertices;
  if (a.points > cloud.size())
    throw InputError("--points " + std::to_string(a.points) + ": " + a.input + " holds only " +
                     std::to_string(cloud.size()) + " points");
  const pointcloud::ReductionResult r = pointcloud::reducePointCloud(cloud, o);
  cli.time("neighbourhoods", r.secondsNeighbourhoods);
  cli.time("reduction", r.secondsReduction);
  pointcloud::WriteOptions w;
  w.ascii = a.ascii;
  w.progress = cli.progress();
  // The rings named only when they are the angle rings: with the k nearest the file is the one
  // pointfan wrote before it had the choice, byte for byte.
  w.comments = {"pointfan reduce weights=" + a.weights + " k=" + std::to_string(a.k) +
                (o.rings == pointcloud::ReductionRings::Angle ? " rings=angle" : "")};
  cli.timed("write", [&] {
    pointcloud::writeFile(a.out, pointcloud::TriangleMesh{r.cloud, {}}, w);
    if (!a.hierarchy.empty()) pointcloud::writeHierarchy(a.hierarchy, r.hierarchy);
  });
  cli.json["points_in"] = cloud.size();
  cli.json["points_out"] = r.cloud.size();
  cli.json["k"] = a.k;
  cli.json["rings"] = pointcloud::ringsName(o.rings);
  cli.json["weights"] = {{"d", o.weights.d},
                         {"p", o.weights.p},
                         {"c", o.weights.c},
                         {"u", o.weights.u},
                         {"colour", o.weights.colour}};
  cli.json["ring_updates"] = r.ringUpdates;
  cli.json["information_updates"] = r.informationUpdates;
  if (!a.hierarchy.empty()) cli.json["records"] = r.hierarchy.records();
  if (a.measure) {
    const auto d = cli.timed("measure", [&] {
      // The fans as `pointfan fans` makes them (k = 8), whatever k the reduction used.
      return pointcloud::distanceToFans(cloud.positions, r.cloud, 8, 8, cli.threads);
    });
    cli.json["fan_distance_mean"] = d.mean;
    cli.json["fan_distance_p95"] = d.p95;
    cli.json["fan_distance_max"] = d.max;
  }
  cli.out() << a.out << ": " << r.cloud.size() << " of " << cloud.size() << " points kept";
  if (!a.hierarchy.empty())
    cli.out() << "; " << a.hierarchy << ": " << r.hierarchy.records() << " detail records";
  cli.out() << "\n";
  return kOk;
}

}  // namespace

void add_reduce_command(CLI::App& app, Cli& cli) {
  auto a = std::make_shared<ReduceArgs>();
  CLI::App* cmd = app.add_subcommand(
      "reduce",
      "Reduce a point cloud by deleting the points of least information content M = a_d M_d + "
      "a_p M_p + a_c M_c + a_u M_u + a_colour M_colour (Linsen 2001, Section 5.1); with "
      "--hierarchy, keep the detail vectors of the deleted points as a .pfh file (5.2)");
  cmd->add_option("input", a->input, "Point cloud (.ply, .off, .xyz, .pcd; a mesh's vertices)")
      ->required();
  cmd->add_option("--out", a->out, "Reduced cloud (.ply, .off, .xyz)")->required();
  auto* keep = cmd->add_option("--keep", a->keep, "Fraction of the points to keep, in (0, 1]");
  auto* points = cmd->add_option("--points", a->points, "Number of points to keep");
  keep->excludes(points);
  cmd->add_option("--weights", a->weights,
                  "Weights of the terms, e.g. d=1 (distances only) or d=1,p=1,c=1,u=1,colour=1; "
                  "terms not named are 0; colour counts only where the cloud has colours")
      ->capture_default_str();
  cmd->add_option("--hierarchy", a->hierarchy,
                  "Also write the multiresolution hierarchy (coarse level + detail vectors), .pfh");
  cmd->add_option("--k", a->k,
                  "Neighbours per point; 4 reduces faster (fewer neighbours to rank and update "
                  "per removal) and leaves a more even cloud, 8 gives hierarchies whose details "
                  "filter and edit with less sag")
      ->capture_default_str();
  cmd->add_option("--rings", a->rings,
                  "Neighbourhoods of M and the detail vectors: angle (Section 3's angle "
                  "criterion over the 3k nearest, as `pointfan fans` chooses them; also around a "
                  "point whose k nearest lie on one side) or nearest (the k nearest)")
      ->capture_default_str();
  cmd->add_flag("--measure", a->measure,
                "Also report the distance from the input points to the fans (k = 8) of the "
                "result (fan_distance_mean, fan_distance_p95, fan_distance_max)");
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runReduce(*a, cli); }); });
}

}  // namespace pf::cli
