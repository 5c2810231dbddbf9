// The k nearest neighbours of every point, two ways in the same run: KnnSweep (cells of one
// Morton depth, the 27-cell block ranked per query, the tree only where that is not exact)
// against one nanoflann kd-tree search per point (KnnIndex::nearestOfPoint), both on all
// threads, both in Morton order. Clouds: area-uniform samples of CGAL's bunny00.off (fixed
// seed; the fan pipeline's data) and a real range scan, the Stanford bunny's bun000.ply, whose
// density varies with the scanning angle. k = 11 and 27 are what the fan pipeline asks for
// (k + 3 and 3k + 3 with k = 8: the ranked candidates). Counters: queries per second and the
// share of queries the sweep answered through the tree.
//
//   knn_bench [--benchmark_filter=...]   (Google Benchmark flags)
// Runs for a published figure (scripts/bench): each benchmark 3 times, ours and the peer's
// repetitions interleaved (Google Benchmark shuffles every (benchmark, repetition) run), each
// repetition and the median reported:
//   --benchmark_repetitions=3 --benchmark_enable_random_interleaving=true
//   --benchmark_report_aggregates_only=false --benchmark_out=FILE --benchmark_out_format=json
// The JSON's `context` carries `commit`, `machine_*` and `threads_*` (bench/bench_report.h).

#include "bench/bench_report.h"
#include "pointcloud/io.h"
#include "pointcloud/knn.h"
#include "pointcloud/morton.h"
#include "pointcloud/sampling.h"

#include <benchmark/benchmark.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <filesystem>
#include <map>
#include <string>

namespace {

namespace fs = std::filesystem;
using namespace pf::pointcloud;

/// The clouds, read or sampled once per process.
const std::vector<Eigen::Vector3d>* cloud(const std::string& name) {
  static std::map<std::string, std::vector<Eigen::Vector3d>> clouds;
  auto it = clouds.find(name);
  if (it != clouds.end()) return &it->second;
  std::vector<Eigen::Vector3d> positions;
  if (name == "bun000") {
    const fs::path scan = fs::path(PF_SHARED_DATA_DIR) / "stanford-bunny/data/bun000.ply";
    if (!fs::exists(scan)) return nullptr;
    positions = readFile(scan).mesh.vertices.positions;
  } else {
    const fs::path mesh = fs::path(PF_DEFAULT_DATA_DIR) / "meshes/bunny00.off";
    if (!fs::exists(mesh)) return nullptr;
    const std::size_t n = std::stoul(name.substr(name.find('-') + 1));
    positions = sampleSurface(readFile(mesh).mesh, n, 1).positions;
  }
  // In Morton order, as the fan pipeline permutes its cloud: the exact distances of both ways
  // then read positions that are near in memory.
  std::vector<Eigen::Vector3d> ordered;
  for (std::uint32_t i : mortonOrder(positions)) ordered.push_back(positions[i]);
  return &clouds.emplace(name, std::move(ordered)).first->second;
}

void run(benchmark::State& state, const std::string& name, bool sweep) {
  const auto* positions = cloud(name);
  if (positions == nullptr) {
    state.SkipWithError(("data for " + name + " absent (run scripts/setup)").c_str());
    return;
  }
  const int k = int(state.range(0));
  const KnnIndex index(*positions);
  const std::size_t n = index.size();
  std::size_t fallbacks = 0;
  for (auto _ : state) {
    if (sweep) {
      const KnnSweep s(index, k);
      std::atomic<std::size_t> viaTree{0};
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
        KnnScratch scratch;
        std::vector<Neighbour> rows;
        viaTree += s.nearestOfSlots(range.begin(), range.end(), rows, scratch);
        benchmark::DoNotOptimize(rows.data());
      });
      fallbacks = viaTree;
    } else {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
        KnnScratch scratch;
        std::vector<Neighbour> found;
        for (std::size_t s = range.begin(); s != range.end(); ++s) {
          index.nearestOfPoint(index.order()[s], k, found, scratch);
          benchmark::DoNotOptimize(found.data());
        }
      });
    }
  }
  state.counters["queries/s"] =
      benchmark::Counter(double(n), benchmark::Counter::kIsIterationInvariantRate);
  if (sweep) state.counters["via_tree"] = double(fallbacks) / double(n);
}

void registerAll() {
  for (const std::string name : {"bunny00-170000", "bunny00-1000000", "bun000"})
    for (const bool sweep : {false, true}) {
      const std::string label = std::string(sweep ? "sweep" : "tree") + "/" + name;
      benchmark::RegisterBenchmark(label.c_str(),
                                   [name, sweep](benchmark::State& st) { run(st, name, sweep); })
          ->Arg(11)
          ->Arg(27)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    }
}

}  // namespace

int main(int argc, char** argv) {
  registerAll();
  for (const auto& [key, value] : pf::bench::benchmarkContext())
    benchmark::AddCustomContext(key, value);
  // Both searches run in tbb::parallel_for on TBB's default arena: all cores.
  const std::string threads = std::to_string(tbb::this_task_arena::max_concurrency());
  benchmark::AddCustomContext("threads_sweep", threads);
  benchmark::AddCustomContext("threads_nanoflann", threads);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
