#pragma once
// The report page (report.html) and its figures (report.json), written from ReportInputs by
// `pointfan report DIR --out OUT` and by `pointfan demo` (into its own folder): the verdict
// first (report_summary.h), then the viewer, registration, metrics, modelling, Figure 7,
// Table 1 and the robustness sweep. The page is a mustache template
// (apps/pointfan/templates/report.html.mustache, embedded in the program) filled from a JSON
// context of display strings.

#include "apps/pointfan/report_inputs.h"

#include "pointcloud/progress.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace pf::cli {

/// How the page is written.
struct ReportOptions {
  std::string title = "pointfan: point clouds against reconstructed meshes";
  bool viewer = true;  ///< the interactive 3D viewer (OUT/viewer/) of the reference and candidates
  /// "report" and the share done, between the parts of the page; stops the work (Cancelled)
  /// when it returns false, as after Ctrl-C.
  ProgressCallback progress;
};

/// What writeReport wrote.
struct ReportResult {
  nlohmann::json json;     ///< report.json's content
  std::size_t copied = 0;  ///< pictures copied from the inputs' folder beside the page
};

/// Writes OUT/report.html and OUT/report.json (`summary`, `summary_order`, `summary_best`,
/// `summary_seconds`, `sources`, `viewer`), the distance histograms (OUT/plots/*.svg), the
/// viewer (OUT/viewer/) and, when OUT is not inputs.dir, copies of every picture and linked page
/// the page shows, so that OUT works when copied elsewhere. Each file is written atomically;
/// report.html last. `out` must exist.
ReportResult writeReport(const ReportInputs& inputs, const std::filesystem::path& out,
                         const ReportOptions& options = {});

/// report.html from a template context (the JSON the sections build): renders `templateText`
/// with kainjow mustache. Exposed for the tests of the template.
std::string renderTemplate(const std::string& templateText, const nlohmann::json& context);

}  // namespace pf::cli
