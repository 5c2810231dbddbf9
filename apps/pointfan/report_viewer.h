#pragma once
// What the report's interactive viewer (apps/pointfan/viewer.h) shows: the reference, the fans
// and each baseline mesh of the evaluation, with their distances to the reference, seen first
// from the evaluation's first camera.

#include "apps/pointfan/report_inputs.h"
#include "apps/pointfan/viewer.h"

#include <nlohmann/json.hpp>

#include <vector>

namespace pf::cli {

/// The viewer's models: the reference (when known), the fans, then every candidate made by
/// `pointfan reconstruct` (by name), each with its NAME-distances.ply when evaluate wrote it.
/// Candidates whose file is no longer there are left out. Empty without an evaluation.
std::vector<ViewerModel> reportViewerModels(const ReportInputs& inputs);

/// The camera of the evaluation's first view (eval::orbitCameras around the reference's bounding
/// box with evaluate's views and image size) as {"eye", "target", "up", "fov_deg", "width",
/// "height"} in model coordinates; null without a reference. The size is evaluate's `size`, else
/// that of its first picture (reference-v00-shaded.png), else 512.
nlohmann::json evaluationCamera(const ReportInputs& inputs);

}  // namespace pf::cli
