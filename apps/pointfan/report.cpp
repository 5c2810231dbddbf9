#include "apps/pointfan/report.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>

namespace pf::cli {

double fittedExponent(const std::vector<std::pair<double, double>>& points) {
  std::vector<std::pair<double, double>> logs;
  for (const auto& [n, t] : points)
    if (n > 0 && t > 0) logs.emplace_back(std::log(n), std::log(t));
  if (logs.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  double mx = 0, my = 0;
  for (const auto& [x, y] : logs) mx += x, my += y;
  mx /= logs.size(), my /= logs.size();
  double sxx = 0, sxy = 0;
  for (const auto& [x, y] : logs) sxx += (x - mx) * (x - mx), sxy += (x - mx) * (y - my);
  if (sxx <= 0) return std::numeric_limits<double>::quiet_NaN();
  return sxy / sxx;
}

std::string formatNumber(double v, const char* format) {
  if (!std::isfinite(v)) return "-";
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

const char* plotColour(std::size_t i) {
  static const std::array<const char*, 10> colours = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                                      "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                                                      "#bcbd22", "#17becf"};
  return colours[i % colours.size()];
}

std::string svgPlotHeader(double width, double height, double titleX, const std::string& title) {
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" viewBox=\"0 0 " << width << " " << height
      << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
      << "<text x=\"" << titleX << "\" y=\"24\" font-size=\"15\">" << htmlEscape(title)
      << "</text>\n";
  return svg.str();
}

std::string logLogPlotSvg(const std::vector<TimingSeries>& series, const std::string& title) {
  // Axis ranges: whole decades around the data, so the grid lines are powers of ten.
  double nMin = 1e300, nMax = 0, tMin = 1e300, tMax = 0;
  for (const auto& s : series)
    for (const auto& [n, t] : s.points)
      if (n > 0 && t > 0) {
        nMin = std::min(nMin, n), nMax = std::max(nMax, n);
        tMin = std::min(tMin, t), tMax = std::max(tMax, t);
      }
  if (nMax == 0) nMin = 1e3, nMax = 1e6, tMin = 1e-2, tMax = 1e2;
  const double x0 = std::floor(std::log10(nMin)),
               x1 = std::max(x0 + 1, std::ceil(std::log10(nMax)));
  const double y0 = std::floor(std::log10(tMin)),
               y1 = std::max(y0 + 1, std::ceil(std::log10(tMax)));
  const double W = 720, H = 440, left = 70, right = 230, top = 40, bottom = 50;
  auto px = [&](double n) { return left + (std::log10(n) - x0) / (x1 - x0) * (W - left - right); };
  auto py = [&](double t) {
    return H - bottom - (std::log10(t) - y0) / (y1 - y0) * (H - top - bottom);
  };
  std::ostringstream svg;
  svg << svgPlotHeader(W, H, left, title);
  for (double e = x0; e <= x1; ++e) {
    const double x = px(std::pow(10.0, e));
    svg << "<line x1=\"" << x << "\" y1=\"" << top << "\" x2=\"" << x << "\" y2=\"" << H - bottom
        << "\" stroke=\"#ddd\"/><text x=\"" << x << "\" y=\"" << H - bottom + 18
        << "\" text-anchor=\"middle\">1e" << int(e) << "</text>\n";
  }
  for (double e = y0; e <= y1; ++e) {
    const double y = py(std::pow(10.0, e));
    svg << "<line x1=\"" << left << "\" y1=\"" << y << "\" x2=\"" << W - right << "\" y2=\"" << y
        << "\" stroke=\"#ddd\"/><text x=\"" << left - 6 << "\" y=\"" << y + 4
        << "\" text-anchor=\"end\">1e" << int(e) << "</text>\n";
  }
  svg << "<text x=\"" << (left + W - right) / 2 << "\" y=\"" << H - 12
      << "\" text-anchor=\"middle\">points</text>\n"
      << "<text x=\"16\" y=\"" << (top + H - bottom) / 2 << "\" transform=\"rotate(-90 16 "
      << (top + H - bottom) / 2 << ")\" text-anchor=\"middle\">seconds</text>\n";
  for (std::size_t i = 0; i < series.size(); ++i) {
    const auto& s = series[i];
    const char* colour = plotColour(i);
    auto sorted = s.points;
    std::sort(sorted.begin(), sorted.end());
    if (sorted.size() >= 2) {
      svg << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\" points=\"";
      for (const auto& [n, t] : sorted) svg << px(n) << "," << py(t) << " ";
      svg << "\"/>\n";
    }
    for (const auto& [n, t] : sorted)
      svg << "<circle cx=\"" << px(n) << "\" cy=\"" << py(t) << "\" r=\"3\" fill=\"" << colour
          << "\"/>\n";
    const double e = fittedExponent(s.points);
    std::ostringstream label;
    label << s.name;
    if (std::isfinite(e)) {
      char text[32];
      std::snprintf(text, sizeof text, " (n^%.2f)", e);
      label << text;
    }
    const double ly = top + 18 * double(i);
    svg << "<line x1=\"" << W - right + 14 << "\" y1=\"" << ly << "\" x2=\"" << W - right + 34
        << "\" y2=\"" << ly << "\" stroke=\"" << colour << "\" stroke-width=\"3\"/><text x=\""
        << W - right + 40 << "\" y=\"" << ly + 4 << "\">" << htmlEscape(label.str()) << "</text>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

namespace {

std::string firstLineAfter(const std::string& file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) {
      auto pos = line.find_first_of(":=", key.size());
      if (pos == std::string::npos) return line;
      std::string value = line.substr(pos + 1);
      value.erase(0, value.find_first_not_of(" \t\""));
      while (!value.empty() && (value.back() == '"' || value.back() == ' ')) value.pop_back();
      return value;
    }
  return {};
}

std::string packageVersion(const std::string& package) {
  const std::string command = "dpkg-query -W -f='${Version}' " + package + " 2>/dev/null";
  std::string out;
  if (FILE* pipe = popen(command.c_str(), "r")) {
    char buffer[256];
    while (std::fgets(buffer, sizeof buffer, pipe)) out += buffer;
    pclose(pipe);
  }
  return out;
}

}  // namespace

nlohmann::json machineDescription() {
  nlohmann::json m;
  m["cpu"] = firstLineAfter("/proc/cpuinfo", "model name");
  m["cores"] = std::thread::hardware_concurrency();
  const std::string mem = firstLineAfter("/proc/meminfo", "MemTotal");
  m["memory_bytes"] = std::strtoull(mem.c_str(), nullptr, 10) * 1024ull;
  m["os"] = firstLineAfter("/etc/os-release", "PRETTY_NAME");
  m["compiler"] = std::string("g++ ") + __VERSION__;
  nlohmann::json libs = nlohmann::json::object();
  for (const char* p : {"libcgal-dev", "libpcl-dev", "libopen3d-dev", "libembree-dev",
                        "libopencv-dev", "libeigen3-dev", "libnanoflann-dev", "libtbb-dev"}) {
    const std::string v = packageVersion(p);
    if (!v.empty()) libs[p] = v;
  }
  m["libraries"] = libs;
  return m;
}

nlohmann::json paperTable1() {
  // Linsen (2001), Table 1, as printed ("approx." values kept as given).
  struct Row {
    const char* method;
    int points;
    const char* computer;
    const char* time;
    double seconds;
  };
  static const Row rows[] = {
      {"Delaunay tetrahedrization [19]", 1248, "SGI Indigo2 Extreme", "45 s", 45},
      {"Delaunay tetrahedrization [19]", 2600, "SGI Indigo2 Extreme", "approx. 1 min", 60},
      {"Delaunay tetrahedrization [19]", 48921, "SGI Indigo2 Extreme", "approx. 133 min", 7980},
      {"Algorri, Schmitt [1]", 45233, "Sun Sparc Station 40 MHz", "18 min 19 s", 1099},
      {"Bajaj et al. [3]", 9223, "SGI Indigo2", "approx. 10 min", 600},
      {"Edelsbrunner [9]", 9600, "SGI 50 MHz, MIPS R4000", "approx. 39 min", 2340},
      {"Edelsbrunner [9]", 10000, "SGI 50 MHz, MIPS R4000", "approx. 16 min", 960},
      {"Edelsbrunner [9]", 10088, "SGI 50 MHz, MIPS R4000", "approx. 26 min", 1560},
      {"Edelsbrunner [9]", 15000, "SGI 50 MHz, MIPS R4000", "approx. 27 min", 1620},
      {"Hoppe et al. [15]", 18224, "20 MIPS Workstation", "31 min 15 s", 1875},
      {"Mencl, Müller [19]", 1248, "SGI Indigo2 Extreme", "approx. 2 min", 120},
      {"Mencl, Müller [19]", 2600, "SGI Indigo2 Extreme", "approx. 5 min", 300},
      {"Mencl, Müller [19]", 48921, "SGI Indigo2 Extreme", "approx. 193 min", 11580},
      {"Shimada [25]", 1000, "IBM RS/6000", "approx. 40 s", 40},
      {"point clouds visualization", 47109, "SGI Indigo2 Extreme", "59 s", 59},
      {"point clouds visualization", 47109, "Sun Ultra30", "20 s", 20},
      {"point clouds visualization", 47109, "PC with Athlon K7 800MHz", "7 s", 7},
      {"point clouds visualization", 100001, "PC with Athlon K7 800MHz", "24 s", 24},
      {"point clouds visualization", 160940, "PC with Athlon K7 800MHz", "59 s", 59},
  };
  nlohmann::json out = nlohmann::json::array();
  for (const auto& r : rows)
    out.push_back({{"method", r.method},
                   {"points", r.points},
                   {"computer", r.computer},
                   {"time", r.time},
                   {"seconds", r.seconds}});
  return out;
}

std::string defaultDataDir() {
  if (const char* env = std::getenv("PF_DATA_DIR")) return env;
  return PF_DEFAULT_DATA_DIR;
}

}  // namespace pf::cli
