// `pointfan sweep`: how each method degrades with the artifacts of real scanners (after Berger
// et al., A Benchmark for Surface Reconstruction, 2013). For one artifact at a time, a ladder of
// levels from harmless to severe; at each level the reference is scanned virtually, the scans
// merged, the fans and every baseline built from the same points, and all of them evaluated
// against the reference, every step in a child process with a time and an address-space limit.
// A run that fails is marked at its level and the sweep goes on; levels already in sweep.json
// are not run again.

#include "apps/pointfan/cli.h"
#include "apps/pointfan/demo_geometry.h"
#include "apps/pointfan/line_plot.h"
#include "apps/pointfan/report.h"
#include "apps/pointfan/subprocess.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/conf.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

// Not NAN: json::value deduces its type from the default, and NAN is a float.
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One artifact's ladder: levels spaced geometrically from `low` (harmless) to `high` (breaks
// most methods), in the artifact's own unit.
struct Artifact {
  const char* name;
  const char* unit;
  double low, high;
  const char* meaning;
};

const Artifact kArtifacts[] = {
    {"noise", "fraction of the bounding-box diagonal", 0.0005, 0.01,
     "Gaussian range noise along the ray, standard deviation"},
    {"outliers", "fraction of the returns", 0.01, 0.3,
     "points at random depths in the view frustum"},
    {"dropout", "fraction of the returns", 0.05, 0.5, "returns lost in round patches"},
    {"density", "falloff F", 0.25, 1.0,
     "returns thinned with distance and grazing angle (kept with probability 1 - F (1 - s))"},
    {"misregistration", "degrees (and 0.002 diagonals per degree)", 0.5, 4.0,
     "each scan's pose rotated and moved; scans merged at the perturbed poses"},
};

const std::vector<std::string> kAllMethods = {"fans",         "cgal-delaunay", "cgal-alpha",
                                              "cgal-poisson", "pcl-gp3",       "pcl-hoppe",
                                              "open3d-bpa",   "open3d-tsdf"};

const Artifact& artifactNamed(const std::string& name) {
  for (const auto& a : kArtifacts)
    if (name == a.name) return a;
  std::string known;
  for (const auto& a : kArtifacts) known += std::string(known.empty() ? "" : ", ") + a.name;
  throw InputError("--artifacts " + name + ": unknown artifact (" + known + ")");
}

// The metrics the plots show: (key in a method's entry, axis label).
const std::pair<const char*, const char*> kPlotted[] = {
    {"chamfer", "Chamfer distance (model units)"},
    {"hausdorff", "Hausdorff distance (model units)"},
    {"fscore", "F-score (0-1)"},
    {"psnr", "PSNR (dB)"},
    {"ssim", "SSIM (0-1)"},
    {"coverage", "coverage of the reference's pixels (0-1)"},
    {"normal_mean_deg", "mean normal angle to the reference (degrees)"},
    {"components", "connected components"},
    {"boundary_loops", "boundary loops"},
    {"self_intersecting_share", "share of self-intersecting faces (0-1)"},
};

struct SweepArgs {
  std::string out;
  std::string reference;
  std::vector<std::string> artifacts = {"noise", "outliers", "dropout", "density",
                                        "misregistration"};
  std::vector<std::string> levels = {"4"};
  std::vector<std::string> methods = kAllMethods;
  std::size_t points = 40000;
  int views = 6;
  int evalViews = 4;
  int evalSize = 256;
  std::size_t evalSamples = 100000;
  double timeLimit = 300;
  double addressSpaceLimitGb = 16;
  std::string settings = "defaults";  // the baselines' (reconstruct --settings)
};

// A whole number written as one, or nullopt.
std::optional<int> wholeNumber(const std::string& text) {
  if (text.empty() || text.size() > 6 || text.find_first_not_of("0123456789") != std::string::npos)
    return std::nullopt;
  return std::stoi(text);
}

