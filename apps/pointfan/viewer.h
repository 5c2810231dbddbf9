#pragma once
// The report's interactive 3D viewer: the reference, the fans and each baseline side by side in
// WebGL canvases (three.js r111 from Debian's libjs-three) with one shared camera, written as a
// folder of plain files that works offline and opened as file:// (no fetch: every model is a
// <script> that assigns its base64 payload).

#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace pf::cli {

/// One model of the viewer.
struct ViewerModel {
  std::string name;  ///< shown under its canvas; unique among the models
  /// PLY (or any format pointfan reads) with triangles, or points only (shown as points).
  std::filesystem::path mesh;
  /// Optional (empty = none): NAME-distances.ply of `pointfan evaluate`, the candidate's vertices
  /// in the mesh's vertex order with the float property `distance` (unsigned distance to the
  /// reference, model units), shown as a colour map.
  std::filesystem::path distances;
};

/// How big the models may be in the browser. Larger models are decimated by vertex clustering
/// on a uniform grid (see writeViewer).
struct ViewerOptions {
  std::size_t triangleBudget =
      250000;                        ///< triangles per model at most (software WebGL stays fluid)
  std::size_t pointBudget = 200000;  ///< points per model without faces at most
};

/// Writes OUT/viewer/: three.min.js and OrbitControls.js copied from Debian's libjs-three,
/// viewer.js and viewer.css, manifest.js, one models/NN-NAME.js per model (positions relative
/// to the common origin as float32, normals as int16, triangle indices, distances as float32,
/// base64) and index.html, a standalone page of the viewer. Models over the budget are decimated
/// by vertex clustering: a uniform grid whose cell grows by 1.25x from diagonal / sqrt(budget)
/// until the triangles left (degenerate and duplicate ones removed) fit; a cluster's position,
/// normal and distance are the means of its vertices'. Meshes without normals get area-weighted
/// vertex normals (Phong shading as `pointfan render`). The folder is written beside OUT/viewer
/// and renamed onto it at the end. `embreeCamera` is {"eye": [3], "target": [3], "up": [3],
/// "fov_deg": vertical field of view in degrees, "width": w, "height": h} in model coordinates
/// (eval::lookAt and pointcloud::pinholeFromFov: the canvases take its aspect, and the button
/// "Embree view 0" and the URL hash #embree-view-0 show exactly its view), or null for a
/// view fitted to the models' bounding sphere. Returns the manifest: names, kind (triangles or
/// points), vertex and face counts before and after decimation, the budget and method, the
/// common origin and radius, the colour scale of the distances (0 to the 95th percentile of all
/// models' distances, model units) and the camera. Throws pf::InputError for no models, an empty
/// or repeated name, an unreadable or empty mesh, a distances file without `distance` or with
/// another vertex count, or a malformed camera; std::runtime_error when libjs-three is missing.
nlohmann::json writeViewer(const std::filesystem::path& out, const std::vector<ViewerModel>& models,
                           const nlohmann::json& embreeCamera, const ViewerOptions& options = {});

/// The HTML block (its <link> and <script> tags with paths relative to OUT) that shows the viewer
/// of `manifest` (writeViewer's result): toolbar (reset, "Embree view 0", Phong/flat shading,
/// wireframe, distance colours), one canvas per model in a grid that wraps to the window, the
/// colour legend with units, a caption with the decimation counts, and the message shown when
/// WebGL is unavailable.
std::string viewerHtml(const nlohmann::json& manifest);

}  // namespace pf::cli
