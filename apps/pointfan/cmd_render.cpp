// pointfan render: Embree images (shaded, depth, normals) of meshes, fans and splatted point
// clouds from orbit cameras around the first input.

#include "apps/pointfan/cli.h"
#include "eval/camera.h"
#include "eval/image_io.h"
#include "eval/renderer.h"

#include <cstdio>
#include <memory>

namespace pf::cli {

namespace {

struct RenderArgs {
  std::vector<std::string> inputs;
  std::string out;
  int views = 8;
  int size = 512;
  bool splats = false;
  double splatRadius = 0.0;
  bool flatShading = false;
};

std::string viewSuffix(std::size_t i) {
  char text[32];  // room for any size_t: no truncation warning
  std::snprintf(text, sizeof text, "-v%02zu", i);
  return text;
}

}  // namespace

void add_render_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand("render", std::string(moduleCommandDescription("render")));
  cmd->add_option("MESH", args->inputs, "Meshes or point clouds; cameras follow the first")
      ->required();
  cmd->add_option("--out", args->out, "Output folder (created)")->required();
  cmd->add_option("--views", args->views, "Views on the ring (top and bottom are added)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--size", args->size, "Image width and height, pixels")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--splats", args->splats, "Render every input's points as splats, even a mesh's");
  cmd->add_flag("--flat-shading", args->flatShading,
                "Shade meshes without vertex normals by their face normals (default: Phong with "
                "area-weighted vertex normals from the faces)");
  cmd->add_option("--splat-radius", args->splatRadius,
                  "Splat radius, model units (default: 1.5 x the median point spacing)");
  cmd->callback([args, &cli] {
    cli.setAction([args, &cli] {
      namespace fs = std::filesystem;
      std::vector<pointcloud::TriangleMesh> meshes;
      cli.timed("read", [&] {
        for (const auto& input : args->inputs) meshes.push_back(cli.read(input).mesh);
      });
      for (std::size_t i = 0; i < meshes.size(); ++i) {
        if (meshes[i].vertices.empty()) throw InputError(args->inputs[i] + ": has no points");
      }
      eval::OrbitOptions orbit;
      orbit.views = args->views;
      orbit.topAndBottom = true;  // reported as extra_views
      orbit.width = orbit.height = args->size;
      const auto cameras =
          eval::orbitCameras(pointcloud::boundingBox(meshes.front().vertices.positions), orbit);
      std::error_code ec;
      fs::create_directories(args->out, ec);
      if (!fs::is_directory(args->out)) throw InputError(args->out + ": cannot create the folder");
      cli.declareOutput(args->out);
      nlohmann::json images = nlohmann::json::array();
      nlohmann::json inputs = nlohmann::json::array();
      Stopwatch renderWatch;
      double renderSeconds = 0.0;
      for (std::size_t m = 0; m < meshes.size(); ++m) {
        eval::Renderer renderer(eval::RendererOptions{cli.threads});
        nlohmann::json info;
        info["file"] = args->inputs[m];
        const bool asSplats = args->splats || meshes[m].faces.empty();
        if (asSplats) {
          eval::SplatOptions splat;
          splat.radius = args->splatRadius;
          info["splat_radius"] = renderer.addSplats(meshes[m].vertices, splat);
        } else {
          info["shading"] = eval::addForEvaluation(renderer, meshes[m], args->flatShading);
        }
        info["as"] = asSplats ? "splats" : "triangles";
        inputs.push_back(info);
        std::string stem = fs::path(args->inputs[m]).stem().string();
        if (meshes.size() > 1) stem = std::to_string(m) + "-" + stem;
        // One depth scale for all views of this input.
        double farthest = 0.0;
        const auto box = renderer.bounds();
        for (const auto& camera : cameras) {
          farthest = std::max(farthest, (camera.position - 0.5 * (box.min + box.max)).norm() +
                                            0.5 * box.diagonal().norm());
        }
        const double step = eval::depthUnitsPerStepFor(farthest);
        for (std::size_t v = 0; v < cameras.size(); ++v) {
          reportProgress(cli.progress(), "rendering",
                         double(m * cameras.size() + v) / (meshes.size() * cameras.size()));
          renderWatch.restart();
          const auto view = renderer.render(cameras[v]);
          renderSeconds += renderWatch.seconds();
          const fs::path base = fs::path(args->out) / (stem + viewSuffix(v));
          const std::pair<std::string, cv::Mat> files[] = {
              {"-shaded.png", view.shaded},
              {"-depth.png", eval::depthTo16(view.depth, step)},
              {"-depth-preview.png", eval::depthPreview(view.depth)},
              {"-normals.png", eval::normalsPreview(view.normals)}};
          for (const auto& [suffix, image] : files) {
            const fs::path path = base.string() + suffix;
            eval::writePng(path, image);
            images.push_back(path.string());
          }
        }
        info["depth_scale"] = step;
        inputs.back() = info;
      }
      reportProgress(cli.progress(), "rendering", 1.0);
      cli.time("render", renderSeconds);
      // What was asked: the ring's views. The cameras added to them (orbitCameras puts top and
      // bottom after the ring) are listed apart; images[] has the files of every camera.
      cli.json["views"] = args->views;
      cli.json["extra_views"] = nlohmann::json::array({"top", "bottom"});
      cli.json["images"] = images;
      cli.json["inputs"] = inputs;
      cli.out() << "rendered " << meshes.size() << " input(s) from " << cameras.size()
                << " views: " << images.size() << " images in " << args->out << "\n";
      return kOk;
    });
  });
}

}  // namespace pf::cli
