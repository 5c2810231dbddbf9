// `pointfan demo`: the whole workbench on the default data. Virtual range scans of CGAL's
// bunny (or real scans with --scans) are registered and merged, smoothed, reduced, shown as
// triangle fans and as splats, reconstructed by every baseline, evaluated against the
// reference from the same cameras, timed against the paper's Table 1, and written up as one
// HTML page. Each step runs as a child process of this program with a time limit, so a
// baseline that fails only marks its row (apps/pointfan/demo_pipeline.h); the page is built
// from the folder by the code of `pointfan report` (apps/pointfan/report_page.h), with the
// demo's record of its steps (apps/pointfan/demo_report.h); the geometry built for the steps is
// apps/pointfan/demo_geometry.h.

#include "apps/pointfan/cli.h"
#include "apps/pointfan/demo_geometry.h"
#include "apps/pointfan/demo_pipeline.h"
#include "apps/pointfan/demo_report.h"
#include "apps/pointfan/report.h"
#include "apps/pointfan/report_page.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/conf.h"
#include "pointcloud/io.h"
#include "registration/pose_error.h"

#include <algorithm>
#include <optional>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

struct DemoArgs {
  std::string out;
  std::string mesh;       // scanned virtually; also the reference
  std::string scans;      // a .conf of real scans instead of virtual ones
  std::string reference;  // reference mesh for the metrics (default: the scanned mesh)
  std::string sweep;      // a robustness sweep's folder to link (default: OUT/sweep if there)
  std::string figures;    // a `pointfan figures` folder to link (default: OUT/figures if there)
  std::vector<std::string> methods = {"cgal-delaunay", "cgal-alpha", "cgal-poisson", "pcl-gp3",
                                      "pcl-hoppe",     "open3d-bpa", "open3d-tsdf"};
  int views = 8;
  std::size_t points = 40000;  // the reduced cloud everything is reconstructed from
  double timeLimit = 120;
  bool quick = false;
  bool noTable = false;
};

// One run of the demo: its inputs, its output folder and its steps.
struct Demo {
  DemoArgs args;             // after --quick
  bool virtualScans = true;  // scans made by `pointfan scan` from `mesh` (true poses known)
  fs::path mesh;             // the scanned mesh
  fs::path reference;        // the reference of the metrics; empty = none
  fs::path dir;              // the output folder
  Pipeline* steps = nullptr;

  std::string file(const std::string& name) const { return (dir / name).string(); }
  StepId run(const std::string& name, std::vector<std::string> command, bool required) {
    StepOptions o;
    o.required = required;
    return steps->run(name, std::move(command), o);
  }
  bool runOk(const std::string& name, std::vector<std::string> command) {
    return steps->ok(run(name, std::move(command), false));
  }
};

// The steps the progress bar counts to (every step of this run, when all of them succeed).
std::size_t plannedSteps(const Demo& d) {
  return (d.virtualScans ? 1 : 0) + 1 + 4 + 2 * d.args.methods.size() + 5 + 5 +
         (d.reference.empty() ? 0 : 1) + (d.args.noTable ? 0 : 1);
}

// 1-2. Scans and registration; returns the merge step.
StepId scanAndMerge(Demo& d) {
  fs::path conf = d.args.scans;
  if (d.virtualScans) {
    d.run(
        "scan",
        {"scan", d.mesh.string(), "--out", d.file("scans"), "--views", std::to_string(d.args.views),
         "--width", d.args.quick ? "200" : "480", "--height", d.args.quick ? "150" : "360",
         "--noise", "0.001", "--pose-error-deg", "3", "--pose-error-mm", "3"},
        true);
    conf = d.dir / "scans" / "scans.conf";
  }
  const StepId merge = d.run("merge",
                             {"merge", "--conf", conf.string(), "--out", d.file("merged.ply"),
                              "--poses", "refine", "--out-conf", d.file("registered.conf")},
                             true);
  // The merge is in the first scan's frame; the reference mesh is in the world frame of the
  // virtual scans. The first scan's true pose takes the merged cloud (and the registered
  // poses) there, so that every candidate is rendered and measured where the reference is;
  // registration errors are relative to the first scan and do not change.
  if (d.virtualScans) {
    const pointcloud::Conf truth = pointcloud::readConf(d.dir / "scans" / "truth.conf");
    if (!truth.scans.empty())
      moveMerge(d.dir / "merged.ply", d.dir / "registered.conf", truth.scans[0].pose);
  }
  return merge;
}

