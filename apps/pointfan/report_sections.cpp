#include "apps/pointfan/report_sections.h"

#include "apps/pointfan/line_plot.h"
#include "apps/pointfan/report.h"
#include "apps/pointfan/report_table1.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/io.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

std::string number(const nlohmann::json& j, const char* key, const char* format = "%.4g") {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return "-";
  return formatNumber(j[key].get<double>(), format);
}

std::string viewSuffix(int v) {
  char text[16];
  std::snprintf(text, sizeof text, "-v%02d-", v);
  return text;
}

// Evaluated candidates in the order every section shows them: the fans first, then by name.
std::vector<std::string> candidateOrder(const nlohmann::json& candidates) {
  std::vector<std::string> names;
  for (const auto& [name, c] : candidates.items()) names.push_back(name);
  std::stable_partition(names.begin(), names.end(),
                        [](const std::string& n) { return n == "fans"; });
  return names;
}

// Per view, a group of picture cards, one per (label, STEM): STEM-vNN-KIND.png under `dir`.
nlohmann::json viewGroups(PageFiles& files, const fs::path& dir,
                          const std::vector<std::pair<std::string, std::string>>& stems, int views,
                          const std::string& kind) {
  nlohmann::json groups = nlohmann::json::array();
  for (int v = 0; v < views; ++v) {
    nlohmann::json cards = nlohmann::json::array();
    for (const auto& [label, stem] : stems)
      cards.push_back(
          {{"name", label}, {"src", files.picture(dir / (stem + viewSuffix(v) + kind))}});
    groups.push_back({{"view", v}, {"open", v == 0}, {"cards", cards}});
  }
  return groups;
}

double percentile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return NAN;
  const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

// The distance histograms: one SVG per candidate over a common range, so that the bars compare
// across candidates: three times the F-score threshold (the threshold a third of the way, the
// share left of it is the F-score's precision), else the median of the candidates' 95th
// percentiles. A range set by the worst candidate would squeeze the good ones into one bar.
nlohmann::json histograms(const ReportInputs& in, PageFiles& files,
                          const std::vector<std::string>& names, nlohmann::json& section) {
  const auto& candidates = in.evaluation->json["candidates"];
  std::vector<std::pair<std::string, std::vector<double>>> distances;
  std::vector<double> p95s;
  double threshold = 0;
  for (const auto& name : names) {
    const fs::path ply = in.evalDir / (name + "-distances.ply");
    std::error_code ec;
    if (in.evalDir.empty() || !fs::is_regular_file(ply, ec)) continue;
    const auto cloud = pointcloud::readPointCloud(ply);
    const auto* d = cloud.scalar("distance");
    if (!d || d->values.empty()) continue;
    p95s.push_back(percentile(d->values, 0.95));
    const auto& c = candidates[name];
    if (c.contains("fscore_threshold") && c["fscore_threshold"].is_number())
      threshold = std::max(threshold, c["fscore_threshold"].get<double>());
    distances.emplace_back(name, d->values);
  }
  double range = threshold > 0 ? 3 * threshold : percentile(p95s, 0.5);
  nlohmann::json plots = nlohmann::json::array();
  if (distances.empty()) return plots;
  if (!(range > 0)) range = 1;
  std::error_code ec;
  fs::create_directories(files.out / "plots", ec);
  for (const auto& [name, values] : distances) {
    const auto& c = candidates[name];
    HistogramPlot h;
    h.title = name;
    h.xLabel = "distance to the reference (model units)";
    h.yLabel = "share of points (%)";
    h.xMax = range;
    h.shares = histogramShares(values, range, 40, h.overflow);
    double mean = 0;
    std::size_t n = 0;
    for (double v : values)
      if (std::isfinite(v)) mean += v, ++n;
    h.note = std::to_string(n) + " points, mean " + formatNumber(n ? mean / double(n) : NAN) +
             ", 95th percentile " + formatNumber(percentile(values, 0.95));
    if (c.contains("fscore_threshold") && c["fscore_threshold"].is_number()) {
      h.marker = c["fscore_threshold"].get<double>();
      h.markerLabel = "F-score threshold";
    }
    const fs::path rel = fs::path("plots") / (name + "-distances.svg");
    pointcloud::writeTextFileAtomically(files.out / rel, histogramSvg(h));
    plots.push_back({{"name", name}, {"src", rel.generic_string()}});
  }
  section["histogram_range"] = formatNumber(range);
  section["histogram_range_is_threshold"] = threshold > 0;
  return plots;
}

}  // namespace

std::string PageFiles::picture(const fs::path& rel) {
  std::error_code ec;
  if (rel.empty() || !fs::is_regular_file(dir / rel, ec)) return "";
  copies.push_back(rel);
  return rel.generic_string();
}

