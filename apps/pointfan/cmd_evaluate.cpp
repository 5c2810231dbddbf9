// pointfan evaluate: image metrics (renderings from the same cameras) and geometric metrics
// (surface distances) of candidates against a reference mesh.

#include "apps/pointfan/cli.h"
#include "eval/camera.h"
#include "eval/geometric_metrics.h"
#include "eval/image_io.h"
#include "eval/image_metrics.h"
#include "eval/renderer.h"
#include "eval/topology.h"

#include <cstdio>
#include <map>
#include <memory>
#include <set>

namespace pf::cli {

namespace {

struct EvaluateArgs {
  std::string reference;
  std::vector<std::string> candidates;  // NAME=FILE
  std::string out;
  int views = 8;
  int size = 512;
  std::size_t samples = 200000;
  double fscoreFraction = 0.005;
  bool flatShading = false;
};

std::string viewSuffix(std::size_t i) {
  char text[32];
  std::snprintf(text, sizeof text, "-v%02zu", i);
  return text;
}

void putOptional(nlohmann::json& j, const char* key, const std::optional<double>& value) {
  if (value) j[key] = *value;
}

// The topology figures under the names of ../shared/CLI.md.
nlohmann::json topologyJson(const eval::MeshTopology& t) {
  nlohmann::json j;
  j["vertices"] = t.vertices;
  j["edges"] = t.edges;
  j["faces"] = t.faces;
  j["degenerate_faces"] = t.degenerateFaces;
  j["components"] = t.components;
  j["boundary_edges"] = t.boundaryEdges;
  j["boundary_loops"] = t.boundaryLoops;
  j["nonmanifold_edges"] = t.nonmanifoldEdges;
  j["nonmanifold_vertices"] = t.nonmanifoldVertices;
  j["euler"] = t.euler;
  if (t.genus) j["genus"] = *t.genus;
  j["closed"] = t.closed();
  j["manifold"] = t.manifold();
  j["orientable"] = t.orientable;
  j["consistently_oriented"] = t.consistentlyOriented;
  if (t.selfIntersectingFaces) j["self_intersecting_faces"] = *t.selfIntersectingFaces;
  if (t.selfIntersectingShare) j["self_intersecting_share"] = *t.selfIntersectingShare;
  return j;
}

std::pair<std::string, std::string> splitCandidate(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size()) {
    throw InputError("--candidate " + text + ": expected NAME=FILE");
  }
  const std::string name = text.substr(0, eq);
  for (char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) {
      throw InputError("--candidate " + text + ": NAME may hold letters, digits, '_', '-', '.'");
    }
  }
  return {name, text.substr(eq + 1)};
}

}  // namespace

