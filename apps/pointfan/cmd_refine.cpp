// pointfan refine: Sections 5.2-5.3 of Linsen (2001) — reinsert the points of a .pfh hierarchy
// up to a level, or refine a cloud without detail information by a factor.

#include "apps/pointfan/cli.h"

#include "pointcloud/hierarchy.h"
#include "pointcloud/refinement.h"

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

namespace pf::cli {

namespace {

struct RefineArgs {
  std::string input;
  std::string out;
  double level = -1;   // unset
  double factor = -1;  // unset
  std::string weights = "d=1,p=1,c=1,u=1,colour=1";
  int k = 8;
  std::string rings = pointcloud::ringsName(pointcloud::RefinementOptions{}.rings);
  bool ascii = false;
};

pointcloud::WriteOptions writeOptions(const RefineArgs& a, const Cli& cli, std::string comment) {
  pointcloud::WriteOptions w;
  w.ascii = a.ascii;
  w.progress = cli.progress();
  w.comments = {std::move(comment)};
  return w;
}

int reinsertLevel(const RefineArgs& a, Cli& cli) {
  if (a.factor >= 0)
    throw InputError("refine: --factor refines a point cloud without details; " + a.input +
                     " is a hierarchy: use --level FRACTION");
  const double level = a.level < 0 ? 1.0 : a.level;
  if (!(level >= 0 && level <= 1))
    throw InputError("--level " + std::to_string(level) + ": must be in [0, 1]");
  const auto read = cli.timed("read", [&] { return pointcloud::readHierarchy(a.input); });
  const pointcloud::MultiresolutionHierarchy& h = read.hierarchy;
  if (read.recordsMissing > 0) {
    std::cerr << "pointfan: warning: " << a.input << ": " << read.warning << "; "
              << read.recordsMissing << " records missing, finest levels unavailable\n";
    cli.json["records_missing"] = read.recordsMissing;
  }
  const std::size_t target = pointcloud::levelPoints(h, level);
  const pointcloud::LevelCloud out =
      cli.timed("reinsertion", [&] { return pointcloud::reinsert(h, target); });
  cli.timed("write", [&] {
    pointcloud::writeFile(a.out, pointcloud::TriangleMesh{out.cloud, {}},
                          writeOptions(a, cli, "pointfan refine level=" + std::to_string(level)));
  });
  cli.json["points_in"] = h.coarse.size();
  cli.json["points_out"] = out.cloud.size();
  cli.json["points_total"] = h.totalPoints;
  cli.json["level"] = level;
  cli.out() << a.out << ": " << out.cloud.size() << " points (" << h.coarse.size() << " coarse + "
            << out.cloud.size() - h.coarse.size() << " reinserted of " << h.totalPoints << ")\n";
  return kOk;
}

int refineByFactor(const RefineArgs& a, Cli& cli) {
  if (a.level >= 0)
    throw InputError("refine: --level reinserts the points of a .pfh hierarchy; " + a.input +
                     " is a point cloud: use --factor F");
  if (a.factor < 0)
    throw InputError("refine: " + a.input + " is a point cloud: give --factor F (1 to 10)");
  if (!(a.factor >= 1 && a.factor <= 10))
    throw InputError("--factor " + std::to_string(a.factor) + ": must be in [1, 10]");
  if (a.k < 2 || a.k > 255) throw InputError("--k " + std::to_string(a.k) + ": must be 2 to 255");
  pointcloud::RefinementOptions o;
  o.factor = a.factor;
  o.k = a.k;
  o.rings = pointcloud::parseReductionRings(a.rings);  // "rings = knn: must be angle or nearest"
  o.weights = pointcloud::parseInformationWeights(a.weights);
  o.progress = cli.progress();
  const pointcloud::PointCloud cloud =
      cli.timed("read", [&] { return cli.read(a.input); }).mesh.vertices;
  if (cloud.size() < 3)
    throw InputError(a.input + ": " + std::to_string(cloud.size()) +
                     " points; refinement needs at least 3");
  const auto r = cli.timed("refinement", [&] { return pointcloud::refinePointCloud(cloud, o); });
  cli.timed("write", [&] {
    pointcloud::writeFile(a.out, pointcloud::TriangleMesh{r.cloud, {}},
                          writeOptions(a, cli,
                                       "pointfan refine factor=" + std::to_string(a.factor) +
                                           " rings=" + pointcloud::ringsName(o.rings)));
  });
  cli.json["points_in"] = cloud.size();
  cli.json["points_out"] = r.cloud.size();
  cli.json["inserted"] = r.inserted;
  cli.json["retired"] = r.retired;
  cli.json["factor"] = a.factor;
  cli.json["rings"] = pointcloud::ringsName(o.rings);
  cli.json["ring_updates"] = r.ringUpdates;
  cli.json["information_updates"] = r.informationUpdates;
  cli.out() << a.out << ": " << r.cloud.size() << " points (" << cloud.size() << " + " << r.inserted
            << " inserted)\n";
  return kOk;
}

int runRefine(const RefineArgs& a, Cli& cli) {
  requireInputFile(a.input);
  checkOutputPath(a.input, a.out);
  cli.declareOutput(a.out);
  const bool hierarchy = std::filesystem::path(a.input).extension() == ".pfh";
  return hierarchy ? reinsertLevel(a, cli) : refineByFactor(a, cli);
}

}  // namespace

void add_refine_command(CLI::App& app, Cli& cli) {
  auto a = std::make_shared<RefineArgs>();
  CLI::App* cmd = app.add_subcommand(
      "refine",
      "Reinsert the deleted points of a .pfh hierarchy up to --level (Linsen 2001, Section 5.2), "
      "or refine a point cloud without details by --factor, inserting points where the "
      "information content is highest (Section 5.3)");
  cmd->add_option("input", a->input, "A hierarchy (.pfh) or a point cloud (.ply, .off, .xyz, .pcd)")
      ->required();
  cmd->add_option("--out", a->out, "Output cloud (.ply, .off, .xyz)")->required();
  cmd->add_option("--level", a->level,
                  "With a .pfh: fraction of the original points to rebuild, in [0, 1] (default 1)");
  cmd->add_option("--factor", a->factor,
                  "With a point cloud: points of the result over points of the input, 1 to 10");
  cmd->add_option("--weights", a->weights, "With --factor: weights of the information content")
      ->capture_default_str();
  cmd->add_option("--k", a->k, "With --factor: neighbours per point")->capture_default_str();
  cmd->add_option("--rings", a->rings,
                  "With --factor: neighbourhoods of M and of the inserted points: angle (Section "
                  "3's angle criterion over the 3k nearest, as `pointfan fans` chooses them; also "
                  "around a point whose k nearest lie on one side) or nearest (the k nearest)")
      ->capture_default_str();
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runRefine(*a, cli); }); });
}

}  // namespace pf::cli
