// pointfan smooth: Section 4 of Linsen (2001) — the paper's geometric operator with Taubin's
// lambda|mu steps, the uniform Laplacian with lambda|mu (Taubin), or lambda only (Laplace).

#include "apps/pointfan/cli.h"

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
  int iterations = 10;
  double lambda = 0.6307;
  double mu = -0.6732;
  int k = 8;
  int candidates = 0;
  double maxAngleDeg = 90.0;
  int rebuildEvery = 0;
  std::string boundary = "smooth";
  bool updateWeights = false;
  bool noNormalise = false;
  bool ascii = false;
};

pointcloud::SmoothingOptions smoothingOptions(const SmoothArgs& a, const Cli& cli) {
  if (a.k < 3 || a.k > 255) throw InputError("--k " + std::to_string(a.k) + ": must be 3 to 255");
  if (a.candidates != 0 && (a.candidates <= a.k || a.candidates > 1024))
    throw InputError("--candidates " + std::to_string(a.candidates) +
                     ": must exceed --k and be at most 1024 (or 0 for 3k)");
  if (!(a.maxAngleDeg > 0 && a.maxAngleDeg < 180))
    throw InputError("--max-angle-deg " + std::to_string(a.maxAngleDeg) +
                     ": must lie strictly between 0 and 180");
  if (a.iterations < 0)
    throw InputError("--iterations " + std::to_string(a.iterations) + ": must be >= 0");
  if (!std::isfinite(a.lambda) || !(a.lambda > 0))
    throw InputError("--lambda " + std::to_string(a.lambda) + ": must be a number > 0");
  if (!std::isfinite(a.mu)) throw InputError("--mu " + std::to_string(a.mu) + ": must be finite");
  if (a.rebuildEvery < 0)
    throw InputError("--rebuild-every " + std::to_string(a.rebuildEvery) + ": must be >= 0");
  pointcloud::SmoothingOptions o;
  o.op = a.op == "linsen"   ? pointcloud::SmoothingOperator::Linsen
         : a.op == "taubin" ? pointcloud::SmoothingOperator::Taubin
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
  o.neighbourhood.k = a.k;
  o.neighbourhood.candidates = a.candidates;
  o.neighbourhood.maxAngle = a.maxAngleDeg * M_PI / 180.0;
  return o;
}

int runSmooth(const SmoothArgs& a, Cli& cli) {
  const pointcloud::SmoothingOptions options = smoothingOptions(a, cli);
  requireInputAndOutput(a.input, a.out);
  cli.declareOutput(a.out);
  pointcloud::TriangleMesh mesh = cli.timed("read", [&] { return cli.read(a.input); }).mesh;
  if (mesh.vertices.empty()) throw InputError(a.input + ": holds no points");
  const std::size_t needed = std::size_t(a.k) + 1;
  if (mesh.vertices.size() < needed)
    throw InputError(a.input + ": " + std::to_string(mesh.vertices.size()) +
                     " points, smoothing with --k " + std::to_string(a.k) + " needs at least " +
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
                " k=" + std::to_string(a.k)};
  cli.timed("write", [&] { pointcloud::writeFile(a.out, mesh, w); });
  cli.json["points"] = points;
  cli.json["iterations"] = r.iterations;
  cli.json["mean_displacement"] = r.meanDisplacement;
  cli.json["max_displacement"] = r.maxDisplacement;
  cli.json["operator"] = a.op;
  cli.json["k"] = a.k;
  cli.json["lambda"] = a.lambda;
  if (options.op != pointcloud::SmoothingOperator::Laplace) cli.json["mu"] = a.mu;
  if (options.op == pointcloud::SmoothingOperator::Linsen) cli.json["fallbacks"] = r.fallbacks;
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
      "with lambda|mu, laplace = uniform Laplacian, lambda only");
  cmd->add_option("input", a->input, "Point cloud (.ply, .off, .xyz, .pcd; a mesh's vertices)")
      ->required();
  cmd->add_option("--out", a->out, "Output (.ply, .off, .xyz); a mesh keeps its faces")->required();
  cmd->add_option("--operator", a->op, "linsen | taubin | laplace")
      ->capture_default_str()
      ->check(CLI::IsMember({"linsen", "taubin", "laplace"}));
  cmd->add_option("--iterations", a->iterations,
                  "Iterations (one lambda step and one mu step each; laplace: lambda only)")
      ->capture_default_str();
  cmd->add_option("--lambda", a->lambda, "Factor of the smoothing step (> 0)")
      ->capture_default_str();
  cmd->add_option("--mu", a->mu, "Factor of the un-shrinking step (< -lambda)")
      ->capture_default_str();
  cmd->add_option("--k", a->k, "Neighbours per point")->capture_default_str();
  cmd->add_option("--candidates", a->candidates, "Nearest points searched per point (> k; 0 = 3k)")
      ->capture_default_str();
  cmd->add_option("--max-angle-deg", a->maxAngleDeg,
                  "Angle criterion: largest angle between successive neighbours, degrees")
      ->capture_default_str();
  cmd->add_option("--rebuild-every", a->rebuildEvery,
                  "Recompute the neighbourhoods every N iterations (0 = once at the start)")
      ->capture_default_str();
  cmd->add_option("--boundary", a->boundary,
                  "smooth | fixed: whether points whose ring does not close move")
      ->capture_default_str()
      ->check(CLI::IsMember({"smooth", "fixed"}));
  cmd->add_flag("--update-weights", a->updateWeights,
                "linsen: recompute the weights before every step (default: once per "
                "neighbourhood build)");
  cmd->add_flag("--no-normalise", a->noNormalise,
                "linsen: do not scale steps by 2 / (1 + sum |gamma|) (may diverge)");
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runSmooth(*a, cli); }); });
}

}  // namespace pf::cli
