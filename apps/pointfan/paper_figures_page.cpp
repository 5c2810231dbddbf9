// The page and the JSON of `pointfan figures` (apps/pointfan/paper_figures.h).

#include "apps/pointfan/paper_figures.h"
#include "apps/pointfan/report.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace pf::cli::figures {

namespace {

// Four significant digits for the page; integers as integers.
std::string shown(double v) {
  char text[64];
  if (std::abs(v) < 1e15 && v == std::round(v))
    std::snprintf(text, sizeof text, "%.0f", v);
  else
    std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

// The value exactly (round trip), as figures.json holds it.
std::string exact(double v) {
  char text[64];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

}  // namespace

std::string figuresPageHtml(const std::vector<Figure>& figures, const std::string& dataNote) {
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
       << "<title>pointfan: the figures of Point Cloud Representation, regenerated</title>\n"
       << "<style>body{font-family:sans-serif;max-width:1300px;margin:2em auto;padding:0 "
          "1em;color:#222}section{border-top:1px solid #ccc;margin-top:2em}"
          ".panels{display:flex;flex-wrap:wrap;gap:12px}figure{margin:0;max-width:420px}"
          "figure img{display:block;border:1px solid #ddd;max-width:100%}"
          "figcaption{font-size:13px;color:#444}blockquote{font-style:italic;margin:0.5em 0;"
          "padding-left:1em;border-left:3px solid #aaa}"
          "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px "
          "8px}td.num{text-align:right}th{background:#f4f4f4}.error{color:#b00}</style>\n"
       // Script errors (not image errors: those are counted from the images) are counted as
       // they happen; once everything loaded, the body says how many images there are, how
       // many failed and how many errors occurred (read by tests in headless Chromium).
       << "<script>window.pfErrors=0;window.addEventListener('error',e=>{if(e instanceof "
          "ErrorEvent)window.pfErrors++;},true);"
          "window.addEventListener('load',()=>{const im=[...document.images];"
          "const bad=im.filter(i=>!(i.complete&&i.naturalWidth>0));"
          "document.body.dataset.images=im.length;document.body.dataset.imagesFailed=bad.length;"
          "document.body.dataset.errors=window.pfErrors;});</script>\n"
       << "</head><body>\n<h1>The figures of <i>Point Cloud Representation</i>, regenerated</h1>\n"
       << "<p>L. Linsen, <i>Point Cloud Representation</i> (Universität Karlsruhe, 2001): each "
          "figure made again by pointfan on today's data, beside the paper's caption and the "
          "numbers behind it (also in <a href=\"figures.json\">figures.json</a>). "
       << htmlEscape(dataNote) << "</p>\n<ul>";
  for (const auto& f : figures) {
    html << "<li><a href=\"#figure-" << f.id << "\">Figure " << f.id
         << "</a>: " << htmlEscape(f.caption) << "</li>";
  }
  html << "</ul>\n";
  for (const auto& f : figures) {
    html << "<section id=\"figure-" << f.id << "\">\n<h2>Figure " << f.id << "</h2>\n"
         << "<blockquote>Figure " << f.id << ": " << htmlEscape(f.caption) << "</blockquote>\n";
    if (!f.error.empty()) {
      html << "<p class=\"error\">Not made: " << htmlEscape(f.error) << "</p>\n</section>\n";
      continue;
    }
    html << "<p>" << htmlEscape(f.shows) << "</p>\n<div class=\"panels\">\n";
    for (const auto& p : f.panels) {
      html << "<figure id=\"figure-" << p.id << "\"><img src=\"" << htmlEscape(p.file)
           << "\" alt=\"Figure " << p.id << "\"><figcaption>" << htmlEscape(p.label)
           << "</figcaption></figure>\n";
    }
    html << "</div>\n<table><tr><th>figure " << f.id << "</th><th>value</th><th>unit</th></tr>\n";
    for (const auto& n : f.numbers) {
      if (!std::isfinite(n.value)) continue;
      html << "<tr><td>" << htmlEscape(n.label) << "</td><td class=\"num\" data-figure=\"" << f.id
           << "\" data-key=\"" << htmlEscape(n.key) << "\" data-value=\"" << exact(n.value) << "\">"
           << shown(n.value) << "</td><td>" << htmlEscape(n.unit) << "</td></tr>\n";
    }
    char seconds[48];
    std::snprintf(seconds, sizeof seconds, "%.2f", f.seconds);
    html << "</table>\n<p>Made in " << seconds << " s.</p>\n</section>\n";
  }
  html << "</body></html>\n";
  return html.str();
}

nlohmann::json figuresJson(const std::vector<Figure>& figures) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& f : figures) {
    nlohmann::json j;
    j["caption"] = f.caption;
    j["seconds"] = f.seconds;
    if (!f.error.empty()) {
      j["error"] = f.error;
      out[f.id] = j;
      continue;
    }
    j["shows"] = f.shows;
    j["panels"] = nlohmann::json::array();
    for (const auto& p : f.panels)
      j["panels"].push_back({{"id", p.id}, {"file", p.file}, {"label", p.label}});
    j["numbers"] = nlohmann::json::object();
    for (const auto& n : f.numbers)
      if (std::isfinite(n.value)) j["numbers"][n.key] = n.value;
    out[f.id] = j;
  }
  return out;
}

}  // namespace pf::cli::figures