// 3-5. Smoothing, reduction, fans and splats.
void smoothReduceAndShow(Demo& d) {
  d.run("smooth",
        {"smooth", d.file("merged.ply"), "--out", d.file("smoothed.ply"), "--iterations", "5"},
        true);
  d.run("reduce",
        {"reduce", d.file("smoothed.ply"), "--out", d.file("reduced.ply"), "--points",
         std::to_string(d.args.points)},
        true);
  d.run("fans", {"fans", d.file("reduced.ply"), "--out", d.file("fans.ply")}, true);
  d.run("normals", {"normals", d.file("reduced.ply"), "--out", d.file("splats.ply")}, true);
}

// 6. Baselines; returns the candidates to evaluate, (name, file): fans, splats and every
// baseline that succeeded.
std::vector<std::pair<std::string, std::string>> baselines(Demo& d) {
  std::vector<std::pair<std::string, std::string>> candidates = {{"fans", d.file("fans.ply")},
                                                                 {"splats", d.file("splats.ply")}};
  // Each at the library's defaults and at the matched resolution: NAME-defaults, NAME-matched.
  for (const auto& method : d.args.methods) {
    const std::string in =
        method == "open3d-tsdf" ? d.file("registered.conf") : d.file("reduced.ply");
    for (const char* settings : {"defaults", "matched"}) {
      const std::string name = method + "-" + settings;
      if (d.runOk(name, {"reconstruct", in, "--method", method, "--settings", settings, "--out",
                         d.file(name + ".ply")}))
        candidates.emplace_back(name, d.file(name + ".ply"));
    }
  }
  return candidates;
}

// 7. Modelling (Section 6): a multiresolution edit and a CSG difference of the reduced cloud,
// shown as fans from the same cameras as the unedited fans. Whether the pictures were made.
bool modelling(Demo& d) {
  std::error_code ec;
  fs::create_directories(d.dir / "modelling", ec);
  const ModellingPlan plan = modellingPlan(pointcloud::readPointCloud(d.dir / "reduced.ply"));
  pointcloud::writeTextFileAtomically(d.dir / "modelling" / "pull.json",
                                      plan.pullEdit.dump(2) + "\n");
  pointcloud::writePly(d.dir / "modelling" / "sphere.ply", plan.biteSphere);
  const bool edited =
      d.runOk("edit", {"edit", d.file("reduced.ply"), "--level", "0.1", "--edit",
                       d.file("modelling/pull.json"), "--out", d.file("modelling/edited.ply")}) &&
      d.runOk("edit-fans", {"fans", d.file("modelling/edited.ply"), "--out",
                            d.file("modelling/edited-fans.ply")});
  // The merged scans are open where no scanner looked (under the object): --allow-open lets
  // CSG go on, with its warning in the step's JSON.
  const bool cut =
      d.runOk("csg", {"csg", d.file("reduced.ply"), d.file("modelling/sphere.ply"), "--op",
                      "difference", "--out", d.file("modelling/csg.ply"), "--allow-open"}) &&
      d.runOk("csg-fans",
              {"fans", d.file("modelling/csg.ply"), "--out", d.file("modelling/csg-fans.ply")});
  return edited && cut &&
         d.runOk("render-modelling",
                 {"render", d.file("fans.ply"), d.file("modelling/edited-fans.ply"),
                  d.file("modelling/csg-fans.ply"), "--out", d.file("modelling/images"), "--views",
                  "4", "--size", d.args.quick ? "160" : "320"});
}

// 7b. Figure 7 of the paper (Section 5.1): the same cloud reduced to 42 % by the distance term
// M_d alone and by the full information content M, each measured as the distance from the
// original points to the fans of the reduced cloud, and both shown as fans from the same
// cameras. The report finds both reductions by their JSON's weights.
void figure7(Demo& d) {
  std::error_code ec;
  fs::create_directories(d.dir / "figure7", ec);
  const fs::path source = d.virtualScans         ? d.mesh
                          : !d.reference.empty() ? d.reference
                                                 : d.dir / "smoothed.ply";
  const StepId distances =
      d.run("figure7-distances",
            {"reduce", source.string(), "--out", d.file("figure7/distances.ply"), "--keep", "0.42",
             "--weights", "d=1", "--measure"},
            false);
  const StepId information =
      d.run("figure7-information",
            {"reduce", source.string(), "--out", d.file("figure7/information.ply"), "--keep",
             "0.42", "--measure"},
            false);
  if (!d.steps->ok(distances) || !d.steps->ok(information)) return;
  d.runOk("figure7-fans-distances", {"fans", d.file("figure7/distances.ply"), "--out",
                                     d.file("figure7/distances-fans.ply")}) &&
      d.runOk("figure7-fans-information", {"fans", d.file("figure7/information.ply"), "--out",
                                           d.file("figure7/information-fans.ply")}) &&
      d.runOk("render-figure7",
              {"render", d.file("figure7/distances-fans.ply"),
               d.file("figure7/information-fans.ply"), "--out", d.file("figure7/images"), "--views",
               "4", "--size", d.args.quick ? "200" : "360"});
}

