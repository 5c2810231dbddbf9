#pragma once
// A self-contained SVG line plot with labelled linear axes: one line per series over shared x
// positions (the levels of a robustness sweep), gaps where a series has no value.

#include <optional>
#include <string>
#include <vector>

namespace pf::cli {

/// One line of a plot: a value per x position, nullopt where there is none (a failed run).
struct LineSeries {
  std::string name;
  std::vector<std::optional<double>> values;
};

/// What the plot shows.
struct LinePlot {
  std::string title;
  std::string xLabel;               ///< with its unit
  std::string yLabel;               ///< with its unit
  std::vector<std::string> xTicks;  ///< one label per x position, evenly spaced
  std::vector<LineSeries> series;
};

/// The plot as an SVG document (720 x 400 pixels): the y range from the values (from 0 when all
/// are positive and the smallest is below half the largest), five grid lines
/// with their values, the x positions evenly spaced with their labels, a legend on the right.
std::string linePlotSvg(const LinePlot& plot);

}  // namespace pf::cli
