// `pointfan table1`: the paper's Table 1 remeasured on this machine. Every method runs in a
// child process with a time and an address-space limit, so one that crashes or runs out only
// marks its cell and the table still completes.

#include "apps/pointfan/cli.h"
#include "apps/pointfan/report.h"
#include "apps/pointfan/subprocess.h"

#include "pointcloud/atomic_file.h"

#include <cmath>
#include <cstdio>
#include <iomanip>
#include <map>
#include <sstream>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

struct Table1Args {
  std::string out;
  std::vector<std::size_t> sizes = {1248,  2600,  9223,   18224,  45233,
                                    47109, 48921, 100001, 160940, 1000000};
  std::vector<std::string> methods = {"fans",    "cgal-delaunay", "cgal-alpha", "cgal-poisson",
                                      "pcl-gp3", "pcl-hoppe",     "open3d-bpa"};
  std::string source;
  double timeLimit = 300;
  double addressSpaceLimitGb = 16;  // RLIMIT_AS of each run, GiB (virtual memory, not resident)
  bool keepOutputs = false;
};

const std::vector<std::string> kKnownMethods = {
    "fans", "cgal-delaunay", "cgal-alpha", "cgal-poisson", "pcl-gp3", "pcl-hoppe", "open3d-bpa"};

// Seconds of computing, without reading and writing files: the paper's figures time the
// algorithm, and our commands report read and write separately where they do.
double computeSeconds(const nlohmann::json& j) {
  if (!j.contains("seconds")) return NAN;
  const auto& s = j["seconds"];
  double t = s.value("total", double(NAN));  // a double default: NAN is a float
  for (const char* io : {"read", "write"})
    if (s.contains(io) && s[io].is_number()) t -= s[io].get<double>();
  return t;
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
  cmd->add_option("--source", args->source,
                  "Mesh the clouds are sampled from (default: the set-up's meshes/bunny00.off)");
  cmd->add_option("--time-limit", args->timeLimit, "Seconds one run may take")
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

      nlohmann::json rows = nlohmann::json::array();
      std::map<std::string, std::map<std::size_t, nlohmann::json>> cells;
      std::map<std::string, bool> givenUp;  // a method that ran out at a size skips larger ones
      std::size_t done = 0;
      const std::size_t total = a.sizes.size() * (a.methods.size() + 1);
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
        for (const auto& method : a.methods) {
          nlohmann::json row = {{"method", method}, {"points", n}};
          const fs::path out = dir / "runs" / (method + "-" + std::to_string(n) + ".ply");
          if (givenUp[method]) {
            row["status"] = "skipped (ran out at a smaller size)";
          } else {
            std::vector<std::string> command =
                method == "fans"
                    ? std::vector<std::string>{"fans", sample.string(), "--out", out.string()}
                    : std::vector<std::string>{"reconstruct", sample.string(), "--method",
                                               method,        "--out",         out.string()};
            command.insert(command.end(), {"--threads", threads, "--seed", seed});
            auto r = runChild(command, limits, dir / "runs" / (method + ".json"));
            row["status"] = r.describe();
            row["wall_seconds"] = r.wallSeconds;
            row["peak_rss_bytes"] = r.peakRssBytes;
            if (r.ok()) {
              row["seconds"] = computeSeconds(r.json);
              row["seconds_with_io"] = r.json["seconds"].value("total", r.wallSeconds);
              if (r.json.contains("seconds")) row["steps"] = r.json["seconds"];
              for (const char* key : {"faces", "triangles", "vertices"})
                if (r.json.contains(key)) row[key] = r.json[key];
            } else {
              // Why: the child's last lines, or the reason when it said nothing (a run that
              // exited 0 without readable figures).
              row["error"] = r.stderrTail.empty() ? r.reason : r.stderrTail;
              if (r.status == ChildResult::Status::TimedOut ||
                  r.status == ChildResult::Status::OutOfMemory)
                givenUp[method] = true;
            }
            if (!a.keepOutputs) fs::remove(out, ec);
          }
          cells[method][n] = row;
          rows.push_back(row);
          reportProgress(cli.progress(), "table1", double(++done) / total);
        }
        fs::remove(sample, ec);
      }

      // The plot and the fitted exponents.
      std::vector<TimingSeries> series;
      nlohmann::json exponents = nlohmann::json::object();
      for (const auto& method : a.methods) {
        TimingSeries s{method, {}};
        for (const auto& [n, row] : cells[method])
          if (row.contains("seconds") && row["seconds"].is_number())
            s.points.emplace_back(double(n), row["seconds"].get<double>());
        const double e = fittedExponent(s.points);
        if (std::isfinite(e)) exponents[method] = e;
        series.push_back(std::move(s));
      }
      const nlohmann::json machine = machineDescription();
      pointcloud::writeTextFileAtomically(
          dir / "table1.svg",
          logLogPlotSvg(series, "Time against points on " +
                                    machine.value("cpu", std::string("this machine"))));

      std::ostringstream md;
      md << "# Table 1 of Linsen (2001), remeasured\n\n## As printed in the paper\n\n"
         << "| method | points | computer | time |\n|---|---:|---|---:|\n";
      for (const auto& r : paperTable1())
        md << "| " << r["method"].get<std::string>() << " | " << r["points"] << " | "
           << r["computer"].get<std::string>() << " | " << r["time"].get<std::string>() << " |\n";
      md << "\n## On this machine\n\n"
         << machine.value("cpu", std::string()) << ", " << machine["cores"] << " cores, "
         << machine.value("os", std::string()) << ", " << machine.value("compiler", std::string())
         << ". Clouds sampled area-uniformly from `" << source.filename().string() << "` (seed "
         << cli.seed
         << "). Seconds of computing (reading and writing files excluded), one run each, "
         << "each method in its own process limited to " << a.timeLimit << " s and "
         << a.addressSpaceLimitGb
         << " GiB of address space. `fans` = neighbourhoods + normals + orientation + fans + "
         << "duplicate removal.\n\n| method |";
      for (auto n : a.sizes) md << " " << n << " |";
      md << " exponent |\n|---|";
      for (std::size_t i = 0; i <= a.sizes.size(); ++i) md << "---:|";
      md << "\n";
      for (const auto& method : a.methods) {
        md << "| " << method << " |";
        for (auto n : a.sizes) {
          const auto& row = cells[method][n];
          if (row.contains("seconds") && row["seconds"].is_number())
            md << " " << formatSeconds(row["seconds"].get<double>()) << " |";
          else
            md << " " << row.value("status", std::string("-")) << " |";
        }
        if (exponents.contains(method)) {
          char text[16];
          std::snprintf(text, sizeof text, "%.2f", exponents[method].get<double>());
          md << " " << text << " |\n";
        } else {
          md << " |\n";
        }
      }
      // Speed-up of fans at each size where both ran.
      md << "\nSpeed-up of `fans` over each method (time of the method / time of fans):\n\n| "
            "method |";
      for (auto n : a.sizes) md << " " << n << " |";
      md << "\n|---|";
      for (std::size_t i = 0; i < a.sizes.size(); ++i) md << "---:|";
      md << "\n";
      for (const auto& method : a.methods) {
        if (method == "fans") continue;
        md << "| " << method << " |";
        for (auto n : a.sizes) {
          const auto& f = cells["fans"][n];
          const auto& m = cells[method][n];
          if (f.contains("seconds") && m.contains("seconds") && f["seconds"].get<double>() > 0) {
            char text[16];
            std::snprintf(text, sizeof text, "%.1fx",
                          m["seconds"].get<double>() / f["seconds"].get<double>());
            md << " " << text << " |";
          } else {
            md << " - |";
          }
        }
        md << "\n";
      }
      md << "\n![time against points](table1.svg)\n";

      nlohmann::json table;
      table["machine"] = machine;
      table["source"] = source.string();
      table["rows"] = rows;
      table["exponents"] = exponents;
      table["paper"] = paperTable1();
      table["time_limit_seconds"] = a.timeLimit;
      table["memory_limit_gb"] = a.addressSpaceLimitGb;  // the key scripts read: RLIMIT_AS
      pointcloud::writeTextFileAtomically(dir / "table1.md", md.str());
      pointcloud::writeTextFileAtomically(dir / "table1.json", table.dump(2) + "\n");
      if (!a.keepOutputs) fs::remove(dir / "runs", ec);

      cli.json["machine"] = machine;
      cli.json["rows"] = rows;
      cli.json["exponents"] = exponents;
      cli.out() << md.str();
      return kOk;
    });
  });
}

}  // namespace pf::cli
