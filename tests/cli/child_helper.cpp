// A stand-in for `pointfan` in the tests of child processes (subprocess_test.cpp) and of the
// interrupt watchdog (interrupt_test.cpp): each MODE does one thing a real command may do, on
// the program's own paths (pf::cli::Cli) where the behaviour under test is theirs.
//
//   pf_child_helper MODE [ARG] [--quiet] [--json PATH]
//     ok         succeed through Cli::run (writes the JSON)
//     noisy-ok   print "pointfan: error: out of memory" and "std::bad_alloc" on stderr, then
//                succeed as ok does (text on stderr is no evidence of anything)
//     bad-json   write a truncated JSON to PATH and exit 0
//     no-json    exit 0 without writing PATH
//     oom        allocate through Cli::run until std::bad_alloc (under an address-space limit)
//     sleep F    write the process id to F, then sleep for a minute
//     watchdog O open an atomic output O (its temporary exists), then wait in a step that never
//                reports progress, so that only the interrupt watchdog can end the program

#include "apps/pointfan/cli.h"
#include "pointcloud/atomic_file.h"

#include <unistd.h>

#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

int main(int argc, char** argv) {
  using namespace pf::cli;
  std::vector<std::string> args;
  std::string json;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quiet") continue;
    if (a == "--json" && i + 1 < argc) {
      json = argv[++i];
      continue;
    }
    args.push_back(a);
  }
  const std::string mode = args.empty() ? "" : args[0];
  const std::string arg = args.size() > 1 ? args[1] : "";
  Cli cli;
  cli.jsonPath = json;
  if (mode == "ok" || mode == "noisy-ok") {
    if (mode == "noisy-ok") std::cerr << "pointfan: error: out of memory\nstd::bad_alloc\n";
    cli.setAction([&] {
      cli.json["points"] = 1;
      return kOk;
    });
    return cli.run();
  }
  if (mode == "bad-json") {
    std::ofstream(json) << "{\"seconds\": {\"total\": ";
    return kOk;
  }
  if (mode == "no-json") return kOk;
  if (mode == "oom") {
    cli.setAction([] {
      constexpr std::size_t kBlock = std::size_t(64) << 20;  // untouched: no resident memory
      std::vector<std::unique_ptr<char[]>> blocks;
      for (;;) blocks.emplace_back(new char[kBlock]);
      return kOk;
    });
    return cli.run();
  }
  if (mode == "sleep") {
    {
      std::ofstream out(arg + ".tmp");
      out << ::getpid() << "\n";
    }
    std::rename((arg + ".tmp").c_str(), arg.c_str());
    std::this_thread::sleep_for(std::chrono::seconds(60));
    return kOk;
  }
  if (mode == "watchdog") {
    installInterruptHandling(cli);
    cli.setAction([&] {
      cli.declareOutput(arg);
      pf::pointcloud::AtomicFile out(arg);
      out.write("partial");
      std::fflush(out.stream());
      for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));  // never asks to stop
      return kOk;
    });
    return cli.run();
  }
  std::cerr << "pf_child_helper: unknown mode '" << mode << "'\n";
  return kBadInput;
}