std::vector<double> ladder(const Artifact& a, const std::vector<std::string>& levels,
                           bool oneArtifact) {
  std::vector<double> values;
  if (levels.size() == 1 && wholeNumber(levels[0])) {
    const int n = *wholeNumber(levels[0]);
    if (n < 1 || n > 20) throw InputError("--levels " + levels[0] + ": expected 1 to 20 levels");
    for (int i = 0; i < n; ++i) {
      const double t = n == 1 ? 0.5 : double(i) / double(n - 1);
      values.push_back(a.low * std::pow(a.high / a.low, t));
    }
    return values;
  }
  if (!oneArtifact)
    throw InputError("--levels: a list of values needs exactly one artifact (--artifacts NAME)");
  for (const auto& text : levels) {
    double v = NAN;
    try {
      std::size_t used = 0;
      v = std::stod(text, &used);
      if (used != text.size()) v = NAN;
    } catch (const std::exception&) {
    }
    if (!(v >= 0) || !std::isfinite(v))
      throw InputError("--levels " + text + ": not a non-negative number");
    values.push_back(v);
  }
  return values;
}

// The scan options of one artifact level, for `pointfan scan`.
std::vector<std::string> artifactOptions(const std::string& artifact, double level,
                                         double diagonal) {
  auto num = [](double v) {
    char text[40];
    std::snprintf(text, sizeof text, "%.17g", v);
    return std::string(text);
  };
  if (artifact == "noise") return {"--noise", num(level * diagonal)};
  if (artifact == "outliers") return {"--outliers", num(level)};
  if (artifact == "dropout") return {"--dropout", num(level)};
  if (artifact == "density") return {"--density-falloff", num(level)};
  // Misregistration: the rotation in degrees and a translation of 0.002 diagonals per degree
  // (model units taken as metres by scan's default --units-per-mm 0.001).
  return {"--pose-error-deg", num(level), "--pose-error-mm", num(0.002 * level * diagonal * 1000)};
}

std::string levelLabel(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

// The figures of one method at one level, from evaluate's JSON.
nlohmann::json methodFigures(const nlohmann::json& c) {
  nlohmann::json m;
  for (const char* key : {"chamfer", "hausdorff", "fscore", "psnr", "ssim", "coverage",
                          "depth_rmse", "normal_error_deg", "silhouette_iou"})
    if (c.contains(key) && c[key].is_number()) m[key] = c[key];
  if (c.contains("normals")) {
    for (const char* key : {"mean_deg", "p95_deg"})
      if (c["normals"].contains(key)) m[std::string("normal_") + key] = c["normals"][key];
  }
  if (c.contains("topology")) {
    const auto& t = c["topology"];
    for (const char* key : {"components", "boundary_loops", "nonmanifold_edges",
                            "nonmanifold_vertices", "euler", "genus", "self_intersecting_share"})
      if (t.contains(key)) m[key] = t[key];
  }
  return m;
}

// A method's entry at one level, empty when it has none.
nlohmann::json methodEntry(const nlohmann::json& level, const std::string& method) {
  const auto methods = level.find("methods");
  if (methods == level.end()) return nlohmann::json::object();
  const auto m = methods->find(method);
  return m == methods->end() ? nlohmann::json::object() : *m;
}

nlohmann::json readJsonFile(const fs::path& path) {
  std::ifstream in(path);
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path.string() + ": not a sweep.json (" + e.what() +
                     "); remove it or choose another --out");
  }
}

class Sweep {
 public:
  Sweep(const SweepArgs& a, Cli& cli) : a_(a), cli_(cli), dir_(a.out) {}