void add_evaluate_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<EvaluateArgs>();
  CLI::App* cmd = app.add_subcommand("evaluate", std::string(moduleCommandDescription("evaluate")));
  cmd->add_option("--reference", args->reference, "Reference mesh")->required();
  cmd->add_option("--candidate", args->candidates, "Candidate as NAME=FILE (repeat)")->required();
  cmd->add_option("--out", args->out, "Output folder (created)")->required();
  cmd->add_option("--views", args->views, "Views on the ring around the reference")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--size", args->size, "Image width and height, pixels")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--samples", args->samples, "Area-uniform surface samples per mesh")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--fscore-fraction", args->fscoreFraction,
                  "F-score threshold as a fraction of the reference's bounding-box diagonal")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--flat-shading", args->flatShading,
                "Shade meshes without vertex normals by their face normals (default: Phong with "
                "area-weighted vertex normals from the faces, as for meshes that carry normals)");
  cmd->callback([args, &cli] {
    cli.setAction([args, &cli] {
      namespace fs = std::filesystem;
      std::vector<std::pair<std::string, std::string>> candidates;
      std::set<std::string> names;
      for (const auto& text : args->candidates) {
        candidates.push_back(splitCandidate(text));
        if (!names.insert(candidates.back().first).second) {
          throw InputError("--candidate " + text + ": the name is used twice");
        }
      }
      const auto reference = cli.timed("read", [&] { return cli.read(args->reference).mesh; });
      if (reference.faces.empty()) {
        throw InputError(args->reference + ": has no faces; the reference must be a mesh");
      }
      std::vector<pointcloud::TriangleMesh> meshes;
      for (const auto& [name, file] : candidates) {
        meshes.push_back(cli.read(file).mesh);
        if (meshes.back().vertices.empty()) throw InputError(file + ": has no points");
      }
      eval::OrbitOptions orbit;
      orbit.views = args->views;
      orbit.width = orbit.height = args->size;
      const auto cameras =
          eval::orbitCameras(pointcloud::boundingBox(reference.vertices.positions), orbit);

      std::error_code ec;
      fs::create_directories(args->out, ec);
      if (!fs::is_directory(args->out)) throw InputError(args->out + ": cannot create the folder");
      cli.declareOutput(args->out);
      const fs::path dir = args->out;

      Stopwatch watch;
      std::vector<eval::RenderedView> referenceViews;
      {
        eval::Renderer renderer(eval::RendererOptions{cli.threads});
        cli.json["reference_shading"] =
            eval::addForEvaluation(renderer, reference, args->flatShading);
        for (std::size_t v = 0; v < cameras.size(); ++v) {
          referenceViews.push_back(renderer.render(cameras[v]));
          const std::string base = (dir / ("reference" + viewSuffix(v))).string();
          eval::writePng(base + "-shaded.png", referenceViews.back().shaded);
          eval::writePng(base + "-normals.png",
                         eval::normalsPreview(referenceViews.back().normals));
        }
      }
      double imageSeconds = watch.seconds(), geometrySeconds = 0.0, topologySeconds = 0.0;
      eval::TopologyOptions topologyOptions;
      topologyOptions.threads = cli.threads;
      topologyOptions.progress = cli.progress();
      watch.restart();
      cli.json["reference_topology"] = topologyJson(eval::meshTopology(reference, topologyOptions));
      topologySeconds += watch.seconds();

      const double diagonal =
          pointcloud::boundingBox(reference.vertices.positions).diagonal().norm();
      nlohmann::json all = nlohmann::json::object();
      for (std::size_t c = 0; c < candidates.size(); ++c) {
        const auto& [name, file] = candidates[c];
        const auto& mesh = meshes[c];
        nlohmann::json j;
        j["file"] = file;
        j["rendered_as"] = mesh.faces.empty() ? "splats" : "triangles";

        watch.restart();
        eval::Renderer renderer(eval::RendererOptions{cli.threads});
        j["shading"] = eval::addForEvaluation(renderer, mesh, args->flatShading);
        eval::ImageMetricsAccumulator accumulator;
        nlohmann::json perView = nlohmann::json::array();
        for (std::size_t v = 0; v < cameras.size(); ++v) {
          reportProgress(cli.progress(), "rendering " + name, double(v) / cameras.size());
          const auto view = renderer.render(cameras[v]);
          eval::ViewErrors errors;
          const auto m = accumulator.add(referenceViews[v], view, &errors);
          nlohmann::json jv;
          jv["psnr"] = m.psnr;
          jv["ssim"] = m.ssim;
          putOptional(jv, "depth_rmse", m.depthRmse);
          putOptional(jv, "normal_error_deg", m.normalErrorDeg);
          putOptional(jv, "coverage", m.coverage);
          putOptional(jv, "silhouette_iou", m.silhouetteIou);
          perView.push_back(jv);
          const std::string base = (dir / (name + viewSuffix(v))).string();
          eval::writePng(base + "-shaded.png", view.shaded);
          eval::writePng(base + "-shaded-diff.png", eval::errorPreview(
                                                        [&] {
                                                          cv::Mat f;
                                                          errors.shadedDifference.convertTo(
                                                              f, CV_32FC1);
                                                          return f;
                                                        }(),
                                                        cv::Mat(), 255.0));
          // Depth differences coloured up to 1 % of the diagonal, angles up to 45 degrees,
          // so that pictures of different candidates compare.
          eval::writePng(base + "-depth-error.png",
                         eval::errorPreview(errors.depthError, errors.both, 0.01 * diagonal));
          eval::writePng(base + "-normal-error.png",
                         eval::errorPreview(errors.normalErrorDeg, errors.both, 45.0));
        }
        const auto images = accumulator.result();
        imageSeconds += watch.seconds();

        watch.restart();
        eval::GeometricOptions geometric;
        geometric.samples = args->samples;
        geometric.seed = cli.seed;
        geometric.fscoreFraction = args->fscoreFraction;
        geometric.threads = cli.threads;
        geometric.progress = cli.progress();
        const auto g = eval::compareGeometry(reference, mesh, geometric);
        const double colourMax = 2.0 * g.threshold;
        pointcloud::writePly(dir / (name + "-distances.ply"),
                             eval::distanceCloud(mesh.vertices, g.vertexDistances, colourMax));
        eval::writePng(dir / (name + "-distances-histogram.png"),
                       eval::distanceHistogram(g.vertexDistances, 2.0 * colourMax));
        geometrySeconds += watch.seconds();

        j["psnr"] = images.psnr;
        j["ssim"] = images.ssim;
        putOptional(j, "depth_rmse", images.depthRmse);
        putOptional(j, "normal_error_deg", images.normalErrorDeg);
        putOptional(j, "normal_error_median_deg", images.normalErrorMedianDeg);
        putOptional(j, "coverage", images.coverage);
        putOptional(j, "silhouette_iou", images.silhouetteIou);
        j["chamfer"] = g.chamfer;
        j["hausdorff"] = g.hausdorff;
        j["fscore"] = g.fscore;
        j["precision"] = g.precision;
        j["recall"] = g.recall;
        j["fscore_threshold"] = g.threshold;
        putOptional(j, "normal_consistency", g.normalConsistency);
        if (g.normalAngleMeanDeg) {
          j["normals"]["mean_deg"] = *g.normalAngleMeanDeg;
          j["normals"]["p95_deg"] = *g.normalAngleP95Deg;
        }
        // Topology is a property of a surface: a point cloud (splats) has none to report.
        if (!mesh.faces.empty()) {
          watch.restart();
          j["topology"] = topologyJson(eval::meshTopology(mesh, topologyOptions));
          topologySeconds += watch.seconds();
        }
        j["reference_samples"] = g.referenceSamples;
        j["candidate_samples"] = g.candidateSamples;
        j["per_view"] = perView;
        all[name] = j;
        cli.out() << name << ": PSNR " << images.psnr << " dB, SSIM " << images.ssim << ", Chamfer "
                  << g.chamfer << ", Hausdorff " << g.hausdorff << ", F-score " << g.fscore << "\n";
      }
      cli.time("images", imageSeconds);
      cli.time("geometry", geometrySeconds);
      cli.time("topology", topologySeconds);
      cli.json["candidates"] = all;
      cli.json["views"] = cameras.size();
      cli.json["reference"] = args->reference;  // for pointfan report (its viewer, its cameras)
      cli.json["size"] = args->size;
      cli.json["psnr_cap_db"] = eval::kPsnrCapDb;
      return kOk;
    });
  });
}

}  // namespace pf::cli
