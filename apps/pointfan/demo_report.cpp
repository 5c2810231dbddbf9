#include "apps/pointfan/demo_report.h"

#include "apps/pointfan/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

std::string jsonNumber(const nlohmann::json& j, const std::string& key,
                       const char* format = "%.4g") {
  if (!j.contains(key) || !j[key].is_number()) return "-";
  return formatNumber(j[key].get<double>(), format);
}

// A picture-grid cell: the image at `rel` (relative to the report in `dir`), or "-" when
// missing.
std::string image(const fs::path& dir, const std::string& rel, int width) {
  if (!fs::exists(dir / rel)) return std::string("<td>-</td>");
  return "<td><img src=\"" + htmlEscape(rel) + "\" width=\"" + std::to_string(width) + "\" alt=\"" +
         htmlEscape(rel) + "\"></td>";
}

// Table rows of `render`'s shaded images, one row per view, one column per stem
// ("DIR/images/I-NAME"; the file is STEM-vNN-shaded.png).
std::string viewRows(const fs::path& dir, const std::vector<std::string>& stems, int views,
                     int width) {
  std::string rows;
  for (int v = 0; v < views; ++v) {
    char suffix[32];
    std::snprintf(suffix, sizeof suffix, "-v%02d-shaded.png", v);
    rows += "<tr><td>" + std::to_string(v) + "</td>";
    for (const auto& stem : stems) rows += image(dir, stem + suffix, width);
    rows += "</tr>\n";
  }
  return rows;
}

// The page's head, title and introduction, and the steps with their command lines.
void writeHeadAndPipeline(std::ostream& html, const Pipeline& pipeline) {
  html << "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>pointfan "
          "demo</title>\n"
       << "<style>body{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 "
          "1em;color:#222}"
          "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px "
          "8px;text-align:right}"
          "th{background:#f4f4f4}td:first-child,th:first-child{text-align:left}img{display:"
          "block}"
          ".grid "
          "td{padding:2px;text-align:center;font-size:12px}code{background:#f4f4f4;padding:1px "
          "4px}</style>\n"
       << "<script>window.addEventListener('load',()=>{const im=[...document.images];"
          "const bad=im.filter(i=>!(i.complete&&i.naturalWidth>0));"
          "document.body.dataset.images=im.length;document.body.dataset.imagesFailed=bad."
          "length;});</script>\n"
       << "</head><body>\n<h1>pointfan: point clouds against reconstructed meshes</h1>\n"
       << "<p>After L. Linsen, <i>Point Cloud Representation</i> (2001): a scanned object "
          "shown as triangle fans over "
          "angle-criterion neighbourhoods, with no mesh generation, compared with the "
          "reconstructions in use today.</p>\n";
  html << "<h2>Pipeline</h2>\n<table><tr><th>step</th><th>command</th><th>result</"
          "th><th>seconds</th></tr>\n";
  for (const auto& s : pipeline.steps())
    html << "<tr><td>" << htmlEscape(s.name) << "</td><td style=\"text-align:left\"><code>"
         << htmlEscape(s.commandLine()) << "</code></td><td>" << htmlEscape(s.result.describe())
         << "</td><td>" << formatNumber(s.result.wallSeconds, "%.2f") << "</td></tr>\n";
  html << "</table>\n";
}

