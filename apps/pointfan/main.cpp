// pointfan: a workbench for scanned 3D objects as point clouds (Linsen 2001).

#include "apps/pointfan/cli.h"
#include "apps/pointfan/subprocess.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>

namespace {

using namespace pf::cli;

// The modules program beside this one, by this program's own file (never a path relative to
// the current folder); empty when that file cannot be found.
std::filesystem::path modulesProgram() {
  const std::filesystem::path self = programFile();
  return self.empty() ? self : self.parent_path() / "pointfan-modules";
}

// Replaces this process by pointfan-modules with the same arguments; returns 127 with one line
// when it cannot be started (exit 2 would say the user's input was bad).
int runModulesProgram(const std::string& command, char** argv) {
  const std::filesystem::path modules = modulesProgram();
  if (modules.empty()) {
    std::cerr << "pointfan: error: " << command
              << ": needs pointfan-modules beside pointfan, but the folder of this program "
                 "cannot be found (/proc/self/exe is unreadable and argv[0] does not lead to "
                 "it)\n";
    return kCannotRun;
  }
  execv(modules.c_str(), argv);
  std::cerr << "pointfan: error: " << modules.string() << ": cannot run (" << std::strerror(errno)
            << "); the command " << command << " needs it, built and installed with pointfan\n";
  return kCannotRun;
}

// A command of pointfan-modules, listed in this program's --help with its description: every
// argument after the name is left to pointfan-modules (its own --help included). Unused in
// pointfan-modules itself, which forwards nothing.
[[maybe_unused]] CLI::App* addForwardedCommand(CLI::App& app, const std::string& name) {
  CLI::App* cmd = app.add_subcommand(name, std::string(moduleCommandDescription(name)));
  cmd->set_help_flag();
  cmd->fallthrough(false);
  cmd->prefix_command();
  cmd->allow_extras();
  return cmd;
}

}  // namespace

int main(int argc, char** argv) {
  rememberProgramName(argc > 0 ? argv[0] : nullptr);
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
  // In the lean program: the commands pointfan-modules runs (none in pointfan-modules itself).
  std::vector<CLI::App*> forwarded;
#define PF_FORWARDED(name) forwarded.push_back(addForwardedCommand(app, name));
#include "apps/pointfan/forwarded.inc"
#undef PF_FORWARDED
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
  for (const CLI::App* cmd : forwarded)
    if (cmd->parsed()) return runModulesProgram(cmd->get_name(), argv);
  cli.recordPaths(app);
  installInterruptHandling(cli);
  return cli.run();
}