std::string PageFiles::folder(const fs::path& folder) {
  std::error_code ec;
  const fs::path canonicalDir = fs::weakly_canonical(dir, ec);
  const fs::path canonical = fs::weakly_canonical(folder, ec);
  fs::path rel = canonical.lexically_relative(canonicalDir);
  const bool inside = !rel.empty() && *rel.begin() != "..";
  if (inside) {
    if (!fs::equivalent(dir, out, ec)) {
      // Its pages and pictures, not its meshes and runs.
      for (fs::recursive_directory_iterator it(folder, ec), end; !ec && it != end;
           it.increment(ec)) {
        const std::string ext = it->path().extension().string();
        if (it->is_regular_file(ec) &&
            (ext == ".html" || ext == ".svg" || ext == ".png" || ext == ".css" || ext == ".js"))
          copies.push_back(rel / it->path().lexically_relative(folder));
      }
    }
    return rel.generic_string();
  }
  rel = canonical.lexically_relative(fs::weakly_canonical(out, ec));
  return (rel.empty() ? canonical : rel).generic_string();
}

std::string markdownCodeToHtml(const std::string& text) {
  std::string out;
  bool code = false;
  for (char c : text) {
    if (c == '`') {
      out += code ? "</code>" : "<code>";
      code = !code;
    } else {
      out += htmlEscape(std::string(1, c));
    }
  }
  if (code) out += "</code>";
  return out;
}

nlohmann::json pipelineSection(const ReportInputs& in) {
  if (!in.pipeline) return nullptr;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& s : in.pipeline->json["pipeline"])
    rows.push_back({{"step", s.value("step", std::string())},
                    {"command", s.value("command", std::string())},
                    {"status", s.value("status", std::string())},
                    {"seconds", number(s, "seconds", "%.2f")}});
  return {{"rows", rows}};
}

nlohmann::json mergeSection(const ReportInputs& in) {
  if (!in.merge) return nullptr;
  const auto& m = in.merge->json;
  const nlohmann::json errors =
      in.pipeline ? in.pipeline->json.value("registration_errors", nlohmann::json::array())
                  : nlohmann::json::array();
  nlohmann::json scans = nlohmann::json::array();
  std::size_t i = 0;
  for (const auto& sc : m["scans"]) {
    nlohmann::json row = {{"file", fs::path(sc.value("file", std::string())).filename().string()},
                          {"points", number(sc, "points", "%.0f")},
                          {"rmse", number(sc, "rmse")},
                          {"fitness", number(sc, "fitness", "%.3f")}};
    if (i < errors.size()) {
      row["start"] = number(errors[i], "start_rotation_deg", "%.3f") + " / " +
                     number(errors[i], "start_translation");
      row["final"] =
          number(errors[i], "rotation_deg", "%.3f") + " / " + number(errors[i], "translation");
    }
    scans.push_back(row);
    ++i;
  }
  const nlohmann::json seconds = m.value("seconds", nlohmann::json::object());
  return {{"points_in", number(m, "points_in", "%.0f")},
          {"overlap_points", number(m, "overlap_points", "%.0f")},
          {"points_out", number(m, "points_out", "%.0f")},
          {"converged", m.value("converged", false) ? "yes" : "no"},
          {"scans", scans},
          {"has_errors", !errors.empty()},
          {"registration", number(seconds, "registration", "%.2f")},
          {"merge", number(seconds, "merge", "%.2f")},
          {"overlap_smoothing", number(seconds, "overlap_smoothing", "%.2f")},
          {"overlap_reduction", number(seconds, "overlap_reduction", "%.2f")}};
}

nlohmann::json metricsSection(const ReportInputs& in, PageFiles& files) {
  if (!in.evaluation) return nullptr;
  const auto& ev = in.evaluation->json;
  const auto& candidates = ev["candidates"];
  const std::vector<std::string> names = candidateOrder(candidates);
  nlohmann::json section = {
      {"reference", in.reference.empty() ? std::string("(not recorded)") : in.reference.string()},
      {"views", ev.value("views", 0)},
      {"psnr_cap", number(ev, "psnr_cap_db", "%.0f")}};
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& name : names) {
    const auto& c = candidates[name];
    rows.push_back({{"name", name},
                    {"psnr", number(c, "psnr", "%.2f")},
                    {"ssim", number(c, "ssim", "%.4f")},
                    {"depth_rmse", number(c, "depth_rmse")},
                    {"normal_error", number(c, "normal_error_deg", "%.2f")},
                    {"coverage", number(c, "coverage", "%.4f")},
                    {"silhouette_iou", number(c, "silhouette_iou", "%.4f")},
                    {"chamfer", number(c, "chamfer")},
                    {"hausdorff", number(c, "hausdorff")},
                    {"fscore", number(c, "fscore", "%.4f")}});
  }
  section["rows"] = rows;
  const fs::path rel = in.evalDir.empty() ? fs::path() : in.evalDir.lexically_relative(in.dir);
  std::vector<std::pair<std::string, std::string>> shaded = {{"reference", "reference"}}, diffs;
  for (const auto& name : names) shaded.emplace_back(name, name), diffs.emplace_back(name, name);
  const int views = ev.value("views", 0);
  if (!rel.empty()) {
    section["pictures"] = viewGroups(files, rel, shaded, views, "shaded.png");
    section["differences"] = viewGroups(files, rel, diffs, views, "shaded-diff.png");
  }
  section["histograms"] = histograms(in, files, names, section);
  for (const char* key : {"pictures", "differences", "histograms"})
    section[std::string("has_") + key] = section.contains(key) && !section[key].empty();
  return section;
}

