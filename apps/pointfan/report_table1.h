#pragma once
// The paper's Table 1 in its layout (methods down, sizes across, the paper's 2001 rows above
// ours), built once from table1.json and written as Markdown by `pointfan table1` (table1.md)
// and as HTML by the report pages, and the seconds a run publishes in it.

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace pf::cli {

/// Seconds of computing of a command's --json figures: seconds.total without seconds.read and
/// seconds.write (the paper's figures time the algorithm). NaN without seconds.total.
double computeSeconds(const nlohmann::json& figures);

/// The time Table 1 (and the report's summary) publishes for one run: a baseline's library
/// calls alone (`seconds.library`: without converting its input, estimating the spacing or
/// cleaning its mesh), otherwise computeSeconds (fans: neighbourhoods + normals + orientation +
/// fans + duplicate removal).
double methodSeconds(const nlohmann::json& figures);

/// A time as Table 1 prints it: 3 decimals below 10 s, 1 below 100 s, none above.
std::string formatSeconds(double seconds);

/// Table 1 of table1.json in the paper's layout, every cell as printed text.
struct Table1Layout {
  /// One line of a table: a method (with the paper's computer for the paper's rows), its
  /// settings ("paper" for the paper's rows, empty for fans) and one cell per size.
  struct Row {
    std::string method;
    std::string settings;
    std::vector<std::string> cells;
    std::string exponent;  ///< fitted exponent of t ~ n^e, "" when not fitted
    bool paper = false;    ///< a row of the paper as printed (2001 machines)
  };
  std::string description;         ///< the paragraph on the machine and what is timed (Markdown)
  std::vector<std::size_t> sizes;  ///< the columns: point counts
  std::vector<Row> times;          ///< the paper's rows, then ours: seconds or the run's status
  std::vector<Row> speedups;       ///< per baseline line: its time / fans' time at each size, "-"
  std::vector<Row> parameters;  ///< per baseline line: one cell, its parameters at its largest size
};

/// The layout of `table1` (the JSON `pointfan table1` writes: machine, source, rows, exponents,
/// sizes, seed, time_limit_seconds, memory_limit_gb). Throws InputError naming the key when one
/// is missing or of the wrong type.
Table1Layout table1Layout(const nlohmann::json& table1);

/// table1.md: the layout as Markdown tables (the paper's rows in italics), with the plot
/// table1.svg linked.
std::string table1Markdown(const Table1Layout& layout);

}  // namespace pf::cli
