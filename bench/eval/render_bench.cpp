// Render time per 1024 x 1024 view of the fans of 10^6 points (bunny00 sampled, or a sphere
// when the data is absent), against the plain Embree ray throughput on the same scene: the
// same primary rays, tiles and threads, no shading and no image buffers.
//
//   bench_eval_render [--points N] [--size S] [benchmark flags]
//
// The figure of merit is Mrays/s of BM_Render over Mrays/s of BM_PrimaryRays (target >= 0.8).
// Runs for a published figure (scripts/bench): each benchmark 3 times, ours and the peer's
// repetitions interleaved (Google Benchmark shuffles every (benchmark, repetition) run), each
// repetition and the median reported:
//   --benchmark_repetitions=3 --benchmark_enable_random_interleaving=true
//   --benchmark_report_aggregates_only=false --benchmark_out=FILE --benchmark_out_format=json
// The JSON's `context` carries `commit`, `machine_*` and `threads_*` (bench/bench_report.h).

#include "bench/bench_cli.h"
#include "bench/bench_report.h"
#include "eval/camera.h"
#include "eval/geometric_metrics.h"
#include "eval/renderer.h"
#include "pointcloud/fans.h"
#include "pointcloud/io.h"

#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace {

std::size_t gPoints = 1000000;
int gSize = 1024;

struct Scene {
  std::unique_ptr<pf::eval::Renderer> renderer;
  std::vector<pf::eval::Camera> cameras;
  std::size_t triangles = 0;
};

Scene& scene() {
  static Scene s = [] {
    Scene s;
    const std::filesystem::path bunny =
        std::filesystem::path(PF_DEFAULT_DATA_DIR) / "meshes/bunny00.off";
    pf::pointcloud::PointCloud points;
    if (std::filesystem::exists(bunny)) {
      points = pf::eval::sampleSurface(pf::pointcloud::readMesh(bunny), gPoints, 1);
      std::cerr << "fans of " << gPoints << " points sampled from " << bunny << "\n";
    } else {
      points.positions.resize(gPoints);
      for (std::size_t i = 0; i < gPoints; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / gPoints, r = std::sqrt(1.0 - z * z);
        const double phi = 2.399963229728653 * i;
        points.positions[i] = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z);
      }
      std::cerr << "fans of " << gPoints << " points on a sphere (" << bunny << " absent)\n";
    }
    points.normals.clear();
    pf::pointcloud::FanOptions fanOptions;
    // The paper's fans, every distinct triangle (as the published figures were measured).
    fanOptions.triangles = pf::pointcloud::FanTriangleSet::kAll;
    auto fans = pf::pointcloud::computeFans(std::move(points), fanOptions);
    s.triangles = fans.mesh.faces.size();
    std::cerr << s.triangles << " fan triangles\n";
    s.renderer = std::make_unique<pf::eval::Renderer>();
    s.renderer->addMesh(fans.mesh);
    pf::eval::OrbitOptions orbit;
    orbit.views = 8;
    orbit.width = orbit.height = gSize;
    s.cameras = pf::eval::orbitCameras(s.renderer->bounds(), orbit);
    return s;
  }();
  return s;
}

void BM_PrimaryRays(benchmark::State& state) {
  Scene& s = scene();
  std::size_t view = 0, hits = 0;
  for (auto _ : state) {
    hits += s.renderer->castPrimaryRays(s.cameras[view++ % s.cameras.size()]);
  }
  benchmark::DoNotOptimize(hits);
  state.SetItemsProcessed(state.iterations() * std::int64_t(gSize) * gSize);
  state.counters["triangles"] = double(s.triangles);
}

// Shaded, depth, normal, mask and incidence images, rendered into one reused RenderedView, as
// a loop over views does.
void BM_Render(benchmark::State& state) {
  Scene& s = scene();
  std::size_t view = 0;
  pf::eval::RenderedView image;
  for (auto _ : state) {
    s.renderer->render(s.cameras[view++ % s.cameras.size()], image);
    benchmark::DoNotOptimize(image.shaded.data);
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(gSize) * gSize);
  state.counters["triangles"] = double(s.triangles);
}

// The same with fresh buffers for every view (allocation and first-touch page faults included).
void BM_RenderFreshBuffers(benchmark::State& state) {
  Scene& s = scene();
  std::size_t view = 0;
  for (auto _ : state) {
    auto image = s.renderer->render(s.cameras[view++ % s.cameras.size()]);
    benchmark::DoNotOptimize(image.shaded.data);
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(gSize) * gSize);
  state.counters["triangles"] = double(s.triangles);
}

BENCHMARK(BM_PrimaryRays)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_Render)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_RenderFreshBuffers)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

}  // namespace

int main(int argc, char** argv) {
  // Our own options; everything else (--benchmark_filter, --benchmark_out, ...) goes to
  // Google Benchmark.
  CLI::App app{"Render time per view of the fans of N points against plain Embree primary rays"};
  app.add_option("--points", gPoints, "Points sampled on bunny00 (or a sphere)")
      ->capture_default_str();
  app.add_option("--size", gSize, "Image width and height, pixels")->capture_default_str();
  app.allow_extras();
  app.footer("Other options are Google Benchmark's (--benchmark_filter, --benchmark_out, ...).");
  if (const int code = pf::bench::parseCommandLine(app, argc, argv); code >= 0) return code;
  std::vector<std::string> extras = app.remaining();
  std::vector<char*> rest = {argv[0]};
  for (std::string& arg : extras) rest.push_back(arg.data());
  int count = int(rest.size());
  for (const auto& [key, value] : pf::bench::benchmarkContext())
    benchmark::AddCustomContext(key, value);
  // Both trace with the renderer's default threads (RendererOptions::threads = 0: all cores).
  const std::string threads = std::to_string(std::thread::hardware_concurrency());
  benchmark::AddCustomContext("threads_pointfan", threads);
  benchmark::AddCustomContext("threads_embree", threads);
  benchmark::Initialize(&count, rest.data());
  if (benchmark::ReportUnrecognizedArguments(count, rest.data())) return 2;
  scene();  // build outside the timed loops
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
