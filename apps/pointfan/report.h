#pragma once
// Pieces of the evaluation pages: the log-log timing plot (SVG), fitted exponents, HTML
// escaping, the machine description, and the paper's Table 1 as printed.

#include "apps/pointfan/html_escape.h"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace pf::cli {

/// One method's timings: (points, seconds) pairs of the runs that succeeded.
struct TimingSeries {
  std::string name;
  std::vector<std::pair<double, double>> points;
};

/// Least-squares slope of log(seconds) against log(points): the exponent e of t ~ n^e.
/// NaN with fewer than two distinct sizes.
double fittedExponent(const std::vector<std::pair<double, double>>& points);

/// A self-contained SVG log-log plot of seconds against points, one line per series, with
/// the fitted exponent in the legend.
std::string logLogPlotSvg(const std::vector<TimingSeries>& series, const std::string& title);

/// The colour of series `i` in the pages' plots (ten, then again from the first).
const char* plotColour(std::size_t i);

/// The opening of the pages' SVG plots: the root element of `width` x `height` pixels, a white
/// background and `title` at (`titleX`, 24).
std::string svgPlotHeader(double width, double height, double titleX, const std::string& title);

/// `v` printed with the printf `format`, or "-" when it is not finite.
std::string formatNumber(double v, const char* format = "%.4g");

/// CPU model, cores, memory, operating system, compiler and the versions of the libraries
/// the program was built with (from the Debian package database where available).
nlohmann::json machineDescription();

/// The rows of Table 1 of Linsen (2001) as printed: method, points, computer, time as text,
/// and seconds (approximate values as given).
nlohmann::json paperTable1();

/// The folder holding the default data (the unpacked CGAL demo data): $PF_DATA_DIR, else the
/// folder the set-up unpacked it to when the program was built.
std::string defaultDataDir();

}  // namespace pf::cli