  void run() {
    const fs::path reference = a_.reference.empty()
                                   ? fs::path(defaultDataDir()) / "meshes/bunny00.off"
                                   : fs::path(a_.reference);
    std::vector<std::pair<const Artifact*, std::vector<double>>> plan;
    for (const auto& name : a_.artifacts)
      plan.push_back(
          {&artifactNamed(name), ladder(artifactNamed(name), a_.levels, a_.artifacts.size() == 1)});
    requireInputFile(reference);
    const auto mesh = cli_.read(reference).mesh;
    if (mesh.faces.empty())
      throw InputError(reference.string() + ": has no faces; sweep needs a mesh");
    diagonal_ = pointcloud::boundingBox(mesh.vertices.positions).diagonal().norm();

    std::error_code ec;
    fs::create_directories(dir_ / "runs", ec);
    fs::create_directories(dir_ / "plots", ec);
    if (!fs::is_directory(dir_ / "runs")) throw InputError(a_.out + ": cannot create the folder");
    cli_.declareOutput(dir_);

    const nlohmann::json settings = {{"reference", fs::absolute(reference).string()},
                                     {"points", a_.points},
                                     {"views", a_.views},
                                     {"evaluation_views", a_.evalViews},
                                     {"evaluation_size", a_.evalSize},
                                     {"evaluation_samples", a_.evalSamples},
                                     {"baseline_settings", a_.settings},
                                     {"seed", cli_.seed}};
    if (fs::exists(dir_ / "sweep.json")) {
      sweep_ = readJsonFile(dir_ / "sweep.json");
      bool same = sweep_.is_object() && sweep_.contains("settings");
      for (const auto& [key, value] : settings.items())
        same = same && sweep_["settings"].value(key, nlohmann::json()) == value;
      if (!same)
        throw InputError((dir_ / "sweep.json").string() +
                         ": made with other settings (reference, points, views, baseline "
                         "settings or seed); "
                         "choose another --out to start a new sweep");
    } else {
      sweep_ = {{"settings", settings}, {"artifacts", nlohmann::json::object()}};
    }
    sweep_["machine"] = machineDescription();

    limits_.seconds = a_.timeLimit;
    limits_.addressSpaceBytes =
        static_cast<std::size_t>(a_.addressSpaceLimitGb * 1024.0 * 1024.0 * 1024.0);
    calibrate(reference);

    std::size_t total = 0;
    for (const auto& [artifact, values] : plan) total += values.size();
    std::size_t done = 0, ran = 0, resumed = 0;
    for (const auto& [artifact, values] : plan) {
      auto& entry = sweep_["artifacts"][artifact->name];
      entry["unit"] = artifact->unit;
      entry["meaning"] = artifact->meaning;
      if (!entry.contains("levels")) entry["levels"] = nlohmann::json::array();
      for (double level : values) {
        reportProgress(cli_.progress(), "sweep", double(done) / double(total));
        if (complete(entry["levels"], level)) {
          ++resumed;
        } else {
          entry["levels"].push_back(runLevel(reference, *artifact, level));
          sortLevels(entry["levels"]);
          ++ran;
          save();  // after every level: an interrupted sweep resumes from here
        }
        ++done;
      }
    }
    reportProgress(cli_.progress(), "sweep", 1.0);
    save();
    writePlotsAndPage(plan);
    cli_.json["levels_run"] = ran;
    cli_.json["levels_resumed"] = resumed;
    cli_.json["sweep"] = (dir_ / "sweep.json").string();
    cli_.json["page"] = (dir_ / "index.html").string();
    cli_.out() << "sweep: " << ran << " levels run, " << resumed << " already in "
               << (dir_ / "sweep.json").string() << "; page " << (dir_ / "index.html").string()
               << "\n";
  }

 private:
  // The scanner's image size for about a_.points merged points: one small clean scan, then the
  // size scaled by the square root of the ratio (returns grow with the pixel count).
  void calibrate(const fs::path& reference) {
    if (sweep_["settings"].contains("width")) {
      width_ = sweep_["settings"]["width"];
      height_ = sweep_["settings"]["height"];
      return;
    }
    const fs::path probe = dir_ / "runs" / "calibration";
    const auto r = child({"scan", reference.string(), "--out", probe.string(), "--views",
                          std::to_string(a_.views), "--width", "160", "--height", "120"},
                         dir_ / "runs" / "calibration.json");
    if (!r.ok()) throw JobFailed("the calibration scan " + r.describe() + ": " + r.stderrTail);
    const double points = r.json.value("points", 0.0);
    if (!(points > 0)) throw JobFailed("the calibration scan saw nothing of the reference");
    const double scale = std::sqrt(double(a_.points) / points);
    width_ = std::max(16, int(std::lround(160 * scale)));
    height_ = std::max(12, int(std::lround(120 * scale)));
    sweep_["settings"]["width"] = width_;
    sweep_["settings"]["height"] = height_;
    std::error_code ec;
    fs::remove_all(probe, ec);
  }