nlohmann::json modellingSection(const ReportInputs& in, PageFiles& files) {
  if (in.modelling.empty()) return nullptr;
  const fs::path images = in.modelling.lexically_relative(in.dir) / "images";
  return {{"views",
           viewGroups(
               files, images,
               {{"fans", "0-fans"}, {"edited", "1-edited-fans"}, {"CSG difference", "2-csg-fans"}},
               4, "shaded.png")}};
}

nlohmann::json figure7Section(const ReportInputs& in, PageFiles& files) {
  if (in.figure7.empty()) return nullptr;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& [label, found] : {std::pair{"M<sub>d</sub> alone", &*in.figure7Distances},
                                     std::pair{"full M", &*in.figure7Information}}) {
    const auto& j = found->json;
    rows.push_back(
        {{"weights_html", label},
         {"kept", number(j, "points_out", "%.0f") + " of " + number(j, "points_in", "%.0f")},
         {"mean", number(j, "fan_distance_mean")},
         {"p95", number(j, "fan_distance_p95")},
         {"max", number(j, "fan_distance_max")}});
  }
  const fs::path images = in.figure7.lexically_relative(in.dir) / "images";
  return {
      {"rows", rows},
      {"views", viewGroups(files, images,
                           {{"M_d alone", "0-distances-fans"}, {"full M", "1-information-fans"}}, 4,
                           "shaded.png")}};
}

nlohmann::json table1Section(const ReportInputs& in, PageFiles& files) {
  if (!in.table1) return nullptr;
  const Table1Layout layout = table1Layout(in.table1->json);
  auto rows = [](const std::vector<Table1Layout::Row>& from) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& r : from) {
      nlohmann::json cells = nlohmann::json::array();
      for (const auto& c : r.cells) cells.push_back({{"text", c}});
      out.push_back({{"method", r.method},
                     {"settings", r.settings},
                     {"paper", r.paper},
                     {"cells", cells},
                     {"exponent", r.exponent}});
    }
    return out;
  };
  nlohmann::json sizes = nlohmann::json::array();
  for (auto n : layout.sizes) sizes.push_back(std::to_string(n));
  const fs::path dir = in.table1->path.parent_path().lexically_relative(in.dir);
  nlohmann::json paper = nlohmann::json::array();
  for (const auto& r : in.table1->json.value("paper", paperTable1()))
    paper.push_back({{"method", r.value("method", std::string())},
                     {"points", std::to_string(r.value("points", 0))},
                     {"computer", r.value("computer", std::string())},
                     {"time", r.value("time", std::string())}});
  return {{"description_html", markdownCodeToHtml(layout.description)},
          {"sizes", sizes},
          {"times", rows(layout.times)},
          {"speedups", rows(layout.speedups)},
          {"parameters", rows(layout.parameters)},
          {"plot", files.picture(dir / "table1.svg")},
          {"paper_rows", paper}};
}

nlohmann::json runsSection(const ReportInputs& in) {
  if (in.runs.empty()) return nullptr;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : in.runs) {
    const auto& j = r.json;
    const bool fans = !j.contains("method");
    std::string method = fans ? "fans" : j.value("method", std::string());
    if (j.contains("settings") && j["settings"].is_string())
      method += " (" + j["settings"].get<std::string>() + ")";
    rows.push_back(
        {{"file", r.path.lexically_relative(in.dir).generic_string()},
         {"method", method},
         {"points", number(j, "points", "%.0f")},
         {"faces", number(j, fans ? "triangles" : "faces", "%.0f")},
         {"seconds", formatNumber(methodSeconds(j), "%.3f")},
         {"total", number(j.value("seconds", nlohmann::json::object()), "total", "%.3f")}});
  }
  return {{"rows", rows}};
}

nlohmann::json sweepSection(const ReportInputs& in, PageFiles& files) {
  if (in.sweep.empty()) return nullptr;
  const std::string link = files.folder(in.sweep);
  std::vector<fs::path> plots;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(in.sweep / "plots", ec))
    if (entry.path().filename().string().find("-fscore.svg") != std::string::npos)
      plots.push_back(entry.path().filename());
  std::sort(plots.begin(), plots.end());
  nlohmann::json srcs = nlohmann::json::array();
  for (const auto& p : plots)
    srcs.push_back(
        {{"src", (fs::path(link) / "plots" / p).generic_string()}, {"name", p.stem().string()}});
  return {{"link", (fs::path(link) / "index.html").generic_string()}, {"plots", srcs}};
}

}  // namespace pf::cli
