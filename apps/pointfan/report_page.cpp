#include "apps/pointfan/report_page.h"

#include "apps/pointfan/report.h"
#include "apps/pointfan/report_sections.h"
#include "apps/pointfan/report_summary.h"
#include "apps/pointfan/report_templates.h"
#include "apps/pointfan/report_viewer.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/progress.h"

#include <kainjow/mustache.hpp>

#include <algorithm>
#include <fstream>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

namespace mustache = kainjow::mustache;

// The context as mustache data: objects, lists, strings and booleans as they are; numbers as
// text (the sections format their figures themselves; this is for counts); null as false, so
// that {{#section}} leaves out a section that is not there.
mustache::data toMustache(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::object: {
      mustache::data d{mustache::data::type::object};
      for (const auto& [key, value] : j.items()) d.set(key, toMustache(value));
      return d;
    }
    case nlohmann::json::value_t::array: {
      mustache::data d{mustache::data::type::list};
      for (const auto& value : j) d.push_back(toMustache(value));
      return d;
    }
    case nlohmann::json::value_t::string:
      return mustache::data(j.get<std::string>());
    case nlohmann::json::value_t::boolean:
      return mustache::data(j.get<bool>());
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
      return mustache::data(std::to_string(j.get<long long>()));
    case nlohmann::json::value_t::number_float:
      return mustache::data(formatNumber(j.get<double>()));
    default:
      return mustache::data(false);
  }
}

// The verdict table: per method its cells in the columns' order, the best of each ranked
// column marked.
nlohmann::json summarySection(const nlohmann::json& summary, const nlohmann::json& best) {
  if (summary.empty()) return nullptr;
  nlohmann::json headings = nlohmann::json::array();
  for (const auto& col : summaryColumns())
    headings.push_back(
        {{"text", col.heading},
         {"hint", std::string(col.key) == "speedup" ? "its seconds / the fans' seconds"
                  : col.higherIsBetter              ? "higher is better"
                                                    : "lower is better"}});
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& name : summaryOrder(summary)) {
    const auto& row = summary[name];
    nlohmann::json cells = nlohmann::json::array();
    for (const auto& col : summaryColumns()) {
      const bool has = row.contains(col.key);
      bool isBest = false;
      if (best.contains(col.key))
        for (const auto& b : best[col.key]) isBest = isBest || b == name;
      cells.push_back({{"text", has ? formatNumber(row[col.key].get<double>(), col.format) : "-"},
                       {"best", isBest}});
    }
    rows.push_back({{"name", name}, {"cells", cells}});
  }
  return {{"headings", headings}, {"rows", rows}, {"seconds_meaning", kSummarySecondsMeaning}};
}

// The files each part of the page was made from, relative to the inputs' folder.
nlohmann::json sources(const ReportInputs& in) {
  nlohmann::json s = nlohmann::json::object();
  auto add = [&](const char* key, const std::optional<FoundJson>& f) {
    if (f) s[key] = f->path.lexically_relative(in.dir).generic_string();
  };
  add("pipeline", in.pipeline);
  add("evaluate", in.evaluation);
  add("table1", in.table1);
  add("merge", in.merge);
  add("figure7_distances", in.figure7Distances);
  add("figure7_information", in.figure7Information);
  for (const auto& [name, f] : in.timings)
    s["timings"][name] = f.path.lexically_relative(in.dir).generic_string();
  if (!in.reference.empty()) s["reference"] = in.reference.string();
  return s;
}

void copyInto(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::create_directories(to.parent_path(), ec);
  std::ifstream in(from, std::ios::binary);
  if (!in) throw InputError(from.string() + ": cannot be read");
  pointcloud::AtomicFile file(to);
  char buffer[1 << 16];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0)
    file.write(buffer, static_cast<std::size_t>(in.gcount()));
  file.commit();
}

}  // namespace

std::string renderTemplate(const std::string& templateText, const nlohmann::json& context) {
  mustache::mustache page(templateText);
  if (!page.is_valid()) throw std::logic_error("report template: " + page.error_message());
  return page.render(toMustache(context));
}

ReportResult writeReport(const ReportInputs& in, const fs::path& out,
                         const ReportOptions& options) {
  PageFiles files{in.dir, out, {}};
  ReportResult result;
  const nlohmann::json summary = reportSummary(in);
  const nlohmann::json best = summaryBest(summary);
  result.json["summary"] = summary;
  result.json["summary_order"] = summaryOrder(summary);
  result.json["summary_best"] = best;
  result.json["summary_seconds"] = kSummarySecondsMeaning;
  result.json["sources"] = sources(in);

  nlohmann::json context = {{"title", options.title}, {"dir", in.dir.string()}};
  context["summary"] = summarySection(summary, best);
  context["pipeline"] = pipelineSection(in);
  context["merge"] = mergeSection(in);
  reportProgress(options.progress, "report", 0.1);
  context["metrics"] = metricsSection(in, files);
  reportProgress(options.progress, "report", 0.3);
  context["modelling"] = modellingSection(in, files);
  context["figure7"] = figure7Section(in, files);
  context["table1"] = table1Section(in, files);
  context["runs"] = runsSection(in);
  context["sweep"] = sweepSection(in, files);
  if (!in.figures.empty())
    context["figures_link"] = (fs::path(files.folder(in.figures)) / "index.html").generic_string();

  // The 3D viewer of the reference, the fans and the baselines, from the first camera of the
  // pictures. A viewer that cannot be written (a mesh gone, three.js missing) is said on the
  // page and in report.json; the rest of the page stands without it.
  reportProgress(options.progress, "report", 0.4);
  const auto models = options.viewer ? reportViewerModels(in) : std::vector<ViewerModel>();
  if (!models.empty()) {
    try {
      const nlohmann::json manifest = writeViewer(out, models, evaluationCamera(in));
      result.json["viewer"] = manifest;
      context["viewer_html"] = viewerHtml(manifest);
    } catch (const Cancelled&) {
      throw;
    } catch (const std::exception& e) {
      result.json["viewer_error"] = e.what();
      context["viewer_error"] = e.what();
    }
  }

  std::error_code ec;
  if (!fs::equivalent(in.dir, out, ec)) {
    std::sort(files.copies.begin(), files.copies.end());
    files.copies.erase(std::unique(files.copies.begin(), files.copies.end()), files.copies.end());
    for (std::size_t i = 0; i < files.copies.size(); ++i) {
      reportProgress(options.progress, "report",
                     0.7 + 0.3 * double(i) / double(files.copies.size()));
      copyInto(in.dir / files.copies[i], out / files.copies[i]);
    }
    result.copied = files.copies.size();
  }
  reportProgress(options.progress, "report", 1.0);
  pointcloud::writeTextFileAtomically(out / "report.json", result.json.dump(2) + "\n");
  pointcloud::writeTextFileAtomically(out / "report.html",
                                      renderTemplate(std::string(reportPageTemplate()), context));
  return result;
}

}  // namespace pf::cli
