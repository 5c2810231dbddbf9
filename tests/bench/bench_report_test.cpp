// bench/bench_report.h: the keys every benchmark's JSON carries (machine, commit, the runs of
// a published time and their median).

#include "bench/bench_report.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

namespace {

TEST(BenchReport, MedianOfOddAndEvenCounts) {
  EXPECT_DOUBLE_EQ(pf::bench::median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_DOUBLE_EQ(pf::bench::median({4.0, 1.0, 3.0, 2.0}), 2.5);  // mean of the middle two
  EXPECT_DOUBLE_EQ(pf::bench::median({5.0}), 5.0);
  EXPECT_DOUBLE_EQ(pf::bench::median({}), 0.0);
  // An outlier moves the mean, not the median: why a published time is the median.
  EXPECT_DOUBLE_EQ(pf::bench::median({1.0, 1.1, 100.0}), 1.1);
}

TEST(BenchReport, PutTimeKeepsEveryRunInOrder) {
  nlohmann::json j;
  pf::bench::putTime(j, "seconds", {0.3, 0.1, 0.2});
  EXPECT_DOUBLE_EQ(j["seconds"].get<double>(), 0.2);
  ASSERT_EQ(j["seconds_runs"].size(), 3u);
  EXPECT_DOUBLE_EQ(j["seconds_runs"][0].get<double>(), 0.3);  // run order, not sorted
  EXPECT_DOUBLE_EQ(j["seconds_runs"][2].get<double>(), 0.2);
}

TEST(BenchReport, CommitIsTheSourceTreesHead) {
  // PF_SOURCE_DIR is this tree (the tests' compile definition, as the benchmarks').
  std::string head;
  if (FILE* pipe = popen("git -C '" PF_SOURCE_DIR "' rev-parse HEAD 2>/dev/null", "r")) {
    char buffer[128];
    while (std::fgets(buffer, sizeof buffer, pipe)) head += buffer;
    pclose(pipe);
  }
  while (!head.empty() && head.back() == '\n') head.pop_back();
  if (head.size() != 40) {
    EXPECT_EQ(pf::bench::sourceCommit(), "unknown");
    return;
  }
  EXPECT_EQ(pf::bench::sourceCommit(), head);
}

TEST(BenchReport, MachineMatchesThisMachine) {
  const nlohmann::json m = pf::bench::machineDescription();
  EXPECT_EQ(m["cores"].get<unsigned>(), std::thread::hardware_concurrency());
  for (const char* key : {"cpu", "os", "compiler", "memory_bytes"})
    EXPECT_TRUE(m.contains(key)) << key;
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line, model;
  while (std::getline(cpuinfo, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  EXPECT_EQ(m["cpu"].get<std::string>(), model);
  const nlohmann::json header = pf::bench::reportHeader(3);
  EXPECT_EQ(header["repeat"].get<int>(), 3);
  EXPECT_EQ(header["machine"], m);
}

TEST(BenchReport, AllocatorFollowsTheSwitch) {
  // The switch of apps/pointfan/huge_pages.cpp: exactly "system" or "huge-pages"; otherwise the
  // machine's default, huge pages where they measure faster to fault in (hugePagesPay).
  const std::string byDefault = pf::allocator::hugePagesByDefault() ? "huge-pages" : "system";
  setenv("POINTFAN_ALLOCATOR", "system", 1);
  EXPECT_EQ(pf::bench::allocatorName(), "system");
  EXPECT_EQ(pf::bench::reportHeader(1)["allocator"], "system");
  setenv("POINTFAN_ALLOCATOR", "huge-pages", 1);
  EXPECT_EQ(pf::bench::allocatorName(), "huge-pages");
  EXPECT_EQ(pf::bench::reportHeader(1)["allocator"], "huge-pages");
  setenv("POINTFAN_ALLOCATOR", "System", 1);
  EXPECT_EQ(pf::bench::allocatorName(), byDefault);
  unsetenv("POINTFAN_ALLOCATOR");
  EXPECT_EQ(pf::bench::allocatorName(), byDefault);
}

TEST(BenchReport, BenchmarkContextFlattensTheMachine) {
  const auto context = pf::bench::benchmarkContext();
  ASSERT_FALSE(context.empty());
  EXPECT_EQ(context.front().first, "commit");
  bool cores = false;
  for (const auto& [key, value] : context)
    if (key == "machine_cores")
      cores = value == std::to_string(std::thread::hardware_concurrency());
  EXPECT_TRUE(cores);
}

}  // namespace
