// pointfan csg: Section 6.3 of Linsen (2001) — union, intersection and difference of two closed
// point clouds.

#include "apps/pointfan/cli.h"

#include "pointcloud/csg.h"

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

namespace pf::cli {

namespace {

struct CsgArgs {
  std::string a, b;
  std::string op;
  std::string out;
  std::string classifier = pointcloud::csgClassifierName(pointcloud::CsgOptions{}.classifier);
  int k = 8;
  bool allowOpen = false;
  bool ascii = false;
};

int runCsg(const CsgArgs& args, Cli& cli) {
  const pointcloud::CsgOperation op = pointcloud::parseCsgOperation(args.op);
  const pointcloud::CsgClassifier classifier = pointcloud::parseCsgClassifier(args.classifier);
  if (args.k < 3 || args.k > 255)
    throw InputError("--k " + std::to_string(args.k) + ": must be 3 to 255");
  requireInputFile(args.a);
  requireInputFile(args.b);
  std::error_code ec;
  const std::filesystem::path out(args.out);
  const std::filesystem::path dir = out.parent_path().empty() ? "." : out.parent_path();
  if (!std::filesystem::is_directory(dir, ec))
    throw InputError(args.out + ": folder " + dir.string() + " does not exist");
  if (std::filesystem::equivalent(args.a, out, ec) || std::filesystem::equivalent(args.b, out, ec))
    throw InputError(args.out + ": is an input file; choose another output");
  cli.declareOutput(args.out);
  const pointcloud::PointCloud a =
      cli.timed("read", [&] { return cli.read(args.a); }).mesh.vertices;
  const pointcloud::PointCloud b = cli.read(args.b).mesh.vertices;
  pointcloud::CsgOptions o;
  o.k = args.k;
  o.allowOpen = args.allowOpen;
  o.classifier = classifier;
  o.threads = cli.threads;
  o.seed = cli.seed;
  o.nameA = args.a;
  o.nameB = args.b;
  o.progress = cli.progress();
  const pointcloud::CsgResult r = pointcloud::csg(a, b, op, o);
  if (!r.warning.empty()) {
    std::cerr << "pointfan: warning: " << r.warning << "\n";
    cli.json["warning"] = r.warning;
  }
  cli.time("neighbourhoods", r.secondsNeighbourhoods);
  cli.time("fans", r.secondsFans);
  cli.time("classification", r.secondsClassification);
  pointcloud::WriteOptions w;
  w.ascii = args.ascii;
  w.progress = cli.progress();
  w.comments = {"pointfan csg op=" + args.op};
  cli.timed("write", [&] {
    pointcloud::writeFile(args.out, pointcloud::TriangleMesh{r.cloud, {}}, w);
  });
  cli.json["points_a"] = a.size();
  cli.json["points_b"] = b.size();
  cli.json["points_out"] = r.cloud.size();
  cli.json["kept_a"] = r.keptA;
  cli.json["kept_b"] = r.keptB;
  cli.json["boundary_a"] = r.boundaryA;
  cli.json["boundary_b"] = r.boundaryB;
  cli.json["crossings_a"] = r.crossingsA;
  cli.json["crossings_b"] = r.crossingsB;
  cli.json["op"] = args.op;
  cli.json["classifier"] = args.classifier;
  cli.out() << args.out << ": " << r.cloud.size() << " points (" << r.keptA << " of " << a.size()
            << " from " << args.a << ", " << r.keptB << " of " << b.size() << " from " << args.b
            << ")\n";
  return kOk;
}

}  // namespace

void add_csg_command(CLI::App& app, Cli& cli) {
  auto a = std::make_shared<CsgArgs>();
  CLI::App* cmd = app.add_subcommand(
      "csg",
      "Union, intersection or difference of two closed point clouds (Linsen 2001, Section 6.3): "
      "the minimal spanning tree of each cloud walked across the fans of the other");
  cmd->add_option("a", a->a, "First closed cloud (.ply, .off, .xyz, .pcd)")->required();
  cmd->add_option("b", a->b, "Second closed cloud")->required();
  cmd->add_option("--op", a->op, "union | intersection | difference (A minus B)")->required();
  cmd->add_option("--out", a->out, "Result cloud (.ply, .off, .xyz)")->required();
  cmd->add_option("--classifier", a->classifier,
                  "tree: Section 6.3's walk along the Section 3 tree, flipped at each crossing "
                  "of the other cloud's fans | rays: ray-parity votes away from the other "
                  "surface, edge tests only near it")
      ->capture_default_str();
  cmd->add_option("--k", a->k, "Neighbours per point of the fans and trees")->capture_default_str();
  cmd->add_flag("--allow-open", a->allowOpen,
                "Proceed (with a warning) when a cloud is not closed instead of refusing it");
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runCsg(*a, cli); }); });
}

}  // namespace pf::cli
