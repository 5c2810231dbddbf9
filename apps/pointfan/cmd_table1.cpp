// `pointfan table1`: the paper's Table 1 remeasured on this machine. Every method runs in a
// child process with a time and an address-space limit, so one that crashes or runs out only
// marks its cell and the table still completes.

#include "apps/pointfan/cli.h"
#include "apps/pointfan/report.h"
#include "apps/pointfan/report_table1.h"
#include "apps/pointfan/subprocess.h"

#include "pointcloud/atomic_file.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <thread>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

struct Table1Args {
  std::string out;
  std::vector<std::size_t> sizes = {1248,  2600,  9223,   18224,  45233,
                                    47109, 48921, 100001, 160940, 1000000};
  std::vector<std::string> methods = {"fans",    "cgal-delaunay", "cgal-alpha", "cgal-poisson",
                                      "pcl-gp3", "pcl-hoppe",     "open3d-bpa"};
  std::vector<std::string> settings = {"defaults", "matched"};
  std::string source;
  double timeLimit = 300;
  int repeat = 1;                   // rounds; a published time is the median of at least 3
  double addressSpaceLimitGb = 16;  // RLIMIT_AS of each run, GiB (virtual memory, not resident)
  bool keepOutputs = false;
};

const std::vector<std::string> kKnownMethods = {
    "fans", "cgal-delaunay", "cgal-alpha", "cgal-poisson", "pcl-gp3", "pcl-hoppe", "open3d-bpa"};

// The row's figures from its runs: each the median over the rounds (the run nearest the
// median, for an even count the lower one, gives the steps).
void summariseRuns(nlohmann::json& row) {
  std::vector<nlohmann::json> runs(row["runs"].begin(), row["runs"].end());
  std::sort(runs.begin(), runs.end(), [](const nlohmann::json& x, const nlohmann::json& y) {
    return x["seconds"].get<double>() < y["seconds"].get<double>();
  });
  const nlohmann::json& middle = runs[(runs.size() - 1) / 2];
  auto median = [&](const char* key) {
    std::vector<double> v;
    for (const auto& r : runs) v.push_back(r[key].get<double>());
    std::sort(v.begin(), v.end());
    const std::size_t h = v.size() / 2;
    return v.size() % 2 ? v[h] : (v[h - 1] + v[h]) / 2;
  };
  for (const char* key : {"seconds", "seconds_computing", "seconds_with_io", "wall_seconds"})
    row[key] = median(key);
  row["peak_rss_bytes"] = middle["peak_rss_bytes"];
  if (middle.contains("steps")) row["steps"] = middle["steps"];
}

// One line of the table: fans, or a baseline at one of its settings.
struct Line {
  std::string method;
  std::string settings;  // empty for fans
  std::string key() const { return settings.empty() ? method : method + " (" + settings + ")"; }
};

}  // namespace