// 8. Evaluation of the candidates against the reference.
StepId evaluation(Demo& d, const std::vector<std::pair<std::string, std::string>>& candidates) {
  std::vector<std::string> command = {"evaluate",
                                      "--reference",
                                      d.reference.string(),
                                      "--out",
                                      d.file("eval"),
                                      "--views",
                                      std::to_string(d.args.views),
                                      "--size",
                                      d.args.quick ? "160" : "384"};
  for (const auto& [name, path] : candidates)
    command.insert(command.end(), {"--candidate", name + "=" + path});
  return d.run("evaluate", command, true);
}

// 9. The timing table. It runs with its own time limit (every method at every size), and
// without the demo's --threads and --seed, as it always has: table1 times the machine.
StepId timingTable(Demo& d) {
  std::string methods = "fans";
  for (const auto& m : d.args.methods)
    if (m != "open3d-tsdf") methods += "," + m;
  std::vector<std::string> command = {"table1",
                                      "--out",
                                      d.file("table1"),
                                      "--sizes",
                                      d.args.quick ? "1248,2600" : "1248,9223,47109",
                                      "--methods",
                                      methods,
                                      "--time-limit",
                                      formatNumber(d.args.timeLimit, "%.0f")};
  if (d.virtualScans) command.insert(command.end(), {"--source", d.mesh.string()});
  StepOptions o;
  o.inherit = false;
  o.seconds = d.args.timeLimit * double(2 * d.args.methods.size() + 2) * 3;
  return d.steps->run("table1", command, o);
}

// Registration errors against the truth (virtual scans only), per scan: the start (the
// scanner's perturbed poses) and the result, relative to the first scan.
nlohmann::json registrationErrors(const fs::path& dir) {
  const auto truth = pointcloud::readConf(dir / "scans" / "truth.conf");
  const auto start = pointcloud::readConf(dir / "scans" / "scans.conf");
  const auto found = pointcloud::readConf(dir / "registered.conf");
  auto poses = [](const pointcloud::Conf& conf) {
    std::vector<Eigen::Matrix4d> p;
    for (const auto& s : conf.scans) p.push_back(s.pose);
    return p;
  };
  const auto before = registration::poseErrorsRelativeToFirst(poses(truth), poses(start));
  const auto after = registration::poseErrorsRelativeToFirst(poses(truth), poses(found));
  nlohmann::json errors = nlohmann::json::array();
  for (std::size_t i = 0; i < before.size() && i < after.size(); ++i)
    errors.push_back({{"scan", truth.scans[i].file.filename().string()},
                      {"start_rotation_deg", before[i].rotationDeg},
                      {"start_translation", before[i].translation},
                      {"rotation_deg", after[i].rotationDeg},
                      {"translation", after[i].translation}});
  return errors;
}