  ChildResult child(std::vector<std::string> args, const fs::path& json) {
    args.insert(args.end(),
                {"--threads", std::to_string(cli_.threads), "--seed", std::to_string(cli_.seed)});
    return runChild(args, limits_, json);
  }

  static bool complete(const nlohmann::json& levels, double level) {
    for (const auto& l : levels)
      if (l.value("value", kNaN) == level && l.value("complete", false)) return true;
    return false;
  }

  static void sortLevels(nlohmann::json& levels) {
    std::vector<nlohmann::json> v(levels.begin(), levels.end());
    std::stable_sort(v.begin(), v.end(), [](const auto& x, const auto& y) {
      return x.value("value", 0.0) < y.value("value", 0.0);
    });
    // A level run again (it had not completed) replaces the earlier attempt.
    std::vector<nlohmann::json> unique;
    for (const auto& l : v) {
      if (!unique.empty() && unique.back().value("value", kNaN) == l.value("value", kNaN))
        unique.back() = l;
      else
        unique.push_back(l);
    }
    levels = unique;
  }

  nlohmann::json runLevel(const fs::path& reference, const Artifact& artifact, double level) {
    const std::string id = std::string(artifact.name) + "-" + levelLabel(level);
    const fs::path run = dir_ / "runs" / id;
    std::error_code ec;
    fs::create_directories(run, ec);
    nlohmann::json out = {{"value", level}, {"complete", false}};
    Stopwatch watch;
    cli_.out() << "sweep: " << artifact.name << " " << levelLabel(level) << " ...\n";

    std::vector<std::string> scan = {
        "scan",     reference.string(),       "--out",   (run / "scans").string(),
        "--views",  std::to_string(a_.views), "--width", std::to_string(width_),
        "--height", std::to_string(height_)};
    for (auto& o : artifactOptions(artifact.name, level, diagonal_)) scan.push_back(o);
    const auto s = child(scan, run / "scan.json");
    out["scan"] = s.describe();
    if (!s.ok()) return finishFailed(out, "scan " + s.describe() + ": " + s.stderrTail);
    out["scan_points"] = s.json.value("points", 0);

    // The scans as they are, at the poses in scans.conf (the perturbed ones for
    // misregistration): the artifact reaches every method unprocessed.
    const fs::path merged = run / "merged.ply", conf = run / "scans" / "scans.conf";
    const auto m = child({"merge", "--conf", conf.string(), "--poses", "given",
                          "--no-overlap-smoothing", "--no-overlap-reduction", "--out",
                          merged.string(), "--out-conf", (run / "registered.conf").string()},
                         run / "merge.json");
    out["merge"] = m.describe();
    if (!m.ok()) return finishFailed(out, "merge " + m.describe() + ": " + m.stderrTail);
    // merge writes the first scan's frame; its pose in scans.conf takes the cloud to the
    // reference's (the perturbed pose, for misregistration: the error stays in the cloud).
    moveMerge(merged, run / "registered.conf", pointcloud::readConf(conf).scans.at(0).pose);
    out["points"] = m.json.value("points_out", 0);

    nlohmann::json methods = nlohmann::json::object();
    std::vector<std::string> candidates;
    for (const auto& method : a_.methods) {
      const fs::path mesh = run / (method + ".ply");
      std::vector<std::string> command =
          method == "fans"
              // The paper's fans (every distinct fan triangle), as in table1.
              ? std::vector<std::string>{"fans", merged.string(), "--triangles",
                                         "all",  "--out",         mesh.string()}
              : method == "open3d-tsdf"
                    ? std::vector<std::string>{"reconstruct",
                                               (run / "scans" / "scans.conf").string(),
                                               "--method",
                                               method,
                                               "--settings",
                                               a_.settings,
                                               "--out",
                                               mesh.string()}
                    : std::vector<std::string>{"reconstruct", merged.string(), "--method",
                                               method,        "--settings",    a_.settings,
                                               "--out",       mesh.string()};
      const auto r = child(command, run / (method + ".json"));
      nlohmann::json entry = {{"status", r.describe()}, {"wall_seconds", r.wallSeconds}};
      if (r.ok()) {
        if (r.json.contains("seconds") && r.json["seconds"].contains("total"))
          entry["seconds"] = r.json["seconds"]["total"];
        if (r.json.contains("seconds") && r.json["seconds"].contains("library"))
          entry["seconds_library"] = r.json["seconds"]["library"];
        entry["faces"] = r.json.value("faces", r.json.value("triangles", 0));
        candidates.push_back(method + "=" + mesh.string());
      } else {
        entry["error"] = r.stderrTail;
      }
      methods[method] = entry;
    }
    if (!candidates.empty()) {
      std::vector<std::string> eval = {"evaluate",
                                       "--reference",
                                       reference.string(),
                                       "--out",
                                       (run / "eval").string(),
                                       "--views",
                                       std::to_string(a_.evalViews),
                                       "--size",
                                       std::to_string(a_.evalSize),
                                       "--samples",
                                       std::to_string(a_.evalSamples)};
      for (const auto& c : candidates) eval.insert(eval.end(), {"--candidate", c});
      const auto e = child(eval, run / "evaluate.json");
      out["evaluate"] = e.describe();
      if (e.ok()) {
        for (auto& [name, figures] : e.json["candidates"].items()) {
          const nlohmann::json measured = methodFigures(figures);  // items() needs it alive
          for (auto& [key, value] : measured.items()) methods[name][key] = value;
        }
      } else {
        out["evaluate_error"] = e.stderrTail;
      }
    }
    out["methods"] = methods;
    out["seconds"] = watch.seconds();
    out["complete"] = true;  // every method has its mark, failed or not
    return out;
  }

