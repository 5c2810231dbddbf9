#pragma once
// The benchmarks' command lines are CLI11 apps (CLI11 is already the CLI's dependency), so that
// every program answers --help with its options and defaults and refuses a mistyped option
// instead of silently taking it for a value.

#include <CLI/CLI.hpp>

namespace pf::bench {

/// Parses argv into `app`. Returns -1 when the program should go on, else the exit code to
/// return: 0 after --help (printed), 2 after a usage error (CLI11's message on stderr), as the
/// `pointfan` program does.
inline int parseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  return -1;
}

}  // namespace pf::bench
