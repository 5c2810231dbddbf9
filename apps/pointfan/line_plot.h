#pragma once
// Self-contained SVG plots with labelled axes: a line plot (one line per series over shared x
// positions, the levels of a robustness sweep, gaps where a series has no value) and a
// histogram (the per-point distances of a candidate to the reference).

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

/// A histogram of values in [0, xMax] in equal bins, with the share beyond xMax as one more bar.
struct HistogramPlot {
  std::string title;
  std::string xLabel;          ///< with its unit
  std::string yLabel;          ///< with its unit
  double xMax = 1;             ///< the upper end of the last bin, in the values' unit
  std::vector<double> shares;  ///< per bin, the fraction of the values in it (0..1)
  double overflow = 0;         ///< the fraction of the values above xMax
  double marker = -1;          ///< a value to mark with a vertical line (< 0: none)
  std::string markerLabel;     ///< what the marker is
  std::string note;            ///< one line under the title (counts, mean)
};

/// The fractions of `values` in `bins` equal bins over [0, xMax] (values below 0 count in the
/// first bin, non-finite ones are skipped) and, in `overflow`, the fraction above xMax.
std::vector<double> histogramShares(const std::vector<double>& values, double xMax, int bins,
                                    double& overflow);

/// The histogram as an SVG document (480 x 300 pixels): y from 0 to the largest share, five grid
/// lines with their values in percent, six x ticks, the overflow bar at the right with its
/// share written above it, and the marker as a dashed line with its label.
std::string histogramSvg(const HistogramPlot& plot);

}  // namespace pf::cli