  nlohmann::json finishFailed(nlohmann::json out, const std::string& why) {
    // The level is recorded as failed for every method and counts as done: a scanner or merge
    // that cannot cope is itself a result at this level.
    nlohmann::json methods = nlohmann::json::object();
    for (const auto& method : a_.methods) methods[method] = {{"status", "not run"}, {"error", why}};
    out["methods"] = methods;
    out["error"] = why;
    out["complete"] = true;
    return out;
  }

  void save() { pointcloud::writeTextFileAtomically(dir_ / "sweep.json", sweep_.dump(2) + "\n"); }

  void writePlotsAndPage(const std::vector<std::pair<const Artifact*, std::vector<double>>>& plan) {
    std::ostringstream html;
    html << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>pointfan sweep</title>"
            "<style>body{font-family:sans-serif;max-width:1240px;margin:auto;padding:0 12px}"
            "img{max-width:100%;height:auto}.plots{display:flex;flex-wrap:wrap;gap:8px}"
            ".plots img{width:600px}table{border-collapse:collapse}td,th{border:1px solid #ccc;"
            "padding:2px 6px;text-align:right}</style></head><body>"
         << "<h1>Robustness sweep</h1><p>Reference <code>"
         << htmlEscape(sweep_["settings"]["reference"].get<std::string>()) << "</code>, about "
         << a_.points << " points from " << a_.views << " virtual scans of " << width_ << " x "
         << height_ << " pixels, merged at the scans' poses without overlap processing; every "
         << "method in its own process (" << a_.timeLimit << " s, " << a_.addressSpaceLimitGb
         << " GiB of address space), the baselines at their <i>" << htmlEscape(a_.settings)
         << "</i> settings (<code>pointfan reconstruct --settings</code>). Metrics by "
            "<code>pointfan evaluate</code> against the "
            "reference ("
         << a_.evalViews << " views of " << a_.evalSize << " pixels).</p>\n";
    for (const auto& [artifact, values] : plan) {
      const auto& levels = sweep_["artifacts"][artifact->name]["levels"];
      html << "<h2>" << artifact->name << "</h2><p>" << htmlEscape(artifact->meaning)
           << "; level in " << htmlEscape(artifact->unit) << ".</p>\n";
      // F-score and status per method and level.
      html << "<table><tr><th>method</th>";
      for (const auto& l : levels) html << "<th>" << levelLabel(l.value("value", 0.0)) << "</th>";
      html << "</tr>\n";
      for (const auto& method : a_.methods) {
        html << "<tr><td style=\"text-align:left\">" << htmlEscape(method) << "</td>";
        for (const auto& l : levels) {
          const auto m = methodEntry(l, method);
          if (m.contains("fscore"))
            html << "<td>" << levelLabel(m["fscore"].get<double>()) << "</td>";
          else
            html << "<td title=\"" << htmlEscape(m.value("error", std::string())) << "\">"
                 << htmlEscape(m.value("status", std::string("-"))) << "</td>";
        }
        html << "</tr>\n";
      }
      html << "</table><p>F-score per level (a failed run shows its status).</p>"
              "<div class=\"plots\">\n";
      for (const auto& [key, label] : kPlotted) {
        LinePlot plot;
        plot.title = std::string(artifact->name) + ": " + label;
        plot.xLabel = std::string(artifact->name) + " (" + artifact->unit + ")";
        plot.yLabel = label;
        for (const auto& l : levels) plot.xTicks.push_back(levelLabel(l.value("value", 0.0)));
        for (const auto& method : a_.methods) {
          LineSeries s{method, {}};
          for (const auto& l : levels) {
            const auto m = methodEntry(l, method);
            if (m.contains(key) && m[key].is_number())
              s.values.push_back(m[key].get<double>());
            else
              s.values.push_back(std::nullopt);
          }
          plot.series.push_back(s);
        }
        const std::string file = std::string(artifact->name) + "-" + key + ".svg";
        pointcloud::writeTextFileAtomically(dir_ / "plots" / file, linePlotSvg(plot));
        html << "<img src=\"plots/" << file << "\" alt=\"" << htmlEscape(plot.title) << "\">\n";
      }
      html << "</div>\n";
    }
    html << "</body></html>\n";
    pointcloud::writeTextFileAtomically(dir_ / "index.html", html.str());
  }

