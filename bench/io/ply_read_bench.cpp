// Reading a 1,000,000-point PLY (x y z nx ny nz, float; binary little endian and ascii):
// pointfan's readFile against PCL's PLYReader into pcl::PointCloud<pcl::PointNormal>, same run.
// Counters: MB/s of file read and points/s. Both readers run on one thread, in this process
// (one allocator).
// Runs for a published figure (scripts/bench): each benchmark 3 times, ours and the peer's
// repetitions interleaved (Google Benchmark shuffles every (benchmark, repetition) run), each
// repetition and the median reported:
//   --benchmark_repetitions=3 --benchmark_enable_random_interleaving=true
//   --benchmark_report_aggregates_only=false --benchmark_out=FILE --benchmark_out_format=json
// The JSON's `context` carries `commit`, `machine_*` and `threads_*` (bench/bench_report.h).

#include "bench/bench_report.h"
#include "pointcloud/io.h"

#include <benchmark/benchmark.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <unistd.h>

#include <filesystem>
#include <random>

namespace {

namespace fs = std::filesystem;
using namespace pf::pointcloud;

constexpr std::size_t kPoints = 1'000'000;
constexpr unsigned kSeed = 2001;  // fixed: the same file every run

/// The two files, written once per process into a temporary folder removed at exit.
struct Files {
  fs::path dir;
  fs::path binary;
  fs::path ascii;
  Files() {
    dir = fs::temp_directory_path() / ("pointfan-ply-bench-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    PointCloud cloud;
    std::mt19937 rng(kSeed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (std::size_t i = 0; i < kPoints; ++i) {
      cloud.positions.emplace_back(u(rng), u(rng), u(rng));
      cloud.normals.push_back(Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized());
    }
    binary = dir / "points-binary.ply";
    ascii = dir / "points-ascii.ply";
    writePly(binary, cloud);
    WriteOptions wo;
    wo.ascii = true;
    writePly(ascii, cloud, wo);
  }
  ~Files() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

const Files& files() {
  static const Files f;
  return f;
}

void setCounters(benchmark::State& state, const fs::path& file) {
  const double mb = static_cast<double>(fs::file_size(file)) / 1e6;
  state.counters["MB/s"] = benchmark::Counter(mb, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["points/s"] = benchmark::Counter(static_cast<double>(kPoints),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}

void ours(benchmark::State& state, bool ascii) {
  const fs::path& file = ascii ? files().ascii : files().binary;
  for (auto _ : state) {
    ReadResult r = readFile(file);
    if (r.mesh.vertices.size() != kPoints) state.SkipWithError("wrong point count");
    benchmark::DoNotOptimize(r.mesh.vertices.positions.data());
  }
  setCounters(state, file);
}

void pcl(benchmark::State& state, bool ascii) {
  const fs::path& file = ascii ? files().ascii : files().binary;
  for (auto _ : state) {
    pcl::PointCloud<pcl::PointNormal> cloud;
    pcl::PLYReader reader;
    if (reader.read(file.string(), cloud) != 0 || cloud.size() != kPoints)
      state.SkipWithError("PCL could not read the file");
    benchmark::DoNotOptimize(cloud.points.data());
  }
  setCounters(state, file);
}

void BM_PointfanReadPlyBinary(benchmark::State& s) {
  ours(s, false);
}
void BM_PclReadPlyBinary(benchmark::State& s) {
  pcl(s, false);
}
void BM_PointfanReadPlyAscii(benchmark::State& s) {
  ours(s, true);
}
void BM_PclReadPlyAscii(benchmark::State& s) {
  pcl(s, true);
}

BENCHMARK(BM_PointfanReadPlyBinary)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PclReadPlyBinary)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PointfanReadPlyAscii)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PclReadPlyAscii)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

int main(int argc, char** argv) {
  for (const auto& [key, value] : pf::bench::benchmarkContext())
    benchmark::AddCustomContext(key, value);
  benchmark::AddCustomContext("threads_pointfan", "1");
  benchmark::AddCustomContext("threads_pcl", "1");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