// The merge's figures, with the registration errors per scan where the truth is known.
void writeMerge(std::ostream& html, const nlohmann::json& merge,
                const nlohmann::json& registration) {
  html << "<h2>Registration and merging</h2>\n<p>" << jsonNumber(merge, "points_in", "%.0f")
       << " scan points in, " << jsonNumber(merge, "overlap_points", "%.0f") << " in overlaps, "
       << jsonNumber(merge, "points_out", "%.0f")
       << " out after overlap smoothing and reduction; converged: "
       << (merge.value("converged", false) ? "yes" : "no") << ".</p>\n";
  if (merge.contains("scans")) {
    html << "<table><tr><th>scan</th><th>points</th><th>RMSE</th><th>fitness</th>";
    if (!registration.empty())
      html << "<th>start error (deg / units)</th><th>final error (deg / units)</th>";
    html << "</tr>\n";
    std::size_t i = 0;
    for (const auto& sc : merge["scans"]) {
      html << "<tr><td>"
           << htmlEscape(fs::path(sc.value("file", std::string())).filename().string())
           << "</td><td>" << jsonNumber(sc, "points", "%.0f") << "</td><td>"
           << jsonNumber(sc, "rmse") << "</td><td>" << jsonNumber(sc, "fitness", "%.3f") << "</td>";
      if (i < registration.size())
        html << "<td>" << formatNumber(registration[i]["start_rotation_deg"].get<double>(), "%.3f")
             << " / " << formatNumber(registration[i]["start_translation"].get<double>())
             << "</td><td>" << formatNumber(registration[i]["rotation_deg"].get<double>(), "%.3f")
             << " / " << formatNumber(registration[i]["translation"].get<double>()) << "</td>";
      html << "</tr>\n";
      ++i;
    }
    html << "</table>\n";
  }
  if (merge.contains("seconds"))
    html << "<p>Seconds: registration " << jsonNumber(merge["seconds"], "registration", "%.2f")
         << ", merge " << jsonNumber(merge["seconds"], "merge", "%.2f") << ", overlap smoothing "
         << jsonNumber(merge["seconds"], "overlap_smoothing", "%.2f") << ", overlap reduction "
         << jsonNumber(merge["seconds"], "overlap_reduction", "%.2f") << ".</p>\n";
}

// The metrics table against the reference and the picture grids from the same cameras.
void writeMetrics(std::ostream& html, const fs::path& dir, const fs::path& reference,
                  const ChildResult* evaluation,
                  const std::vector<std::pair<std::string, std::string>>& candidates) {
  if (evaluation && evaluation->ok()) {
    const auto& ev = evaluation->json;
    html << "<h2>Metrics against the reference</h2>\n<p>Reference: <code>"
         << htmlEscape(reference.string()) << "</code>, " << ev.value("views", 0)
         << " views. Image metrics on the shaded images (PSNR capped at "
         << jsonNumber(ev, "psnr_cap_db", "%.0f")
         << " dB); depth RMSE and normal error on pixels both hit; "
         << "Chamfer and Hausdorff from dense surface samples both ways; F-score at 0.5 % of "
            "the diagonal.</p>\n"
         << "<table><tr><th>candidate</th><th>PSNR</th><th>SSIM</th><th>depth "
            "RMSE</th><th>normal error (deg)</th>"
         << "<th>coverage</th><th>silhouette "
            "IoU</th><th>Chamfer</th><th>Hausdorff</th><th>F-score</th></tr>\n";
    for (const auto& [name, path] : candidates) {
      if (!ev["candidates"].contains(name)) continue;
      const auto& c = ev["candidates"][name];
      html << "<tr><td>" << htmlEscape(name) << "</td><td>" << jsonNumber(c, "psnr", "%.2f")
           << "</td><td>" << jsonNumber(c, "ssim", "%.4f") << "</td><td>"
           << jsonNumber(c, "depth_rmse") << "</td><td>"
           << jsonNumber(c, "normal_error_deg", "%.2f") << "</td><td>"
           << jsonNumber(c, "coverage", "%.4f") << "</td><td>"
           << jsonNumber(c, "silhouette_iou", "%.4f") << "</td><td>" << jsonNumber(c, "chamfer")
           << "</td><td>" << jsonNumber(c, "hausdorff") << "</td><td>"
           << jsonNumber(c, "fscore", "%.4f") << "</td></tr>\n";
    }
    html << "</table>\n";
    for (const char* kind : {"shaded", "shaded-diff"}) {
      html << "<h3>"
           << (std::string(kind) == "shaded" ? "Pictures from the same cameras"
                                             : "Difference to the reference")
           << "</h3>\n<table class=\"grid\"><tr><th>view</th>";
      if (std::string(kind) == "shaded") html << "<th>reference</th>";
      for (const auto& [name, path] : candidates) html << "<th>" << htmlEscape(name) << "</th>";
      html << "</tr>\n";
      for (int v = 0; v < ev.value("views", 0); ++v) {
        char suffix[16];
        std::snprintf(suffix, sizeof suffix, "-v%02d-", v);
        html << "<tr><td>" << v << "</td>";
        if (std::string(kind) == "shaded")
          html << image(dir, "eval/reference" + std::string(suffix) + "shaded.png", 160);
        for (const auto& [name, path] : candidates)
          html << image(dir, "eval/" + name + suffix + kind + ".png", 160);
        html << "</tr>\n";
      }
      html << "</table>\n";
    }
    html << "<h3>Distance to the reference (histograms)</h3>\n<table class=\"grid\"><tr>";
    for (const auto& [name, path] : candidates) html << "<th>" << htmlEscape(name) << "</th>";
    html << "</tr><tr>";
    for (const auto& [name, path] : candidates)
      html << image(dir, "eval/" + name + "-distances-histogram.png", 220);
    html << "</tr></table>\n<p>Per-point distances: <code>eval/NAME-distances.ply</code> (float "
            "property "
            "<code>distance</code>; opens in MeshLab and CloudCompare as a scalar field).</p>\n";
  } else if (evaluation) {
    html << "<h2>Metrics</h2><p>The evaluation " << htmlEscape(evaluation->describe()) << ": "
         << htmlEscape(evaluation->stderrTail) << "</p>\n";
  } else {
    html << "<h2>Metrics</h2><p>No reference mesh was given (<code>--reference</code>), so no "
            "metrics.</p>\n";
  }
}

