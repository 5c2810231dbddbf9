#pragma once
// The one-line descriptions of the commands that need a module beyond the core (see
// apps/pointfan/CMakeLists.txt, PF_NEEDS_*): pointfan-modules registers each command with its
// line here (cmd_NAME.cpp), and the lean `pointfan` lists the same lines in its --help without
// starting pointfan-modules.

#include <string_view>

namespace pf::cli {

/// A command's name and its one-line description for --help.
struct CommandSummary {
  const char* name;
  const char* description;
};

/// Every command that needs a module beyond the core, with its description.
inline constexpr CommandSummary kModuleCommands[] = {
    {"scan",
     "Virtual range scanner (Embree): range-grid PLY scans of MESH from views around it, "
     "with scanner artifacts (noise, outliers, missing patches, density falloff, pose errors), "
     "truth.conf (true poses) and scans.conf (perturbed poses)"},
    {"merge",
     "Register range scans (pairwise ICP + pose graph, or coarse FPFH alignment) and merge "
     "them into one cloud, smoothing and reducing only where scans overlap"},
    {"reconstruct",
     "Reconstruct a mesh with a baseline method: cgal-delaunay (3D Delaunay + advancing front), "
     "cgal-alpha (alpha shapes), cgal-poisson, pcl-gp3 (greedy projection), pcl-hoppe (Hoppe "
     "et al. 1992), open3d-bpa (ball pivoting), open3d-tsdf (volumetric, from a .conf of range "
     "images)"},
    {"render",
     "Embree images of meshes, fans and point clouds (as splats): shaded, depth "
     "(16-bit PNG and preview) and normals, from views on a ring plus top and bottom"},
    {"evaluate",
     "Image metrics (PSNR, SSIM, depth RMSE, normal error, coverage, silhouette IoU), "
     "geometric metrics (Chamfer, Hausdorff, F-score, normal angles) and the topology of mesh "
     "candidates (components, boundary loops, non-manifold edges and vertices, Euler "
     "characteristic, genus, self-intersections) against a reference mesh; point clouds are "
     "rendered as splats"},
    {"table1", "The paper's Table 1 (fans against mesh generation) on this machine"},
    {"demo", "The whole workbench on the default data, written up as report.html"},
    {"sweep",
     "Robustness sweep: for each scanner artifact (noise, outliers, missing patches, density "
     "falloff, misregistration) a ladder of levels, at each level scans merged and the fans and "
     "every baseline evaluated against the reference; sweep.json, one SVG per metric, a page"},
    {"figures", "The paper's figures regenerated on today's data: DIR/index.html and the images"},
    {"report",
     "The report page (report.html, report.json) rebuilt from the JSON and PLY files of earlier "
     "evaluate, table1, merge, reconstruct and fans runs in a folder"},
};

/// The description of module command `name` in kModuleCommands; empty for another name (the
/// test cli_test's LeanHelpIsTheModulesProgramsHelp catches a command left out of the table).
constexpr std::string_view moduleCommandDescription(std::string_view name) {
  for (const auto& c : kModuleCommands)
    if (name == c.name) return c.description;
  return {};
}

}  // namespace pf::cli