int runDemo(DemoArgs a, Cli& cli) {
  if (a.quick) {
    a.views = std::min(a.views, 4);
    a.points = std::min<std::size_t>(a.points, 4000);
  }
  Demo d;
  d.virtualScans = a.scans.empty();
  d.mesh = a.mesh.empty() ? fs::path(defaultDataDir()) / "meshes/bunny00.off" : fs::path(a.mesh);
  if (d.virtualScans)
    requireInputFile(d.mesh);
  else
    requireInputFile(a.scans);
  d.reference = !a.reference.empty() ? fs::path(a.reference) : d.virtualScans ? d.mesh : fs::path();
  if (!d.reference.empty()) requireInputFile(d.reference);
  if (!a.sweep.empty() && !fs::exists(fs::path(a.sweep) / "sweep.json"))
    throw InputError(a.sweep +
                     ": not a sweep folder (no sweep.json; make one with pointfan sweep)");
  if (!a.figures.empty() && !fs::exists(fs::path(a.figures) / "index.html"))
    throw InputError(a.figures +
                     ": not a figures folder (no index.html; make one with pointfan figures)");
  d.dir = a.out;
  d.args = std::move(a);

  std::error_code ec;
  fs::create_directories(d.dir / "steps", ec);
  if (!fs::is_directory(d.dir / "steps"))
    throw InputError(d.args.out + ": cannot create the folder");
  cli.declareOutput(d.dir);

  PipelineOptions po;
  po.stepsDir = d.dir / "steps";
  po.limits.seconds = d.args.timeLimit;
  po.inherited = {"--threads", std::to_string(cli.threads), "--seed", std::to_string(cli.seed)};
  po.plannedSteps = plannedSteps(d);
  po.progress = cli.progress();
  po.log = &cli.out();
  Pipeline steps(std::move(po));
  d.steps = &steps;

  DemoRecord record;
  record.reference = d.reference;
  scanAndMerge(d);
  smoothReduceAndShow(d);
  const auto candidates = baselines(d);
  modelling(d);
  figure7(d);
  if (!d.reference.empty()) evaluation(d, candidates);
  if (!d.args.noTable) timingTable(d);
  if (d.virtualScans) record.registration = registrationErrors(d.dir);
  record.sweep = !d.args.sweep.empty()                        ? fs::path(d.args.sweep)
                 : fs::exists(d.dir / "sweep" / "sweep.json") ? d.dir / "sweep"
                                                              : fs::path();
  record.figures = !d.args.figures.empty()                        ? fs::path(d.args.figures)
                   : fs::exists(d.dir / "figures" / "index.html") ? d.dir / "figures"
                                                                  : fs::path();

  // The page: from the folder, as `pointfan report OUT --out OUT` builds it.
  pointcloud::writeTextFileAtomically(d.dir / "pipeline.json",
                                      demoPipelineJson(steps, record).dump(2) + "\n");
  const ReportResult page = writeReport(findReportInputs(d.dir), d.dir);
  reportProgress(cli.progress(), "demo", 1.0);

  nlohmann::json stepsJson = nlohmann::json::array();
  for (const auto& s : steps.steps())
    stepsJson.push_back({{"step", s.name},
                         {"status", s.result.describe()},
                         {"seconds", s.result.wallSeconds},
                         {"figures", s.result.json}});
  cli.json["steps"] = stepsJson;
  cli.json["registration_errors"] = record.registration;
  cli.json["report"] = (d.dir / "report.html").string();
  cli.json["summary"] = page.json["summary"];
  cli.out() << "demo: report written to " << (d.dir / "report.html").string() << "\n";
  return kOk;
}

}  // namespace

void add_demo_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<DemoArgs>();
  auto* cmd = app.add_subcommand("demo", std::string(moduleCommandDescription("demo")));
  cmd->add_option("--out", args->out, "Output folder (created): report.html and what it shows")
      ->required();
  cmd->add_option("--mesh", args->mesh,
                  "Mesh scanned virtually (default: the set-up's meshes/bunny00.off)");
  cmd->add_option("--scans", args->scans,
                  "A Stanford .conf of real range scans, instead of virtual scans");
  cmd->add_option("--reference", args->reference,
                  "Reference mesh for the metrics (default: the scanned mesh)");
  cmd->add_option("--sweep", args->sweep,
                  "A robustness sweep's folder (pointfan sweep --out) for the report to link and "
                  "show (default: OUT/sweep when there)");
  cmd->add_option("--figures", args->figures,
                  "A folder of the paper's figures (pointfan figures --out) for the report to "
                  "link (default: OUT/figures when there)");
  cmd->add_option("--methods", args->methods, "Baselines to run")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--views", args->views, "Scans and evaluation views")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--points", args->points, "Points of the reduced cloud")
      ->check(CLI::Range(100, 10000000))
      ->capture_default_str();
  cmd->add_option("--time-limit", args->timeLimit, "Seconds one step may take")
      ->capture_default_str();
  cmd->add_flag(
      "--quick", args->quick,
      "A small run: 4 views, smaller scans, 4,000 points, Table 1 at 1,248 and 2,600 points");
  cmd->add_flag("--no-table", args->noTable, "Skip the timing table");
  cmd->callback([args, &cli] { cli.setAction([args, &cli] { return runDemo(*args, cli); }); });
}

}  // namespace pf::cli
