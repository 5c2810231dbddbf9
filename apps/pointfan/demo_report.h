#pragma once
// The page `pointfan demo` writes (report.html): the pipeline, registration and merging, the
// metrics and pictures against the reference, the modelling examples, the paper's Figure 7
// and the timing table, from the steps' figures and the images in the output folder.

#include "apps/pointfan/demo_pipeline.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace pf::cli {

/// `v` printed with the printf `format`, or "-" when it is not finite.
std::string formatNumber(double v, const char* format = "%.4g");

/// What the demo's page shows, beside the steps themselves.
struct DemoReport {
  std::filesystem::path dir;         ///< the output folder; images are linked relative to it
  std::filesystem::path reference;   ///< the reference mesh of the metrics; empty = none
  StepId merge;                      ///< the registration and merge
  std::optional<StepId> evaluation;  ///< the metrics against the reference, when it ran
  std::optional<StepId> table;       ///< the timing table, when it ran
  /// Figure 7's reductions by M_d alone and by the full M (read when figure7 is set).
  std::optional<StepId> figure7Distances, figure7Information;
  bool figure7 = false;   ///< both reductions, their fans and pictures succeeded
  bool modelled = false;  ///< the edit, the CSG difference, their fans and pictures succeeded
  /// The evaluated candidates, (name, file), in the columns' order.
  std::vector<std::pair<std::string, std::string>> candidates;
  /// Per scan: scan, start_rotation_deg, start_translation, rotation_deg, translation (empty
  /// without virtual scans, whose true poses are known).
  nlohmann::json registration = nlohmann::json::array();
  /// A robustness sweep's folder (`pointfan sweep --out`, holding sweep.json, index.html and
  /// plots/) to link and show; empty = none.
  std::filesystem::path sweep;
};

/// The HTML page of `report`, the steps of `pipeline` listed with their command lines, status
/// and seconds. Pictures are linked where their files exist in report.dir ("-" otherwise).
std::string demoReportHtml(const Pipeline& pipeline, const DemoReport& report);

}  // namespace pf::cli
