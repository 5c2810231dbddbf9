// pointfan smooth: Section 4 of Linsen (2001) — the paper's geometric operator with Taubin's
// lambda|mu steps, the uniform Laplacian with lambda|mu (Taubin), or lambda only (Laplace), and
// the geometric operator (uniform Laplacian along the normal, the paper's across it).

#include "apps/pointfan/cli.h"
#include "apps/pointfan/neighbourhood_options.h"

#include "pointcloud/smoothing.h"

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

namespace pf::cli {

namespace {

struct SmoothArgs {
  std::string input;
  std::string out;
  std::string op = "linsen";
  int iterations = pointcloud::SmoothingOptions{}.iterations;
  double lambda = pointcloud::kTaubinLambda;
  double mu = pointcloud::kTaubinMu;
  NeighbourhoodArgs nb;
  int rebuildEvery = pointcloud::SmoothingOptions{}.rebuildEvery;
  std::string boundary = "smooth";
  bool updateWeights = false;
  bool noNormalise = false;
  bool ascii = false;
};

pointcloud::SmoothingOptions smoothingOptions(const SmoothArgs& a, const Cli& cli) {
  pointcloud::SmoothingOptions o;
  o.neighbourhood = neighbourhoodOptions(a.nb, cli);
  o.op = a.op == "linsen"      ? pointcloud::SmoothingOperator::Linsen
         : a.op == "taubin"    ? pointcloud::SmoothingOperator::Taubin
         : a.op == "geometric" ? pointcloud::SmoothingOperator::Geometric
                               : pointcloud::SmoothingOperator::Laplace;
  o.iterations = a.iterations;
  o.lambda = a.lambda;
  o.mu = a.mu;
  o.rebuildEvery = a.rebuildEvery;
  o.boundary = a.boundary == "fixed" ? pointcloud::BoundaryPolicy::Fixed
                                     : pointcloud::BoundaryPolicy::Smooth;
  o.updateWeights = a.updateWeights;
  o.normaliseSteps = !a.noNormalise;
  o.threads = cli.threads;
  o.progress = cli.progress();
  pointcloud::validate(o);  // before the input is read; the core's words, as in Python
  return o;
}

int runSmooth(const SmoothArgs& a, Cli& cli) {
  const pointcloud::SmoothingOptions options = smoothingOptions(a, cli);
  requireInputAndOutput(a.input, a.out);
  cli.declareOutput(a.out);
  pointcloud::TriangleMesh mesh = cli.timed("read", [&] { return cli.read(a.input); }).mesh;
  if (mesh.vertices.empty()) throw InputError(a.input + ": holds no points");
  const std::size_t needed = std::size_t(a.nb.k) + 1;
  if (mesh.vertices.size() < needed)
    throw InputError(a.input + ": " + std::to_string(mesh.vertices.size()) +
                     " points, smoothing with --k " + std::to_string(a.nb.k) + " needs at least " +
                     std::to_string(needed));
  pointcloud::SmoothingResult r = pointcloud::smoothPointCloud(mesh.vertices, options);
  cli.time("neighbourhoods", r.secondsNeighbourhoods);
  cli.time("smoothing", r.secondsSmoothing);
  const std::size_t points = r.cloud.size();
  // A mesh given as input keeps its faces: only the vertex positions moved.
  mesh.vertices = std::move(r.cloud);
  pointcloud::WriteOptions w;
  w.ascii = a.ascii;
  w.progress = cli.progress();
  w.comments = {"pointfan smooth operator=" + a.op + " iterations=" + std::to_string(a.iterations) +
                " k=" + std::to_string(a.nb.k)};
  cli.timed("write", [&] { pointcloud::writeFile(a.out, mesh, w); });
  cli.json["points"] = points;
  cli.json["iterations"] = r.iterations;
  cli.json["mean_displacement"] = r.meanDisplacement;
  cli.json["max_displacement"] = r.maxDisplacement;
  cli.json["operator"] = a.op;
  cli.json["k"] = a.nb.k;
  cli.json["lambda"] = a.lambda;
  if (options.op != pointcloud::SmoothingOperator::Laplace) cli.json["mu"] = a.mu;
  if (options.op == pointcloud::SmoothingOperator::Linsen ||
      options.op == pointcloud::SmoothingOperator::Geometric)
    cli.json["fallbacks"] = r.fallbacks;
  cli.json["neighbourhood_builds"] = r.neighbourhoodBuilds;
  cli.out() << a.out << ": " << points << " points smoothed (" << a.op << ", " << r.iterations
            << " iterations), mean displacement " << r.meanDisplacement << "\n";
  return kOk;
}

}  // namespace

void add_smooth_command(CLI::App& app, Cli& cli) {
  auto a = std::make_shared<SmoothArgs>();
  CLI::App* cmd = app.add_subcommand(
      "smooth",
      "Smooth a point cloud over its neighbourhoods (Linsen 2001, Section 4): linsen = the "
      "paper's geometric operator with Taubin's lambda|mu steps, taubin = uniform Laplacian "
      "with lambda|mu, laplace = uniform Laplacian, lambda only, geometric = the uniform "
      "Laplacian along the ring's normal and the paper's operator across it, lambda|mu "
      "(removes noise like taubin, keeps irregular planes fixed like linsen)");
  cmd->add_option("input", a->input, "Point cloud (.ply, .off, .xyz, .pcd; a mesh's vertices)")
      ->required();
  cmd->add_option("--out", a->out, "Output (.ply, .off, .xyz); a mesh keeps its faces")->required();
  cmd->add_option("--operator", a->op, "linsen | taubin | laplace | geometric")
      ->capture_default_str()
      ->check(CLI::IsMember({"linsen", "taubin", "laplace", "geometric"}));
  cmd->add_option("--iterations", a->iterations,
                  "Iterations (one lambda step and one mu step each; laplace: lambda only)")
      ->capture_default_str();
  cmd->add_option("--lambda", a->lambda, "Factor of the smoothing step (> 0)")
      ->capture_default_str();
  cmd->add_option("--mu", a->mu, "Factor of the un-shrinking step (< -lambda)")
      ->capture_default_str();
  addNeighbourhoodOptions(*cmd, a->nb);
  cmd->add_option("--rebuild-every", a->rebuildEvery,
                  "Recompute the neighbourhoods every N iterations (0 = once at the start)")
      ->capture_default_str();
  cmd->add_option("--boundary", a->boundary,
                  "smooth | fixed: whether points whose ring does not close move")
      ->capture_default_str()
      ->check(CLI::IsMember({"smooth", "fixed"}));
  cmd->add_flag("--update-weights", a->updateWeights,
                "linsen, geometric: recompute the weights before every step (default: once per "
                "neighbourhood build)");
  cmd->add_flag("--no-normalise", a->noNormalise,
                "linsen, geometric: do not scale steps by 2 / (1 + sum |gamma|) (may diverge)");
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runSmooth(*a, cli); }); });
}

}  // namespace pf::cli
