// pointfan: a workbench for scanned 3D objects as point clouds (Linsen 2001).

#include "apps/pointfan/cli.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <set>
#include <string>

namespace {

// Commands this program hands to pointfan-modules (see apps/pointfan/CMakeLists.txt).
const std::set<std::string>& forwardedCommands() {
  static const std::set<std::string> names = {
#define PF_FORWARDED(name) name,
#include "apps/pointfan/forwarded.inc"
#undef PF_FORWARDED
  };
  return names;
}

// The command word of the arguments: the first one that is neither an option nor the value of
// a global option taking one; empty when there is none (pointfan --help, pointfan --version).
std::string commandWord(int argc, char** argv) {
  static const std::set<std::string> withValue = {"--json", "--threads", "--seed"};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (withValue.count(a)) {
      ++i;
      continue;
    }
    if (!a.empty() && a[0] == '-') continue;
    return a;
  }
  return {};
}

// Replaces this process by pointfan-modules beside the running program, same arguments.
int runModulesProgram(char** argv) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path modules = self.parent_path() / "pointfan-modules";
  execv(modules.c_str(), argv);
  std::cerr << "pointfan: error: " << modules.string() << ": cannot run (" << std::strerror(errno)
            << "); it is built with pointfan\n";
  return pf::cli::kBadInput;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace pf::cli;
  if (!forwardedCommands().empty()) {
    const std::string word = commandWord(argc, argv);
    if (word.empty() || forwardedCommands().count(word)) return runModulesProgram(argv);
  }
  Cli cli;
  CLI::App app{
      "pointfan: scanned objects as point clouds, after L. Linsen, Point Cloud Representation "
      "(2001)",
      "pointfan"};
  app.set_version_flag("--version", "pointfan " PF_VERSION);
  app.require_subcommand(1);
  app.fallthrough();
  addGlobalOptions(app, cli);
#define PF_COMMAND(name) add_##name##_command(app, cli);
#include "apps/pointfan/commands.inc"
#undef PF_COMMAND
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "pointfan: error: " << e.what() << " (see pointfan --help)\n";
    return kBadInput;
  }
  installInterruptHandling(cli);
  return cli.run();
}
