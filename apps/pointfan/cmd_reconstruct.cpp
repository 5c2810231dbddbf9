// pointfan reconstruct: the mesh reconstructions fans are measured against (baselines/), each
// behind baselines::reconstruct, with every derived parameter recorded in the JSON so that a
// run can be repeated exactly.

#include "apps/pointfan/cli.h"

#include "baselines/reconstruction.h"

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>
#include <string>

namespace pf::cli {

namespace {

struct ReconstructArgs {
  std::string input;
  std::string out;
  std::string method;
  std::string settings = "matched";
  std::set<std::string> given;  // the per-method options given on the command line
  double spacing = 0;
  bool recomputeNormals = false;
  int normalK = 12;
  double alphaRadius = 0;
  double poissonRadiusSpacings = 0;
  double poissonDistanceSpacings = 0;
  double gp3Radius = 0;
  double hoppeVoxel = 0;
  std::vector<double> bpaRadii;
  double tsdfVoxel = 0;
  bool ascii = false;
};

void checkOutput(const std::filesystem::path& input, const std::filesystem::path& out) {
  checkOutputPath(input, out);
  std::error_code ec;
  if (std::filesystem::is_directory(out, ec))
    throw InputError(out.string() + ": is a folder; give a file name ending in .ply");
}

void requirePositive(double value, const char* option) {
  if (!(value >= 0) || !std::isfinite(value))
    throw InputError(std::string(option) + " " + std::to_string(value) +
                     ": must be a finite number >= 0 (0 = derived from the spacing)");
}

int runReconstruct(const ReconstructArgs& a, Cli& cli) {
  const baselines::Method method = baselines::parseMethod(a.method);
  requireInputFile(a.input);
  checkOutput(a.input, a.out);
  for (auto [v, name] : {std::pair{a.spacing, "--spacing"},
                         {a.alphaRadius, "--alpha-radius"},
                         {a.poissonRadiusSpacings, "--poisson-radius-spacings"},
                         {a.poissonDistanceSpacings, "--poisson-distance-spacings"},
                         {a.gp3Radius, "--gp3-radius"},
                         {a.hoppeVoxel, "--hoppe-voxel"},
                         {a.tsdfVoxel, "--tsdf-voxel"}})
    requirePositive(v, name);
  for (double r : a.bpaRadii)
    if (!(r > 0) || !std::isfinite(r))
      throw InputError("--bpa-radii: every radius must be a finite number > 0");
  if (a.normalK < 3 || a.normalK > 255)
    throw InputError("--normal-k " + std::to_string(a.normalK) + ": must be 3 to 255");
  cli.declareOutput(a.out);

  // The settings decide every parameter not given here; a given one overrides them and is
  // listed in the JSON's "overrides".
  baselines::ReconstructionOptions o = baselines::optionsFor(baselines::parseSettings(a.settings));
  o.spacing = a.spacing;
  o.recomputeNormals = a.recomputeNormals;
  o.normalK = a.normalK;
  const auto given = [&](const char* name) { return a.given.count(name) > 0; };
  if (given("--alpha-radius")) o.alphaRadius = a.alphaRadius;
  if (given("--poisson-radius-spacings")) o.poissonRadiusSpacings = a.poissonRadiusSpacings;
  if (given("--poisson-distance-spacings")) o.poissonDistanceSpacings = a.poissonDistanceSpacings;
  if (given("--gp3-radius")) o.gp3SearchRadius = a.gp3Radius;
  if (given("--hoppe-voxel")) {
    o.hoppeVoxel = a.hoppeVoxel;
    o.hoppeGrid = 0;  // a voxel edge sizes the grid
  }
  if (given("--bpa-radii")) o.bpaRadii = a.bpaRadii;
  if (given("--tsdf-voxel")) o.tsdfVoxel = a.tsdfVoxel;
  o.seed = cli.seed;
  o.threads = cli.threads;
  o.progress = cli.progress();

  baselines::ReconstructionResult r;
  std::size_t points = 0;
  if (method == baselines::Method::Open3dTsdf) {
    const std::filesystem::path ext = std::filesystem::path(a.input).extension();
    if (ext != ".conf")
      throw InputError(a.input +
                       ": open3d-tsdf integrates range images: give the .conf of the scans "
                       "(pointfan scan writes one), not a point cloud");
    const auto scans =
        cli.timed("read", [&] { return baselines::readRangeScans(a.input, cli.progress()); });
    for (const auto& s : scans) points += s.cloud.size();
    try {
      r = baselines::reconstructFromRangeImages(scans, o);
    } catch (const baselines::ReconstructionFailed& e) {
      throw JobFailed(a.method + " on " + a.input + ": " + e.what());
    }
  } else {
    pointcloud::TriangleMesh in = cli.timed("read", [&] { return cli.read(a.input); }).mesh;
    points = in.vertices.size();
    try {
      r = baselines::reconstruct(in.vertices, method, o);
    } catch (const baselines::ReconstructionFailed& e) {
      throw JobFailed(a.method + " on " + a.input + ": " + e.what());
    } catch (const InputError& e) {
      // The baselines name the problem, not the file it came from.
      throw InputError(a.input + ": " + e.what());
    }
  }
  for (const auto& [step, seconds] : r.seconds) cli.time(step, seconds);

  pointcloud::WriteOptions w;
  w.ascii = a.ascii;
  w.progress = cli.progress();
  w.comments = {"pointfan reconstruct method=" + a.method};
  cli.timed("write", [&] { pointcloud::writeFile(a.out, r.mesh, w); });

  cli.json["method"] = a.method;
  cli.json["settings"] = a.settings;
  cli.json["overrides"] = a.given;
  cli.json["points"] = points;
  cli.json["points_used"] = r.points;
  cli.json["duplicates_removed"] = r.duplicatesRemoved;
  cli.json["vertices"] = r.mesh.vertices.size();
  cli.json["faces"] = r.mesh.faces.size();
  cli.json["parameters"] = r.parameters;
  cli.json["choices"] = r.choices;
  cli.json["warnings"] = r.warnings;
  for (const auto& warning : r.warnings) std::cerr << "pointfan: warning: " << warning << "\n";
  cli.out() << a.out << ": " << r.mesh.vertices.size() << " vertices, " << r.mesh.faces.size()
            << " faces from " << points << " points (" << a.method << ")\n";
  return kOk;
}

}  // namespace

void add_reconstruct_command(CLI::App& app, Cli& cli) {
  auto a = std::make_shared<ReconstructArgs>();
  std::ostringstream names;
  for (auto m : baselines::allMethods())
    names << (names.tellp() > 0 ? " | " : "") << baselines::methodName(m);
  CLI::App* cmd =
      app.add_subcommand("reconstruct", std::string(moduleCommandDescription("reconstruct")));
  cmd->add_option("input", a->input,
                  "Point cloud (.ply, .off, .xyz, .pcd), or .conf for open3d-tsdf")
      ->required();
  cmd->add_option("--method", a->method, names.str())->required();
  cmd->add_option("--out", a->out, "Output mesh (.ply, .off)")->required();
  cmd->add_option("--spacing", a->spacing,
                  "Point spacing s, model units (0 = median nearest-neighbour distance)")
      ->capture_default_str();
  cmd->add_flag("--recompute-normals", a->recomputeNormals,
                "Compute normals even when the input has them");
  cmd->add_option("--normal-k", a->normalK, "Neighbours for computed normals")
      ->capture_default_str();
  cmd->add_option("--settings", a->settings,
                  "defaults: the library's documented defaults (what calling it plainly gives); "
                  "matched: output resolution matched to the input's spacing s")
      ->check(CLI::IsMember({"defaults", "matched"}))
      ->capture_default_str();
  const std::vector<std::pair<CLI::Option*, const char*>> perMethod = {
      {cmd->add_option("--alpha-radius", a->alphaRadius,
                       "cgal-alpha: alpha-ball radius (default: defaults = CGAL's "
                       "find_optimal_alpha(1); matched = the smallest multiple of s covering the "
                       "points)"),
       "--alpha-radius"},
      {cmd->add_option("--poisson-radius-spacings", a->poissonRadiusSpacings,
                       "cgal-poisson: largest Delaunay-ball radius, in spacings (defaults 30 "
                       "average spacings, matched 1 s)"),
       "--poisson-radius-spacings"},
      {cmd->add_option("--poisson-distance-spacings", a->poissonDistanceSpacings,
                       "cgal-poisson: largest surface distance, in spacings (defaults 0.375 "
                       "average spacings, matched 0.25 s)"),
       "--poisson-distance-spacings"},
      {cmd->add_option("--gp3-radius", a->gp3Radius, "pcl-gp3: longest edge (default 4 s)"),
       "--gp3-radius"},
      {cmd->add_option("--hoppe-voxel", a->hoppeVoxel,
                       "pcl-hoppe: voxel edge (defaults: PCL's 32^3 grid; matched 1.5 s)"),
       "--hoppe-voxel"},
      {cmd->add_option("--bpa-radii", a->bpaRadii,
                       "open3d-bpa: ball radii (default 1.5 s x {1,2,4})")
           ->delimiter(','),
       "--bpa-radii"},
      {cmd->add_option("--tsdf-voxel", a->tsdfVoxel, "open3d-tsdf: voxel edge (default s)"),
       "--tsdf-voxel"},
  };
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  cmd->callback([a, perMethod, &cli] {
    for (const auto& [option, name] : perMethod)
      if (option->count() > 0) a->given.insert(name);
    cli.setAction([a, &cli] { return runReconstruct(*a, cli); });
  });
}

}  // namespace pf::cli
