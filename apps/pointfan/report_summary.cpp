#include "apps/pointfan/report_summary.h"

#include "apps/pointfan/report_table1.h"

#include <algorithm>
#include <cmath>

namespace pf::cli {

const char* const kSummarySecondsMeaning =
    "seconds of the run that made the candidate, as Table 1 times it: a baseline's library "
    "calls alone (reconstruct's seconds.library: without converting its input, estimating the "
    "spacing or cleaning its mesh); the fans' whole computation (fans' seconds.total without "
    "seconds.read and seconds.write: neighbourhoods, normals, orientation, fans, duplicate "
    "removal)";

const std::vector<SummaryColumn>& summaryColumns() {
  static const std::vector<SummaryColumn> columns = {
      {"seconds", "seconds", false, "%.3f"},  {"speedup", "speed-up of the fans", false, "%.1fx"},
      {"psnr", "PSNR (dB)", true, "%.2f"},    {"ssim", "SSIM", true, "%.4f"},
      {"chamfer", "Chamfer", false, "%.4g"},  {"fscore", "F-score", true, "%.4f"},
      {"coverage", "coverage", true, "%.4f"},
  };
  return columns;
}

nlohmann::json reportSummary(const ReportInputs& inputs) {
  nlohmann::json summary = nlohmann::json::object();
  if (!inputs.evaluation) return summary;
  for (const auto& [name, c] : inputs.evaluation->json["candidates"].items()) {
    nlohmann::json row = nlohmann::json::object();
    for (const char* key : {"psnr", "ssim", "chamfer", "fscore", "coverage"})
      if (c.contains(key) && c[key].is_number()) row[key] = c[key];
    const auto t = inputs.timings.find(name);
    if (t != inputs.timings.end()) {
      const double s = methodSeconds(t->second.json);
      if (std::isfinite(s)) row["seconds"] = s;
    }
    summary[name] = row;
  }
  if (summary.contains("fans") && summary["fans"].contains("seconds")) {
    const double fans = summary["fans"]["seconds"].get<double>();
    for (auto& [name, row] : summary.items())
      if (fans > 0 && row.contains("seconds")) row["speedup"] = row["seconds"].get<double>() / fans;
  }
  return summary;
}

std::vector<std::string> summaryOrder(const nlohmann::json& summary) {
  std::vector<std::string> order;
  for (const auto& [name, row] : summary.items()) order.push_back(name);
  std::stable_partition(order.begin(), order.end(),
                        [](const std::string& n) { return n == "fans"; });
  return order;
}

nlohmann::json summaryBest(const nlohmann::json& summary) {
  nlohmann::json best = nlohmann::json::object();
  for (const auto& col : summaryColumns()) {
    if (std::string(col.key) == "speedup") continue;
    double value = col.higherIsBetter ? -INFINITY : INFINITY;
    for (const auto& [name, row] : summary.items())
      if (row.contains(col.key)) {
        const double v = row[col.key].get<double>();
        value = col.higherIsBetter ? std::max(value, v) : std::min(value, v);
      }
    if (!std::isfinite(value)) continue;
    best[col.key] = nlohmann::json::array();
    for (const auto& [name, row] : summary.items())
      if (row.contains(col.key) && row[col.key].get<double>() == value)
        best[col.key].push_back(name);
  }
  return best;
}

}  // namespace pf::cli
