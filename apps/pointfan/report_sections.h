#pragma once
// The sections of the report page as template contexts (JSON of display strings, filled into
// apps/pointfan/templates/report.html.mustache): each from the figures of ReportInputs, with
// every picture it shows checked to exist and recorded for copying.

#include "apps/pointfan/report_inputs.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace pf::cli {

/// The files a page shows: pictures under the inputs' folder, linked relative to it, copied
/// beside the page when it is written elsewhere.
struct PageFiles {
  std::filesystem::path dir;                  ///< the inputs' folder
  std::filesystem::path out;                  ///< where the page goes
  std::vector<std::filesystem::path> copies;  ///< relative to dir: to copy to out when out != dir

  /// `rel` (a path under dir) as the page links it, recorded for copying; "" when missing.
  std::string picture(const std::filesystem::path& rel);
  /// A folder with its own page (a sweep, the paper's figures): its path relative to the page;
  /// when the page goes elsewhere and the folder is under dir, its pages and pictures are copied.
  std::string folder(const std::filesystem::path& folder);
};

/// The demo's steps: step, command, status, seconds. Null without the demo's pipeline.json.
nlohmann::json pipelineSection(const ReportInputs& inputs);
/// Registration and merging: the counts, per-scan figures and registration errors. Null
/// without a merge.
nlohmann::json mergeSection(const ReportInputs& inputs);
/// The metrics table of every candidate, the pictures from the same cameras (per view), the
/// differences and the distance histograms (written as SVG to out/plots/). Null without an
/// evaluation.
nlohmann::json metricsSection(const ReportInputs& inputs, PageFiles& files);
/// Section 6's modelling pictures. Null without them.
nlohmann::json modellingSection(const ReportInputs& inputs, PageFiles& files);
/// The paper's Figure 7: M_d alone against the full M. Null without both reductions.
nlohmann::json figure7Section(const ReportInputs& inputs, PageFiles& files);
/// Table 1 in the paper's layout (report_table1.h), its plot and the paper's rows as printed.
/// Null without table1.json.
nlohmann::json table1Section(const ReportInputs& inputs, PageFiles& files);
/// Every reconstruct and fans run found: its JSON, method (and settings), points, output size
/// and seconds as the summary counts them. Null without runs.
nlohmann::json runsSection(const ReportInputs& inputs);
/// The robustness sweep: its page and F-score plots. Null without a sweep.
nlohmann::json sweepSection(const ReportInputs& inputs, PageFiles& files);

/// `text` escaped for HTML with `code` spans (Markdown backticks) as <code>.
std::string markdownCodeToHtml(const std::string& text);

}  // namespace pf::cli