// The modelling examples of Section 6: the edit and the CSG difference as fans.
void writeModelling(std::ostream& html, const fs::path& dir) {
  html << "<h2>Modelling (Section 6)</h2>\n<p>Multiresolution editing: <code>pointfan edit "
          "reduced.ply --level 0.1 --edit modelling/pull.json</code> reduces the cloud to 10 "
          "%, moves that level (the part around the point farthest from the centre, pulled "
          "out by 6 % of the diagonal with a smooth falloff) and reinserts the deleted points "
          "with their detail vectors in local frames. Point-cloud CSG: <code>pointfan csg "
          "reduced.ply modelling/sphere.ply --op difference</code> removes a sphere of "
          "points from the other end. Both results are shown as fans, from the same "
          "cameras as the unedited fans.</p>\n<table class=\"grid\"><tr><th>view</th>"
          "<th>fans</th><th>edited</th><th>CSG difference</th></tr>\n";
  html << viewRows(dir,
                   {"modelling/images/0-fans", "modelling/images/1-edited-fans",
                    "modelling/images/2-csg-fans"},
                   4, 240)
       << "</table>\n";
}

// The paper's Figure 7: M_d alone against the full M, figures and pictures.
void writeFigure7(std::ostream& html, const fs::path& dir, const nlohmann::json& distances,
                  const nlohmann::json& information) {
  html << "<h2>Information content: the paper's Figure 7 (Section 5.1)</h2>\n<p>The same "
          "cloud reduced to 42 % by the distance term M<sub>d</sub> alone (<code>pointfan "
          "reduce --keep 0.42 --weights d=1</code>) and by the full information content M "
          "(<code>--keep 0.42</code>: M<sub>d</sub> + M<sub>p</sub> + M<sub>c</sub> + "
          "M<sub>u</sub>), each measured as the distance from the original points to the "
          "triangle fans of the reduced cloud (<code>--measure</code>), and both shown as "
          "fans from the same cameras. The paper's claim: the full M keeps the fine detail "
          "that M<sub>d</sub> alone smooths away, so its distance is lower.</p>\n"
       << "<table><tr><th>weights</th><th>points kept</th><th>mean distance</th>"
          "<th>95th percentile</th><th>max</th></tr>\n";
  for (const auto& [name, j] :
       {std::pair{"M<sub>d</sub> alone", &distances}, std::pair{"full M", &information}})
    html << "<tr><td>" << name << "</td><td>" << jsonNumber(*j, "points_out", "%.0f") << " of "
         << jsonNumber(*j, "points_in", "%.0f") << "</td><td>"
         << jsonNumber(*j, "fan_distance_mean") << "</td><td>" << jsonNumber(*j, "fan_distance_p95")
         << "</td><td>" << jsonNumber(*j, "fan_distance_max") << "</td></tr>\n";
  html << "</table>\n<table class=\"grid\"><tr><th>view</th><th>M<sub>d</sub> alone</th>"
          "<th>full M</th></tr>\n";
  html << viewRows(dir, {"figure7/images/0-distances-fans", "figure7/images/1-information-fans"}, 4,
                   360)
       << "</table>\n";
}