void add_table1_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<Table1Args>();
  auto* cmd = app.add_subcommand("table1", std::string(moduleCommandDescription("table1")));
  cmd->add_option("--out", args->out, "Output folder (created): table1.md, table1.json, table1.svg")
      ->required();
  cmd->add_option("--sizes", args->sizes, "Point counts sampled from the source mesh")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--methods", args->methods, "fans and reconstruction methods")
      ->delimiter(',')
      ->check(CLI::IsMember(kKnownMethods))
      ->capture_default_str();
  cmd->add_option("--settings", args->settings,
                  "The baselines' settings to time: defaults (the libraries' documented "
                  "defaults), matched (output resolution matched to the input's spacing)")
      ->delimiter(',')
      ->check(CLI::IsMember({"defaults", "matched"}))
      ->capture_default_str();
  cmd->add_option("--source", args->source,
                  "Mesh the clouds are sampled from (default: the set-up's meshes/bunny00.off)");
  cmd->add_option("--time-limit", args->timeLimit, "Seconds one run may take")
      ->capture_default_str();
  cmd->add_option("--repeat", args->repeat,
                  "Rounds of every line, alternating; each time is the median of the rounds")
      ->check(CLI::Range(1, 99))
      ->capture_default_str();
  cmd->add_option("--address-space-limit-gb,--memory-limit-gb", args->addressSpaceLimitGb,
                  "Address space (virtual memory, RLIMIT_AS) one run may map, GiB; an "
                  "allocation beyond it fails and the run counts as out of memory")
      ->capture_default_str();
  cmd->add_flag("--keep-outputs", args->keepOutputs, "Keep every method's output mesh");
  cmd->callback([args, &cli] {
    cli.setAction([args, &cli] {
      const Table1Args& a = *args;
      const fs::path source =
          a.source.empty() ? fs::path(defaultDataDir()) / "meshes/bunny00.off" : fs::path(a.source);
      requireInputFile(source);
      for (auto n : a.sizes)
        if (n < 16 || n > 500000000)
          throw InputError("--sizes: " + std::to_string(n) + " points is out of range (16 .. 5e8)");
      const fs::path dir = a.out;
      std::error_code ec;
      fs::create_directories(dir / "runs", ec);
      if (!fs::is_directory(dir / "runs")) throw InputError(a.out + ": cannot create the folder");
      cli.declareOutput(dir);

      ChildLimits limits;
      limits.seconds = a.timeLimit;
      limits.addressSpaceBytes =
          static_cast<std::size_t>(a.addressSpaceLimitGb * 1024.0 * 1024.0 * 1024.0);
      const std::string threads = std::to_string(cli.threads);
      const std::string seed = std::to_string(cli.seed);

      std::vector<Line> lines;
      for (const auto& method : a.methods) {
        if (method == "fans") {
          lines.push_back({method, ""});
          continue;
        }
        for (const auto& settings : a.settings) lines.push_back({method, settings});
      }
      nlohmann::json rows = nlohmann::json::array();
      std::map<std::string, std::map<std::size_t, nlohmann::json>> cells;
      std::map<std::string, bool> givenUp;  // a line that ran out at a size skips larger ones
      std::size_t done = 0;
      const std::size_t total = a.sizes.size() * (a.repeat * lines.size() + 1);
      for (std::size_t n : a.sizes) {
        const fs::path sample = dir / "runs" / ("bunny-" + std::to_string(n) + ".ply");
        // Sampling is not a measured method: it runs with the time limit only.
        ChildLimits sampleLimits;
        sampleLimits.seconds = a.timeLimit;
        auto s = runChild({"sample", source.string(), "--points", std::to_string(n), "--out",
                           sample.string(), "--seed", seed},
                          sampleLimits, dir / "runs" / "sample.json");
        reportProgress(cli.progress(), "table1", double(++done) / total);
        if (!s.ok())
          throw JobFailed("sampling " + source.string() + " failed: " + s.describe() + " " +
                          s.stderrTail);
        for (const auto& line : lines) {
          nlohmann::json row = {{"method", line.method}, {"points", n}};
          if (!line.settings.empty()) row["settings"] = line.settings;
          row["runs"] = nlohmann::json::array();
          cells[line.key()][n] = row;
        }
        // The lines alternate within each round, so that a slow minute of the machine falls on
        // all of them alike; a line's time is the median of its rounds.
        std::set<std::string> failed;  // lines that failed a round at this size
        for (int round = 0; round < a.repeat; ++round) {
          for (const auto& line : lines) {
            nlohmann::json& row = cells[line.key()][n];
            const std::string stem =
                line.method + (line.settings.empty() ? "" : "-" + line.settings);
            const fs::path out = dir / "runs" / (stem + "-" + std::to_string(n) + ".ply");
            if (givenUp[line.key()] || failed.count(line.key())) {
              if (!row.contains("status")) row["status"] = "skipped (ran out at a smaller size)";
              reportProgress(cli.progress(), "table1", double(++done) / total);
              continue;
            }
            std::vector<std::string> command =
                line.method == "fans"
                    // The paper's Table 1 times its fans: every distinct fan triangle.
                    ? std::vector<std::string>{"fans", sample.string(), "--triangles",
                                               "all",  "--out",         out.string()}
                    : std::vector<std::string>{"reconstruct", sample.string(), "--method",
                                               line.method,   "--settings",    line.settings,
                                               "--out",       out.string()};
            command.insert(command.end(), {"--threads", threads, "--seed", seed});
            auto r = runChild(command, limits, dir / "runs" / (stem + ".json"));
            row["status"] = r.describe();
            if (r.ok()) {
              nlohmann::json run = {
                  {"seconds", methodSeconds(r.json)},
                  // All the process computed (the wrapper's steps too).
                  {"seconds_computing", computeSeconds(r.json)},
                  {"seconds_with_io", r.json["seconds"].value("total", r.wallSeconds)},
                  {"wall_seconds", r.wallSeconds},
                  {"peak_rss_bytes", r.peakRssBytes}};
              if (r.json.contains("seconds")) run["steps"] = r.json["seconds"];
              row["runs"].push_back(run);
              for (const char* key : {"faces", "triangles", "vertices", "parameters", "choices"})
                if (r.json.contains(key)) row[key] = r.json[key];
            } else {
              // Why: the child's last lines, or the reason when it said nothing (a run that
              // exited 0 without readable figures). One failed round fails the cell.
              row["error"] = r.stderrTail.empty() ? r.reason : r.stderrTail;
              row["wall_seconds"] = r.wallSeconds;
              row["peak_rss_bytes"] = r.peakRssBytes;
              givenUp[line.key()] = r.status == ChildResult::Status::TimedOut ||
                                    r.status == ChildResult::Status::OutOfMemory;
              row["runs"] = nlohmann::json::array();
              failed.insert(line.key());
            }
            if (!a.keepOutputs) fs::remove(out, ec);
            reportProgress(cli.progress(), "table1", double(++done) / total);
          }
        }
        for (const auto& line : lines) {
          nlohmann::json& row = cells[line.key()][n];
          if (row.value("status", std::string()) == "ok" && !row["runs"].empty())
            summariseRuns(row);
          rows.push_back(row);
        }
        fs::remove(sample, ec);
      }

      // The plot and the fitted exponents, with the paper's own timings of the fans.
      std::vector<TimingSeries> series;
      nlohmann::json exponents = nlohmann::json::object();
      for (const auto& line : lines) {
        TimingSeries s{line.key(), {}};
        for (const auto& [n, row] : cells[line.key()])
          if (row.contains("seconds") && row["seconds"].is_number())
            s.points.emplace_back(double(n), row["seconds"].get<double>());
        const double e = fittedExponent(s.points);
        if (std::isfinite(e)) exponents[line.key()] = e;
        series.push_back(std::move(s));
      }
      TimingSeries paper{"paper: point clouds visualization, Athlon 800 MHz", {}};
      for (const auto& r : paperTable1())
        if (r["computer"] == "PC with Athlon K7 800MHz")
          paper.points.emplace_back(r["points"].get<double>(), r["seconds"].get<double>());
      series.push_back(paper);
      const nlohmann::json machine = machineDescription();
      pointcloud::writeTextFileAtomically(
          dir / "table1.svg",
          logLogPlotSvg(series, "Time against points on " +
                                    machine.value("cpu", std::string("this machine"))));

      nlohmann::json table;
      table["machine"] = machine;
      table["source"] = source.string();
      table["rows"] = rows;
      table["exponents"] = exponents;
      table["paper"] = paperTable1();
      table["settings"] = a.settings;
      table["sizes"] = a.sizes;
      table["seed"] = cli.seed;
      table["repeat"] = a.repeat;
      table["threads"] = cli.threads > 0 ? cli.threads : int(std::thread::hardware_concurrency());
      table["time_limit_seconds"] = a.timeLimit;
      table["memory_limit_gb"] = a.addressSpaceLimitGb;  // the key scripts read: RLIMIT_AS
      // The paper's layout, from the JSON as written (the report pages render the same layout).
      const std::string md = table1Markdown(table1Layout(table));
      pointcloud::writeTextFileAtomically(dir / "table1.md", md);
      pointcloud::writeTextFileAtomically(dir / "table1.json", table.dump(2) + "\n");
      if (!a.keepOutputs) fs::remove(dir / "runs", ec);

      // The same figures as table1.json (machine, rows, exponents, the paper's rows, settings).
      for (const auto& [key, value] : table.items()) cli.json[key] = value;
      cli.out() << md;
      return kOk;
    });
  });
}

}  // namespace pf::cli
