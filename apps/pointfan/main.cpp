// pointfan: a workbench for scanned 3D objects as point clouds (Linsen 2001).

#include "apps/pointfan/cli.h"

#include <iostream>

int main(int argc, char** argv) {
  using namespace pf::cli;
  Cli cli;
  CLI::App app{
      "pointfan: scanned objects as point clouds, after L. Linsen, Point Cloud Representation (2001)",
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
