// The browser tests' fixture: writeViewer (apps/pointfan/viewer.h) on files the real CLI made,
// so the viewer page can be tested on its own (tests/browser/test_viewer.py).
//   pf_write_viewer OUT CAMERA.json|- [--triangle-budget N] NAME=MESH[,DISTANCES.ply]...
// CAMERA.json holds the embreeCamera object ("-": none). Prints the manifest.

#include "apps/pointfan/viewer.h"

#include "pointcloud/progress.h"

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>

int main(int argc, char** argv) {
  if (argc < 4) {
    std::cerr
        << "usage: pf_write_viewer OUT CAMERA.json|- [--triangle-budget N] NAME=MESH[,DIST]...\n";
    return 2;
  }
  try {
    nlohmann::json camera = nullptr;
    if (std::string(argv[2]) != "-") {
      std::ifstream in(argv[2]);
      camera = nlohmann::json::parse(in);
    }
    pf::cli::ViewerOptions options;
    std::vector<pf::cli::ViewerModel> models;
    for (int i = 3; i < argc; ++i) {
      const std::string arg = argv[i];
      if (arg == "--triangle-budget" && i + 1 < argc) {
        options.triangleBudget = std::stoul(argv[++i]);
        continue;
      }
      const auto eq = arg.find('=');
      if (eq == std::string::npos) throw pf::InputError(arg + ": expected NAME=MESH[,DISTANCES]");
      const std::string files = arg.substr(eq + 1);
      const auto comma = files.find(',');
      models.push_back({arg.substr(0, eq), files.substr(0, comma),
                        comma == std::string::npos ? std::string() : files.substr(comma + 1)});
    }
    std::cout << pf::cli::writeViewer(argv[1], models, camera, options).dump(1) << "\n";
  } catch (const std::exception& e) {
    std::cerr << "pf_write_viewer: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