// The timing table (table1/table1.json) with the paper's as printed.
void writeTiming(std::ostream& html, const fs::path& dir) {
  std::ifstream in(dir / "table1" / "table1.json");
  const auto t = nlohmann::json::parse(in);
  html << "<h2>Timing: the paper's Table 1 on this machine</h2>\n<p>"
       << htmlEscape(t["machine"].value("cpu", std::string())) << ", "
       << t["machine"].value("cores", 0)
       << " cores. Seconds of computing, each method in its own process. "
       << "Full table: <code>pointfan table1 --out "
          "DIR</code>.</p>\n<table><tr><th>method</th><th>points</th>"
       << "<th>seconds</th><th>status</th></tr>\n";
  for (const auto& r : t["rows"])
    html << "<tr><td>" << htmlEscape(r.value("method", std::string())) << "</td><td>"
         << r.value("points", 0) << "</td><td>" << jsonNumber(r, "seconds", "%.3f") << "</td><td>"
         << htmlEscape(r.value("status", std::string())) << "</td></tr>\n";
  html << "</table>\n<img src=\"table1/table1.svg\" alt=\"time against points\" "
          "width=\"720\">\n"
       << "<h3>As printed in the paper (2001 "
          "machines)</h3>\n<table><tr><th>method</th><th>points</th><th>computer</"
          "th><th>time</th></tr>\n";
  for (const auto& r : t["paper"])
    html << "<tr><td>" << htmlEscape(r["method"].get<std::string>()) << "</td><td>" << r["points"]
         << "</td><td>" << htmlEscape(r["computer"].get<std::string>()) << "</td><td>"
         << htmlEscape(r["time"].get<std::string>()) << "</td></tr>\n";
  html << "</table>\n";
}

// The robustness sweep (pointfan sweep): a link to its page and its F-score plots, one per
// artifact.
void writeSweep(std::ostream& html, const fs::path& dir, const fs::path& sweep) {
  std::error_code ec;
  fs::path rel = fs::relative(sweep, dir, ec);
  if (ec || rel.empty()) rel = fs::absolute(sweep);
  html << "<h2>Robustness: how each method degrades</h2>\n<p>One scanner artifact at a time on a "
          "ladder of levels (<code>pointfan sweep</code>); the whole sweep with every metric: "
          "<a href=\""
       << htmlEscape((rel / "index.html").generic_string()) << "\">" << htmlEscape(rel.string())
       << "/index.html</a>. F-score against the reference per artifact:</p>\n<div>";
  std::vector<fs::path> plots;
  for (const auto& entry : fs::directory_iterator(sweep / "plots", ec))
    if (entry.path().filename().string().find("-fscore.svg") != std::string::npos)
      plots.push_back(entry.path());
  std::sort(plots.begin(), plots.end());
  for (const auto& p : plots)
    html << "<img src=\"" << htmlEscape((rel / "plots" / p.filename()).generic_string())
         << "\" alt=\"" << htmlEscape(p.stem().string()) << "\" width=\"520\">";
  html << "</div>\n";
}

}  // namespace

std::string formatNumber(double v, const char* format) {
  if (!std::isfinite(v)) return "-";
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

std::string demoReportHtml(const Pipeline& pipeline, const DemoReport& report) {
  const fs::path& dir = report.dir;
  std::ostringstream html;
  writeHeadAndPipeline(html, pipeline);
  writeMerge(html, pipeline.result(report.merge).json, report.registration);
  writeMetrics(html, dir, report.reference,
               report.evaluation ? &pipeline.result(*report.evaluation) : nullptr,
               report.candidates);
  if (report.modelled) writeModelling(html, dir);
  if (report.figure7 && report.figure7Distances && report.figure7Information)
    writeFigure7(html, dir, pipeline.result(*report.figure7Distances).json,
                 pipeline.result(*report.figure7Information).json);
  if (report.table && pipeline.ok(*report.table) && fs::exists(dir / "table1" / "table1.json"))
    writeTiming(html, dir);
  if (!report.sweep.empty() && fs::exists(report.sweep / "index.html"))
    writeSweep(html, dir, report.sweep);
  html << "<h2>Data</h2>\n<p>Stanford Bunny: Stanford Computer Graphics Laboratory, Stanford "
          "3D Scanning Repository "
          "(range scans and the zippered reference mesh). <code>bunny00.off</code> is the "
          "Stanford bunny as re-meshed "
          "and shipped with CGAL's demo data (Debian package "
          "<code>libcgal-demo</code>).</p>\n</body></html>\n";
  return html.str();
}

}  // namespace pf::cli