  const SweepArgs& a_;
  Cli& cli_;
  fs::path dir_;
  nlohmann::json sweep_;
  ChildLimits limits_;
  double diagonal_ = 1.0;
  int width_ = 0, height_ = 0;
};

}  // namespace

void add_sweep_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<SweepArgs>();
  auto* cmd = app.add_subcommand("sweep", std::string(moduleCommandDescription("sweep")));
  cmd->add_option("--out", args->out, "Output folder (created): sweep.json, plots/, index.html")
      ->required();
  cmd->add_option("--reference", args->reference,
                  "Reference mesh (default: the set-up's meshes/bunny00.off)");
  cmd->add_option("--artifacts", args->artifacts,
                  "Artifacts, one at a time: noise, outliers, dropout, density, misregistration")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--levels", args->levels,
                  "Levels per artifact (a count, spaced geometrically from harmless to severe) "
                  "or, with one artifact, the values themselves")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--methods", args->methods, "fans and the baselines")
      ->delimiter(',')
      ->check(CLI::IsMember(kAllMethods))
      ->capture_default_str();
  cmd->add_option("--points", args->points, "About this many merged points per level")
      ->check(CLI::Range(std::size_t(1000), std::size_t(50000000)))
      ->capture_default_str();
  cmd->add_option("--views", args->views, "Virtual scans per level")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--eval-views", args->evalViews, "Evaluation views")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--eval-size", args->evalSize, "Evaluation image size, pixels")
      ->check(CLI::Range(16, 4096))
      ->capture_default_str();
  cmd->add_option("--eval-samples", args->evalSamples, "Evaluation surface samples per mesh")
      ->check(CLI::Range(std::size_t(100), std::size_t(10000000)))
      ->capture_default_str();
  cmd->add_option("--time-limit", args->timeLimit, "Seconds one run may take")
      ->capture_default_str();
  cmd->add_option("--address-space-limit-gb,--memory-limit-gb", args->addressSpaceLimitGb,
                  "Address space (virtual memory, RLIMIT_AS) one run may map, GiB")
      ->capture_default_str();
  cmd->add_option("--settings", args->settings,
                  "The baselines' settings: defaults (the libraries' documented defaults, what a "
                  "user gets) or matched (resolution tied to the spacing; cgal-poisson and "
                  "pcl-hoppe then take minutes per level)")
      ->check(CLI::IsMember({"defaults", "matched"}))
      ->capture_default_str();
  cmd->callback([args, &cli] {
    cli.setAction([args, &cli] {
      Sweep(*args, cli).run();
      return kOk;
    });
  });
}

}  // namespace pf::cli
