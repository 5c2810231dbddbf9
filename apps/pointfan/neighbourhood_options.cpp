#include "apps/pointfan/neighbourhood_options.h"

namespace pf::cli {

void addNeighbourhoodOptions(CLI::App& cmd, NeighbourhoodArgs& args) {
  cmd.add_option("--k", args.k, "Neighbours per point")->capture_default_str();
  cmd.add_option("--candidates", args.candidates, "Nearest points searched per point (> k; 0 = 3k)")
      ->capture_default_str();
  cmd.add_option("--max-angle-deg", args.maxAngleDeg,
                 "Angle criterion: largest angle between successive neighbours, degrees")
      ->capture_default_str();
}

pointcloud::NeighbourhoodOptions neighbourhoodOptions(const NeighbourhoodArgs& args,
                                                      const Cli& cli) {
  pointcloud::NeighbourhoodOptions o;
  o.k = args.k;
  o.candidates = args.candidates;
  o.maxAngle = args.maxAngleDeg * M_PI / 180.0;
  pointcloud::validate(o);
  o.threads = cli.threads;
  o.progress = cli.progress();
  return o;
}

}  // namespace pf::cli
