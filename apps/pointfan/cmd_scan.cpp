// pointfan scan: the virtual range scanner (eval/range_scanner.h).

#include "apps/pointfan/cli.h"
#include "eval/range_scanner.h"

#include <memory>

namespace pf::cli {

namespace {

struct ScanArgs {
  std::string mesh;
  std::string out;
  eval::ScanOptions options;
  std::string up = "y";
};

// "x", "-y", ... as a unit axis.
Eigen::Vector3d parseAxis(const std::string& text, const char* option) {
  const bool negative = !text.empty() && text[0] == '-';
  const std::string axis = negative ? text.substr(1) : text;
  Eigen::Vector3d v;
  if (axis == "x") {
    v = Eigen::Vector3d::UnitX();
  } else if (axis == "y") {
    v = Eigen::Vector3d::UnitY();
  } else if (axis == "z") {
    v = Eigen::Vector3d::UnitZ();
  } else {
    throw InputError(std::string(option) + " " + text + ": expected x, y, z, -x, -y or -z");
  }
  return negative ? Eigen::Vector3d(-v) : v;
}

}  // namespace

void add_scan_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<ScanArgs>();
  CLI::App* cmd = app.add_subcommand("scan", std::string(moduleCommandDescription("scan")));
  cmd->add_option("MESH", args->mesh, "Mesh to scan (.ply, .off)")->required();
  cmd->add_option("--out", args->out, "Output folder (created)")->required();
  cmd->add_option("--views", args->options.views, "Viewpoints on a ring around the up axis")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--width", args->options.width, "Range image width, pixels")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--height", args->options.height, "Range image height, pixels")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--fov-deg", args->options.verticalFovDeg, "Vertical field of view, degrees")
      ->capture_default_str();
  cmd->add_option("--elevation-deg", args->options.elevationDeg,
                  "Height of the ring of viewpoints above the equator, degrees")
      ->capture_default_str();
  cmd->add_option("--up", args->up, "The object's up axis: x, y, z, -x, -y, -z")
      ->capture_default_str();
  cmd->add_option("--noise", args->options.noiseSigma,
                  "Gaussian noise along the ray, standard deviation in model units")
      ->capture_default_str();
  cmd->add_option("--grazing-cos", args->options.grazingCos,
                  "Drop returns whose |cos| to the surface normal is below this")
      ->capture_default_str();
  cmd->add_option("--outliers", args->options.outlierFraction,
                  "Outliers as a fraction of each view's returns, spread over the view frustum "
                  "(0 = none)")
      ->capture_default_str();
  cmd->add_option("--dropout", args->options.dropoutFraction,
                  "Missing data: this fraction of each view's returns lost in round patches "
                  "(0 = none)")
      ->capture_default_str();
  cmd->add_option("--dropout-patch", args->options.dropoutPatchRadius,
                  "Radius of a missing patch, fraction of the image width")
      ->capture_default_str();
  cmd->add_option("--density-falloff", args->options.densityFalloff,
                  "Non-uniform density in [0, 1]: returns thinned with distance and grazing "
                  "angle as a scanner's sampling density falls (0 = none, 1 = in proportion)")
      ->capture_default_str();
  cmd->add_option("--pose-error-deg", args->options.poseErrorDeg,
                  "Rotation of each perturbed pose in scans.conf, degrees, random axis")
      ->capture_default_str();
  cmd->add_option("--pose-error-mm", args->options.poseErrorMm,
                  "Translation of each perturbed pose in scans.conf, millimetres (model units "
                  "taken as metres, see --units-per-mm)")
      ->capture_default_str();
  cmd->add_option("--units-per-mm", args->options.unitsPerMm, "Model units per millimetre")
      ->capture_default_str();
  cmd->callback([args, &cli] {
    cli.setAction([args, &cli] {
      eval::ScanOptions options = args->options;
      options.up = parseAxis(args->up, "--up");
      options.seed = cli.seed;
      options.threads = cli.threads;
      options.progress = cli.progress();
      const auto mesh = cli.timed("read", [&] { return cli.read(args->mesh).mesh; });
      if (mesh.faces.empty()) throw InputError(args->mesh + ": has no faces; scan needs a mesh");
      const auto result = cli.timed("scan", [&] { return eval::scanMesh(mesh, options); });
      cli.declareOutput(args->out);
      const auto files =
          cli.timed("write", [&] { return eval::writeScanFolder(result, args->out); });
      cli.json["views"] = result.views.size();
      cli.json["points"] = result.points;
      cli.json["depth_scale"] = result.depthUnitsPerStep;
      nlohmann::json perView = nlohmann::json::array();
      for (const auto& view : result.views) perView.push_back(view.cloud.size());
      cli.json["points_per_view"] = perView;
      std::size_t outliers = 0, dropped = 0, thinned = 0;
      for (const auto& view : result.views) {
        outliers += view.outliers;
        dropped += view.droppedInPatches;
        thinned += view.thinned;
      }
      cli.json["artifacts"] = {{"noise", options.noiseSigma},
                               {"outliers", options.outlierFraction},
                               {"dropout", options.dropoutFraction},
                               {"density_falloff", options.densityFalloff},
                               {"pose_error_deg", options.poseErrorDeg},
                               {"pose_error_mm", options.poseErrorMm}};
      cli.json["outlier_points"] = outliers;
      cli.json["dropped_in_patches"] = dropped;
      cli.json["thinned"] = thinned;
      cli.json["settings"] = (std::filesystem::path(args->out) / "scans.json").string();
      cli.json["truth_conf"] = (std::filesystem::path(args->out) / "truth.conf").string();
      cli.json["scans_conf"] = (std::filesystem::path(args->out) / "scans.conf").string();
      cli.out() << "scanned " << result.views.size() << " views, " << result.points << " points, "
                << files.size() << " files in " << args->out << "\n";
      return kOk;
    });
  });
}

}  // namespace pf::cli
