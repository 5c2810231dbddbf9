#pragma once
// What `pointfan demo` records of its run beside its results (DIR/pipeline.json), for the page
// that `pointfan report` builds from the folder (apps/pointfan/report_page.h): the steps with
// their command lines, the registration errors against the virtual scanner's truth and where
// the reference, the sweep and the paper's figures are. Everything else on the page comes from
// the steps' own JSON files.

#include "apps/pointfan/demo_pipeline.h"

#include <nlohmann/json.hpp>

#include <filesystem>

namespace pf::cli {

/// What the demo knows beside its steps' figures.
struct DemoRecord {
  std::filesystem::path reference;  ///< the reference mesh of the metrics; empty = none
  /// Per scan: scan, start_rotation_deg, start_translation, rotation_deg, translation (empty
  /// without virtual scans, whose true poses are known).
  nlohmann::json registration = nlohmann::json::array();
  std::filesystem::path sweep;    ///< a `pointfan sweep` folder to link and show; empty = none
  std::filesystem::path figures;  ///< a `pointfan figures` folder to link; empty = none
};

/// pipeline.json: `pipeline` (per step: step, command, status, seconds), `registration_errors`
/// and, where known, `reference`, `sweep` and `figures` as absolute paths.
nlohmann::json demoPipelineJson(const Pipeline& pipeline, const DemoRecord& record);

}  // namespace pf::cli
