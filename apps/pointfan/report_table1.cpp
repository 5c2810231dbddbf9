#include "apps/pointfan/report_table1.h"

#include "apps/pointfan/report.h"

#include "pointcloud/progress.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

namespace pf::cli {

namespace {

// One line of the table: fans, or a baseline at one of its settings.
struct Line {
  std::string method;
  std::string settings;  // empty for fans
  std::string key() const { return settings.empty() ? method : method + " (" + settings + ")"; }
};

const nlohmann::json& require(const nlohmann::json& j, const char* key,
                              bool (nlohmann::json::*is)() const noexcept) {
  if (!j.contains(key) || !(j[key].*is)())
    throw InputError(std::string("table1.json: the key \"") + key + "\" is missing or malformed");
  return j[key];
}

// The paper's rows in the table's layout: one per method and computer, its times at the sizes
// shown ("" where it gave none); rows with no time at any shown size are left out.
std::vector<std::pair<std::string, std::map<std::size_t, std::string>>> paperRows(
    const std::vector<std::size_t>& sizes) {
  std::vector<std::pair<std::string, std::map<std::size_t, std::string>>> rows;
  for (const auto& r : paperTable1()) {
    const std::string name =
        r["method"].get<std::string>() + ", " + r["computer"].get<std::string>();
    const std::size_t n = r["points"].get<std::size_t>();
    if (std::find(sizes.begin(), sizes.end(), n) == sizes.end()) continue;
    auto it =
        std::find_if(rows.begin(), rows.end(), [&](const auto& x) { return x.first == name; });
    if (it == rows.end()) {
      rows.emplace_back(name, std::map<std::size_t, std::string>{});
      it = std::prev(rows.end());
    }
    it->second[n] = r["time"].get<std::string>();
  }
  return rows;
}

// A short list of a run's parameters ("k=v, k=v"), for the parameters table.
std::string parameterList(const nlohmann::json& parameters) {
  std::string out;
  for (const auto& [key, value] : parameters.items()) {
    if (key == "seed" || key == "duplicates_removed" || !value.is_number()) continue;
    char text[32];
    std::snprintf(text, sizeof text, "%.4g", value.get<double>());
    out += (out.empty() ? "" : ", ") + key + "=" + text;
  }
  return out;
}

bool hasSeconds(const nlohmann::json& row) {
  return row.contains("seconds") && row["seconds"].is_number();
}

}  // namespace

double computeSeconds(const nlohmann::json& j) {
  if (!j.contains("seconds") || !j["seconds"].is_object()) return NAN;
  const auto& s = j["seconds"];
  double t = s.contains("total") && s["total"].is_number() ? s["total"].get<double>() : NAN;
  for (const char* io : {"read", "write"})
    if (s.contains(io) && s[io].is_number()) t -= s[io].get<double>();
  return t;
}

double methodSeconds(const nlohmann::json& child) {
  if (child.contains("seconds") && child["seconds"].is_object() &&
      child["seconds"].contains("library") && child["seconds"]["library"].is_number())
    return child["seconds"]["library"].get<double>();
  return computeSeconds(child);
}

std::string formatSeconds(double s) {
  char text[32];
  if (s < 10)
    std::snprintf(text, sizeof text, "%.3f", s);
  else if (s < 100)
    std::snprintf(text, sizeof text, "%.1f", s);
  else
    std::snprintf(text, sizeof text, "%.0f", s);
  return text;
}

Table1Layout table1Layout(const nlohmann::json& t) {
  if (!t.is_object()) throw InputError("table1.json: not a JSON object");
  const auto& machine = require(t, "machine", &nlohmann::json::is_object);
  const auto& rows = require(t, "rows", &nlohmann::json::is_array);
  Table1Layout layout;
  for (const auto& n : require(t, "sizes", &nlohmann::json::is_array))
    layout.sizes.push_back(n.get<std::size_t>());
  const nlohmann::json exponents = t.value("exponents", nlohmann::json::object());

  // The lines in the order the table ran them (at every size the same order), and each line's
  // row at each size.
  std::vector<Line> lines;
  std::map<std::string, std::map<std::size_t, nlohmann::json>> cells;
  for (const auto& row : rows) {
    const Line line{row.value("method", std::string()), row.value("settings", std::string())};
    if (!cells.count(line.key())) lines.push_back(line);
    cells[line.key()][row.value("points", std::size_t(0))] = row;
  }

  std::ostringstream d;
  d << machine.value("cpu", std::string()) << ", " << machine["cores"] << " cores, "
    << machine.value("os", std::string()) << ", " << machine.value("compiler", std::string())
    << ". Clouds sampled area-uniformly from `"
    << std::filesystem::path(t.value("source", std::string())).filename().string() << "` (seed "
    << t.value("seed", std::uint64_t(1)) << "), each method in its own process limited to "
    << t.value("time_limit_seconds", 0.0) << " s and " << t.value("memory_limit_gb", 0.0)
    << " GiB of address space, one run each. Seconds: a baseline's "
    << "library calls alone (`seconds.library`: without converting its input, estimating the "
    << "spacing or cleaning its mesh); `fans` = neighbourhoods + normals + orientation + fans + "
    << "duplicate removal (reading and writing excluded). The paper's rows (in italics) are "
    << "its 2001 machines, as printed.";
  layout.description = d.str();

  for (const auto& [name, times] : paperRows(layout.sizes)) {
    Table1Layout::Row r{name, "paper", {}, "", true};
    for (auto n : layout.sizes) r.cells.push_back(times.count(n) ? times.at(n) : "");
    layout.times.push_back(std::move(r));
  }
  for (const auto& line : lines) {
    Table1Layout::Row r{line.method, line.settings, {}, "", false};
    for (auto n : layout.sizes) {
      const auto& row = cells[line.key()][n];
      r.cells.push_back(hasSeconds(row) ? formatSeconds(row["seconds"].get<double>())
                                        : row.value("status", std::string("-")));
    }
    if (exponents.contains(line.key()) && exponents[line.key()].is_number()) {
      char text[16];
      std::snprintf(text, sizeof text, "%.2f", exponents[line.key()].get<double>());
      r.exponent = text;
    }
    layout.times.push_back(std::move(r));
  }
  for (const auto& line : lines) {
    if (line.method == "fans") continue;
    Table1Layout::Row r{line.method, line.settings, {}, "", false};
    for (auto n : layout.sizes) {
      const auto& f = cells["fans"][n];
      const auto& m = cells[line.key()][n];
      if (hasSeconds(f) && hasSeconds(m) && f["seconds"].get<double>() > 0) {
        const double ratio = m["seconds"].get<double>() / f["seconds"].get<double>();
        char text[40];
        std::snprintf(text, sizeof text, ratio < 1 ? "%.2fx (fans slower)" : "%.1fx", ratio);
        r.cells.push_back(text);
      } else {
        r.cells.push_back("-");
      }
    }
    layout.speedups.push_back(std::move(r));
  }
  for (const auto& line : lines) {
    if (line.method == "fans") continue;
    std::string list = "-";
    for (auto it = layout.sizes.rbegin(); it != layout.sizes.rend(); ++it) {
      const auto& row = cells[line.key()][*it];
      if (row.contains("parameters") && row["parameters"].is_object()) {
        list = parameterList(row["parameters"]) + " (" + std::to_string(*it) + " points)";
        break;
      }
    }
    layout.parameters.push_back({line.method, line.settings, {list}, "", false});
  }
  return layout;
}

std::string table1Markdown(const Table1Layout& layout) {
  std::ostringstream md;
  md << "# Table 1 of Linsen (2001), remeasured\n\n"
     << layout.description << "\n\n| method | settings |";
  for (auto n : layout.sizes) md << " " << n << " |";
  md << " exponent |\n|---|---|";
  for (std::size_t i = 0; i <= layout.sizes.size(); ++i) md << "---:|";
  md << "\n";
  for (const auto& r : layout.times) {
    if (r.paper) {
      md << "| *" << r.method << "* | paper |";
      for (const auto& c : r.cells) md << " " << (c.empty() ? "" : "*" + c + "*") << " |";
      md << " |\n";
      continue;
    }
    md << "| " << r.method << " | " << r.settings << " |";
    for (const auto& c : r.cells) md << " " << c << " |";
    md << (r.exponent.empty() ? " |\n" : " " + r.exponent + " |\n");
  }
  md << "\nSpeed-up of `fans` over each method (the method's time / fans' time; below 1 the "
        "method is faster):\n\n| method | settings |";
  for (auto n : layout.sizes) md << " " << n << " |";
  md << "\n|---|---|";
  for (std::size_t i = 0; i < layout.sizes.size(); ++i) md << "---:|";
  md << "\n";
  for (const auto& r : layout.speedups) {
    md << "| " << r.method << " | " << r.settings << " |";
    for (const auto& c : r.cells) md << " " << c << " |";
    md << "\n";
  }
  md << "\nParameters of each baseline (at the largest size it ran):\n\n| method | settings | "
        "parameters |\n|---|---|---|\n";
  for (const auto& r : layout.parameters)
    md << "| " << r.method << " | " << r.settings << " | " << r.cells.at(0) << " |\n";
  md << "\n![time against points](table1.svg)\n";
  return md.str();
}

}  // namespace pf::cli
