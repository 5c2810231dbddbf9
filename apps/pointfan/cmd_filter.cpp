// pointfan filter: Section 6.2 of Linsen (2001) — low-pass, stop-band and enhancement filters on
// the detail spectrum of a .pfh hierarchy.

#include "apps/pointfan/cli.h"

#include "pointcloud/hierarchy.h"
#include "pointcloud/spectrum.h"

#include <filesystem>
#include <memory>
#include <string>

namespace pf::cli {

namespace {

struct FilterArgs {
  std::string input;
  std::string out;
  double lowPass = -1;
  std::string stopBand;
  double enhance = -1;
  std::string band;
  bool ascii = false;
};

// "FROM:TO" as two fractions.
std::pair<double, double> parseBand(const std::string& option, const std::string& text) {
  const auto colon = text.find(':');
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no colon");
    std::size_t used = 0;
    const double from = std::stod(text.substr(0, colon), &used);
    if (used != colon) throw std::invalid_argument("trailing text");
    const std::string rest = text.substr(colon + 1);
    const double to = std::stod(rest, &used);
    if (used != rest.size()) throw std::invalid_argument("trailing text");
    return {from, to};
  } catch (const std::exception&) {
    throw InputError(option + " " + text + ": expected FROM:TO, two fractions of the points");
  }
}

int runFilter(const FilterArgs& a, Cli& cli) {
  const int given = int(a.lowPass >= 0) + int(!a.stopBand.empty()) + int(a.enhance >= 0);
  if (given != 1)
    throw InputError(
        "filter: give exactly one of --low-pass LEVEL, --stop-band FROM:TO, "
        "--enhance FACTOR");
  requireInputFile(a.input);
  if (std::filesystem::path(a.input).extension() != ".pfh")
    throw InputError(a.input +
                     ": not a hierarchy (.pfh); make one with pointfan reduce "
                     "--hierarchy H.pfh");
  std::error_code ec;
  const std::filesystem::path out(a.out);
  const std::filesystem::path dir = out.parent_path().empty() ? "." : out.parent_path();
  if (!std::filesystem::is_directory(dir, ec))
    throw InputError(a.out + ": folder " + dir.string() + " does not exist");
  pointcloud::SpectrumFilter f;
  if (a.lowPass >= 0) {
    f = pointcloud::lowPassFilter(a.lowPass);
  } else if (!a.stopBand.empty()) {
    const auto [from, to] = parseBand("--stop-band", a.stopBand);
    f = pointcloud::stopBandFilter(from, to);
  } else {
    double from = 0, to = 1;
    if (!a.band.empty()) std::tie(from, to) = parseBand("--band", a.band);
    f = pointcloud::enhanceFilter(a.enhance, from, to);
  }
  const auto read = cli.timed("read", [&] { return pointcloud::readHierarchy(a.input); });
  if (read.recordsMissing > 0)
    throw InputError(a.input + ": " + read.warning + "; " + std::to_string(read.recordsMissing) +
                     " records missing");
  pointcloud::spectrumGains(read.hierarchy, f);  // checks the band before any output
  cli.declareOutput(a.out);
  const pointcloud::LevelCloud filtered =
      cli.timed("filter", [&] { return pointcloud::filteredCloud(read.hierarchy, f); });
  pointcloud::WriteOptions w;
  w.ascii = a.ascii;
  w.progress = cli.progress();
  w.comments = {"pointfan filter"};
  cli.timed("write", [&] {
    pointcloud::writeFile(a.out, pointcloud::TriangleMesh{filtered.cloud, {}}, w);
  });
  cli.json["points_in"] = read.hierarchy.coarse.size();
  cli.json["points_out"] = filtered.cloud.size();
  cli.json["records"] = read.hierarchy.records();
  cli.out() << a.out << ": " << filtered.cloud.size() << " points\n";
  return kOk;
}

}  // namespace

void add_filter_command(CLI::App& app, Cli& cli) {
  auto a = std::make_shared<FilterArgs>();
  CLI::App* cmd = app.add_subcommand(
      "filter",
      "Detail-spectrum filters (Linsen 2001, Section 6.2) on a .pfh hierarchy: the order of "
      "deletion is the frequency; levels are fractions of the points, coarse = small");
  cmd->add_option("input", a->input, "Hierarchy (.pfh, from pointfan reduce --hierarchy)")
      ->required();
  cmd->add_option("--out", a->out, "Filtered cloud (.ply, .off, .xyz)")->required();
  cmd->add_option("--low-pass", a->lowPass,
                  "Keep the details up to this level, zero the finer ones (fraction in [0, 1])");
  cmd->add_option("--stop-band", a->stopBand, "Zero the details of the levels FROM:TO");
  cmd->add_option("--enhance", a->enhance, "Multiply the details by FACTOR");
  cmd->add_option("--band", a->band, "With --enhance: only the levels FROM:TO (default 0:1)");
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runFilter(*a, cli); }); });
}

}  // namespace pf::cli
