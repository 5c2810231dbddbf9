#include "apps/pointfan/line_plot.h"

#include "apps/pointfan/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace pf::cli {

namespace {

std::string tickLabel(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

}  // namespace

std::string linePlotSvg(const LinePlot& plot) {
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& s : plot.series)
    for (const auto& v : s.values)
      if (v && std::isfinite(*v)) lo = std::min(lo, *v), hi = std::max(hi, *v);
  if (!std::isfinite(lo)) lo = 0, hi = 1;
  if (lo > 0 && lo < 0.5 * hi) lo = 0;  // near zero anyway: show the zero
  if (hi - lo < 1e-12 * std::max(1.0, std::abs(hi))) {
    const double pad = std::max(std::abs(hi) * 0.05, 1e-12);
    lo -= pad, hi += pad;
  }
  const double W = 720, H = 400, left = 80, right = 190, top = 40, bottom = 60;
  const std::size_t n = plot.xTicks.size();
  auto px = [&](std::size_t i) {
    return n <= 1 ? (left + W - right) / 2 : left + double(i) / double(n - 1) * (W - left - right);
  };
  auto py = [&](double v) { return H - bottom - (v - lo) / (hi - lo) * (H - top - bottom); };
  std::ostringstream svg;
  svg << svgPlotHeader(W, H, left, plot.title);
  for (int k = 0; k <= 4; ++k) {
    const double v = lo + (hi - lo) * k / 4.0;
    const double y = py(v);
    svg << "<line x1=\"" << left << "\" y1=\"" << y << "\" x2=\"" << W - right << "\" y2=\"" << y
        << "\" stroke=\"#ddd\"/><text x=\"" << left - 6 << "\" y=\"" << y + 4
        << "\" text-anchor=\"end\">" << tickLabel(v) << "</text>\n";
  }
  for (std::size_t i = 0; i < n; ++i) {
    svg << "<line x1=\"" << px(i) << "\" y1=\"" << top << "\" x2=\"" << px(i) << "\" y2=\""
        << H - bottom << "\" stroke=\"#eee\"/><text x=\"" << px(i) << "\" y=\"" << H - bottom + 18
        << "\" text-anchor=\"middle\">" << htmlEscape(plot.xTicks[i]) << "</text>\n";
  }
  svg << "<text x=\"" << (left + W - right) / 2 << "\" y=\"" << H - 16
      << "\" text-anchor=\"middle\">" << htmlEscape(plot.xLabel) << "</text>\n"
      << "<text x=\"18\" y=\"" << (top + H - bottom) / 2 << "\" transform=\"rotate(-90 18 "
      << (top + H - bottom) / 2 << ")\" text-anchor=\"middle\">" << htmlEscape(plot.yLabel)
      << "</text>\n";
  for (std::size_t s = 0; s < plot.series.size(); ++s) {
    const auto& series = plot.series[s];
    const char* colour = plotColour(s);
    // A polyline per run of consecutive values: a failed level breaks the line.
    std::ostringstream run;
    std::size_t inRun = 0;
    auto flush = [&] {
      if (inRun >= 2)
        svg << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\" points=\""
            << run.str() << "\"/>\n";
      run.str("");
      inRun = 0;
    };
    for (std::size_t i = 0; i < series.values.size() && i < n; ++i) {
      const auto& v = series.values[i];
      if (!v || !std::isfinite(*v)) {
        flush();
        continue;
      }
      run << px(i) << "," << py(*v) << " ";
      ++inRun;
      svg << "<circle cx=\"" << px(i) << "\" cy=\"" << py(*v) << "\" r=\"3\" fill=\"" << colour
          << "\"/>\n";
    }
    flush();
    const double ly = top + 14 + 18 * double(s);
    svg << "<line x1=\"" << W - right + 16 << "\" y1=\"" << ly - 4 << "\" x2=\"" << W - right + 36
        << "\" y2=\"" << ly - 4 << "\" stroke=\"" << colour << "\" stroke-width=\"2\"/><text x=\""
        << W - right + 42 << "\" y=\"" << ly << "\">" << htmlEscape(series.name) << "</text>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

std::vector<double> histogramShares(const std::vector<double>& values, double xMax, int bins,
                                    double& overflow) {
  std::vector<double> shares(std::size_t(std::max(bins, 1)), 0.0);
  overflow = 0;
  std::size_t counted = 0;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    ++counted;
    if (v > xMax) {
      overflow += 1;
      continue;
    }
    const double at = xMax > 0 ? std::max(0.0, v) / xMax * double(shares.size()) : 0.0;
    shares[std::min(shares.size() - 1, std::size_t(at))] += 1;
  }
  if (counted == 0) return shares;
  for (double& s : shares) s /= double(counted);
  overflow /= double(counted);
  return shares;
}

std::string histogramSvg(const HistogramPlot& plot) {
  const double W = 480, H = 300, left = 64, right = 48, top = 52, bottom = 52;
  double hi = plot.overflow;
  for (double s : plot.shares) hi = std::max(hi, s);
  if (hi <= 0) hi = 1;
  const double xMax = plot.xMax > 0 ? plot.xMax : 1;
  const double plotW = W - left - right, plotH = H - top - bottom;
  auto px = [&](double v) { return left + v / xMax * (plotW - 22); };  // 22 px: the overflow bar
  auto py = [&](double s) { return H - bottom - s / hi * plotH; };
  std::ostringstream svg;
  svg << svgPlotHeader(W, H, left, plot.title);
  if (!plot.note.empty())
    svg << "<text x=\"" << left << "\" y=\"40\" fill=\"#555\">" << htmlEscape(plot.note)
        << "</text>\n";
  for (int k = 0; k <= 4; ++k) {
    const double s = hi * k / 4.0;
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", 100 * s);
    svg << "<line x1=\"" << left << "\" y1=\"" << py(s) << "\" x2=\"" << W - right << "\" y2=\""
        << py(s) << "\" stroke=\"#ddd\"/><text x=\"" << left - 6 << "\" y=\"" << py(s) + 4
        << "\" text-anchor=\"end\">" << text << "</text>\n";
  }
  for (int k = 0; k <= 5; ++k) {
    const double v = xMax * k / 5.0;
    svg << "<line x1=\"" << px(v) << "\" y1=\"" << H - bottom << "\" x2=\"" << px(v) << "\" y2=\""
        << H - bottom + 4 << "\" stroke=\"#333\"/><text x=\"" << px(v) << "\" y=\""
        << H - bottom + 18 << "\" text-anchor=\"middle\">" << tickLabel(v) << "</text>\n";
  }
  const double bw = plot.shares.empty() ? 0 : (px(xMax) - px(0)) / double(plot.shares.size());
  for (std::size_t i = 0; i < plot.shares.size(); ++i)
    if (plot.shares[i] > 0)
      svg << "<rect x=\"" << px(0) + bw * double(i) << "\" y=\"" << py(plot.shares[i])
          << "\" width=\"" << std::max(bw - 1, 0.5) << "\" height=\""
          << H - bottom - py(plot.shares[i]) << "\" fill=\"" << plotColour(0) << "\"/>\n";
  // The values beyond the range, as one bar with its share written on it.
  char over[32];
  std::snprintf(over, sizeof over, "%.1f%%", 100 * plot.overflow);
  svg << "<rect x=\"" << px(xMax) + 6 << "\" y=\"" << py(plot.overflow)
      << "\" width=\"14\" height=\"" << H - bottom - py(plot.overflow) << "\" fill=\""
      << plotColour(1) << "\"/><text x=\"" << px(xMax) + 13 << "\" y=\"" << py(plot.overflow) - 4
      << "\" text-anchor=\"middle\" font-size=\"10\">" << over << "</text><text x=\""
      << px(xMax) + 13 << "\" y=\"" << py(plot.overflow) - 16
      << "\" text-anchor=\"middle\" font-size=\"10\">beyond</text>\n";
  svg << "<line x1=\"" << left << "\" y1=\"" << H - bottom << "\" x2=\"" << W - right << "\" y2=\""
      << H - bottom << "\" stroke=\"#333\"/>\n";
  if (plot.marker >= 0 && plot.marker <= xMax)
    svg << "<line x1=\"" << px(plot.marker) << "\" y1=\"" << top << "\" x2=\"" << px(plot.marker)
        << "\" y2=\"" << H - bottom << "\" stroke=\"#333\" stroke-dasharray=\"4 3\"/><text x=\""
        << px(plot.marker) + 4 << "\" y=\"" << top + 10 << "\" font-size=\"10\">"
        << htmlEscape(plot.markerLabel) << "</text>\n";
  svg << "<text x=\"" << (left + W - right) / 2 << "\" y=\"" << H - 12
      << "\" text-anchor=\"middle\">" << htmlEscape(plot.xLabel) << "</text>\n"
      << "<text x=\"16\" y=\"" << (top + H - bottom) / 2 << "\" transform=\"rotate(-90 16 "
      << (top + H - bottom) / 2 << ")\" text-anchor=\"middle\">" << htmlEscape(plot.yLabel)
      << "</text>\n</svg>\n";
  return svg.str();
}

}  // namespace pf::cli
