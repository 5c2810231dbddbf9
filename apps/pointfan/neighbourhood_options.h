#pragma once
// The neighbourhood options (Linsen 2001, Section 3) that `fans`, `normals` and `smooth`
// share: one definition of --k, --candidates and --max-angle-deg, their help texts, defaults
// (the core's) and checks (the core's pointcloud::validate, so Python refuses the same values
// with the same words).

#include "apps/pointfan/cli.h"

#include "pointcloud/neighbourhood.h"

#include <cmath>

namespace pf::cli {

/// --k, --candidates and --max-angle-deg as given on the command line; the defaults are
/// pointcloud::NeighbourhoodOptions' (k 8, candidates 0 = 3k, 90 degrees).
struct NeighbourhoodArgs {
  int k = pointcloud::NeighbourhoodOptions{}.k;
  int candidates = pointcloud::NeighbourhoodOptions{}.candidates;
  double maxAngleDeg = pointcloud::NeighbourhoodOptions{}.maxAngle * 180.0 / M_PI;
};

/// Adds --k, --candidates and --max-angle-deg to `cmd`, writing into `args` (which must
/// outlive the parse).
void addNeighbourhoodOptions(CLI::App& cmd, NeighbourhoodArgs& args);

/// The core's options for `args`, with --threads and the progress bar of `cli`. Throws
/// InputError with pointcloud::validate's message (e.g. "k = 300: must be 3 to 255") for
/// values the core refuses; called before the input is read.
pointcloud::NeighbourhoodOptions neighbourhoodOptions(const NeighbourhoodArgs& args,
                                                      const Cli& cli);

}  // namespace pf::cli
