// pointfan sample: area-weighted random points on a mesh, with its normals (the sampled clouds
// of the benchmarks and of the timing table).

#include "apps/pointfan/cli.h"

#include "pointcloud/sampling.h"

#include <filesystem>
#include <memory>

namespace pf::cli {

namespace {

struct SampleArgs {
  std::string input;
  std::string out;
  std::size_t points = 0;
  bool ascii = false;
};

int runSample(const SampleArgs& a, Cli& cli) {
  requireInputFile(a.input);
  std::error_code ec;
  const std::filesystem::path out(a.out);
  const std::filesystem::path dir = out.parent_path().empty() ? "." : out.parent_path();
  if (!std::filesystem::is_directory(dir, ec))
    throw InputError(a.out + ": folder " + dir.string() + " does not exist");
  if (std::filesystem::equivalent(a.input, out, ec))
    throw InputError(a.out + ": is the input file; choose another output");
  cli.declareOutput(a.out);
  const pointcloud::TriangleMesh mesh = cli.timed("read", [&] { return cli.read(a.input); }).mesh;
  if (mesh.faces.empty()) throw InputError(a.input + ": has no faces to sample");
  pointcloud::PointCloud cloud =
      cli.timed("sample", [&] { return pointcloud::sampleSurface(mesh, a.points, cli.seed); });
  pointcloud::WriteOptions w;
  w.ascii = a.ascii;
  w.progress = cli.progress();
  w.comments = {"pointfan sample points=" + std::to_string(a.points) +
                " seed=" + std::to_string(cli.seed)};
  const std::size_t points = cloud.size();
  cli.timed("write", [&] {
    pointcloud::writeFile(a.out, pointcloud::TriangleMesh{std::move(cloud), {}}, w);
  });
  cli.json["points"] = points;
  cli.json["faces_in"] = mesh.faces.size();
  cli.json["peak_rss_bytes"] = peakResidentBytes();
  cli.out() << a.out << ": " << points << " points sampled from " << mesh.faces.size()
            << " faces (seed " << cli.seed << ")\n";
  return kOk;
}

}  // namespace

void add_sample_command(CLI::App& app, Cli& cli) {
  auto a = std::make_shared<SampleArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sample",
      "Uniform random points on a mesh, weighted by area, with the face normals (interpolated "
      "vertex normals where the mesh has them); repeatable with --seed");
  cmd->add_option("mesh", a->input, "Mesh (.ply, .off)")->required();
  cmd->add_option("--points", a->points, "Number of points")
      ->required()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", a->out, "Output point cloud (.ply, .xyz)")->required();
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runSample(*a, cli); }); });
}

}  // namespace pf::cli
