#pragma once
// The verdict the report opens with: for each evaluated method (the fans and every baseline at
// each of its settings) its seconds, the speed-up of the fans over it and how close it comes to
// the reference, with the best value of each column.

#include "apps/pointfan/report_inputs.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace pf::cli {

/// A column of the summary: its report.json key, its heading and which way is better.
struct SummaryColumn {
  const char* key;
  const char* heading;
  bool higherIsBetter;
  const char* format;  ///< printf format of its cells
};

/// The columns in the order shown: seconds, speedup, psnr, ssim, chamfer, fscore, coverage.
/// `speedup` is not ranked (it restates `seconds` relative to the fans).
const std::vector<SummaryColumn>& summaryColumns();

/// What the summary's `seconds` are, for the caption and report.json.
extern const char* const kSummarySecondsMeaning;

/// report.json's `summary`: per evaluated candidate of `inputs.evaluation`, `psnr`, `ssim`,
/// `chamfer`, `fscore`, `coverage` as evaluate wrote them (candidates.NAME.*), `seconds` of the
/// run that made it (methodSeconds of its reconstruct or fans JSON: seconds.library of a
/// baseline, the fans' computation without reading and writing) and `speedup` = its seconds /
/// the fans' seconds. A figure that is not known is left out. Empty without an evaluation.
nlohmann::json reportSummary(const ReportInputs& inputs);

/// The summary's rows in the order shown: the fans first, then by name.
std::vector<std::string> summaryOrder(const nlohmann::json& summary);

/// Per ranked column key, the methods holding its best value (ties all marked).
nlohmann::json summaryBest(const nlohmann::json& summary);

}  // namespace pf::cli
