#pragma once
// What every benchmark's JSON carries beside its figures, so that a published figure can be
// traced to the machine and the tree that gave it (issue 19): `machine`, `commit`, and for
// every published time each run in the order it ran together with their median.
//
// A time published under KEY is written as KEY (the median of the runs) and KEY_runs (every
// run, in run order); the benchmarks run ours and the peers alternating (ours, peer, ours,
// peer, ...), `--repeat N` times (3 by default).

#include "apps/pointfan/huge_pages.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace pf::bench {

namespace detail {

// The value after "KEY" and its separator on the first line of `path` starting with KEY.
inline std::string firstValue(const char* path, const std::string& key) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) {
      std::string value = line.substr(key.size());
      const auto start = value.find_first_not_of(" \t:=\"");
      value = start == std::string::npos ? "" : value.substr(start);
      while (!value.empty() && (value.back() == '"' || value.back() == ' ')) value.pop_back();
      return value;
    }
  return {};
}

}  // namespace detail

/// The machine a benchmark ran on: `cpu` (model name), `cores` (logical), `memory_bytes`,
/// `os` (PRETTY_NAME) and `compiler` of this program; the keys of `pointfan table1`'s
/// machine (apps/pointfan/report.cpp), without its package versions.
inline nlohmann::json machineDescription() {
  nlohmann::json m;
  m["cpu"] = detail::firstValue("/proc/cpuinfo", "model name");
  m["cores"] = std::thread::hardware_concurrency();
  const std::string mem = detail::firstValue("/proc/meminfo", "MemTotal");
  m["memory_bytes"] = std::strtoull(mem.c_str(), nullptr, 10) * 1024ull;
  m["os"] = detail::firstValue("/etc/os-release", "PRETTY_NAME");
#if defined(__clang__)
  m["compiler"] = std::string("clang ") + __VERSION__;
#else
  m["compiler"] = std::string("g++ ") + __VERSION__;
#endif
  return m;
}

/// `git rev-parse HEAD` of the source tree the program was built from (PF_SOURCE_DIR, a
/// compile definition of the benchmark programs), asked at run time so that a new commit
/// rebuilds nothing; "unknown" when that is not a git checkout or git is missing.
inline std::string sourceCommit() {
#ifdef PF_SOURCE_DIR
  const std::string command =
      std::string("git -C '") + PF_SOURCE_DIR + "' rev-parse HEAD 2>/dev/null";
  char buffer[128] = {};  // one line: the hash
  bool read = false;
  if (FILE* pipe = popen(command.c_str(), "r")) {
    read = std::fgets(buffer, sizeof buffer, pipe) != nullptr;
    read = pclose(pipe) == 0 && read;
  }
  if (read && std::strcspn(buffer, "\n ") == 40) return std::string(buffer, 40);
#endif
  return "unknown";
}

/// The median of `runs` (the mean of the middle two for an even count; 0 when empty).
inline double median(std::vector<double> runs) {
  if (runs.empty()) return 0.0;
  std::sort(runs.begin(), runs.end());
  const std::size_t n = runs.size();
  return n % 2 == 1 ? runs[n / 2] : 0.5 * (runs[n / 2 - 1] + runs[n / 2]);
}

/// Writes a published time: `key` = the median of `runs` (seconds), `key`_runs = every run.
inline void putTime(nlohmann::json& j, const std::string& key, const std::vector<double>& runs) {
  j[key] = median(runs);
  j[key + "_runs"] = runs;
}

/// The operator new of a program linked with apps/pointfan/huge_pages.cpp (as every caller of
/// reportHeader is): "huge-pages" or "system", as POINTFAN_ALLOCATOR and the machine decide
/// (pf::allocator::hugePages). Ours and the in-process peers share it.
inline std::string allocatorName() {
  return pf::allocator::name();
}

/// The keys every benchmark's JSON starts with: `machine`, `commit`, `repeat` (runs of each
/// published time), `order` (how ours and the peers' runs were interleaved) and `allocator`
/// (allocatorName: of this process, so of ours and of every peer run in it).
inline nlohmann::json reportHeader(int repeat) {
  nlohmann::json j;
  j["machine"] = machineDescription();
  j["commit"] = sourceCommit();
  j["repeat"] = repeat;
  j["order"] = "alternating: ours, then each peer, repeated";
  j["allocator"] = allocatorName();
  return j;
}

/// For the Google Benchmark programs, whose JSON has a `context` object of strings instead:
/// `commit` and the machine's keys as `machine_cpu`, `machine_cores`, ..., to be passed to
/// benchmark::AddCustomContext before benchmark::Initialize.
inline std::vector<std::pair<std::string, std::string>> benchmarkContext() {
  std::vector<std::pair<std::string, std::string>> out = {{"commit", sourceCommit()}};
  const nlohmann::json machine = machineDescription();  // items() keeps no copy
  for (const auto& [key, value] : machine.items())
    out.emplace_back("machine_" + key, value.is_string() ? value.get<std::string>() : value.dump());
  return out;
}

}  // namespace pf::bench
