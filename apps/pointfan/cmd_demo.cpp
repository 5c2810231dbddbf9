// `pointfan demo`: the whole workbench on the default data. Virtual range scans of CGAL's
// bunny (or real scans with --scans) are registered and merged, smoothed, reduced, shown as
// triangle fans and as splats, reconstructed by every baseline, evaluated against the
// reference from the same cameras, timed against the paper's Table 1, and written up as one
// HTML page. Each step runs as a child process of this program with a time limit, so a
// baseline that fails only marks its row.

#include "apps/pointfan/cli.h"
#include "apps/pointfan/report.h"
#include "apps/pointfan/subprocess.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/conf.h"
#include "pointcloud/io.h"

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

struct DemoArgs {
  std::string out;
  std::string mesh;       // scanned virtually; also the reference
  std::string scans;      // a .conf of real scans instead of virtual ones
  std::string reference;  // reference mesh for the metrics (default: the scanned mesh)
  std::vector<std::string> methods = {"cgal-delaunay", "cgal-alpha", "cgal-poisson", "pcl-gp3",
                                      "pcl-hoppe",     "open3d-bpa", "open3d-tsdf"};
  int views = 8;
  std::size_t points = 40000;  // the reduced cloud everything is reconstructed from
  double timeLimit = 120;
  bool quick = false;
  bool noTable = false;
};

struct Step {
  std::string name;
  ChildResult result;
};

std::string fmt(double v, const char* format = "%.4g") {
  if (!std::isfinite(v)) return "-";
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

std::string jsonNumber(const nlohmann::json& j, const std::string& key,
                       const char* format = "%.4g") {
  if (!j.contains(key) || !j[key].is_number()) return "-";
  return fmt(j[key].get<double>(), format);
}

// Rotation (degrees) and translation (model units) between two poses.
std::pair<double, double> poseError(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix4d d = a.inverse() * b;
  const double c = std::clamp((d.block<3, 3>(0, 0).trace() - 1.0) / 2.0, -1.0, 1.0);
  return {std::acos(c) * 180.0 / M_PI, d.block<3, 1>(0, 3).norm()};
}

std::string commandLine(const std::vector<std::string>& args) {
  std::string s = "pointfan";
  for (const auto& a : args) s += " " + a;
  return s;
}

// Moves merged.ply and registered.conf in `dir` from the first scan's frame to the frame of
// `truth` (the scanner's true poses): p -> T0 p with T0 the first scan's true pose.
void toWorldFrame(const fs::path& dir, const pointcloud::Conf& truth) {
  if (truth.scans.empty()) return;
  const Eigen::Matrix4d t0 = truth.scans[0].pose;
  const Eigen::Matrix3d r0 = t0.topLeftCorner<3, 3>();
  const Eigen::Vector3d o0 = t0.topRightCorner<3, 1>();
  pointcloud::ReadResult merged = pointcloud::readFile(dir / "merged.ply");
  auto& cloud = merged.mesh.vertices;
  for (auto& p : cloud.positions) p = r0 * p + o0;
  for (auto& n : cloud.normals) n = (r0.cast<float>() * n).normalized();
  for (auto& s : cloud.scanners) s = r0 * s + o0;
  pointcloud::WriteOptions w;
  for (const std::string& c : merged.comments) {
    std::istringstream in(c);
    std::string key;
    std::size_t index = 0;
    Eigen::Vector3d x;
    if (in >> key >> index >> x.x() >> x.y() >> x.z() && key == "pointfan_scanner") {
      x = r0 * x + o0;
      std::ostringstream line;
      line << std::setprecision(17) << "pointfan_scanner " << index << ' ' << x.x() << ' ' << x.y()
           << ' ' << x.z();
      w.comments.push_back(line.str());
    } else {
      w.comments.push_back(c);
    }
  }
  pointcloud::writePly(dir / "merged.ply", merged.mesh, w);
  pointcloud::Conf registered = pointcloud::readConf(dir / "registered.conf");
  for (auto& s : registered.scans) s.pose = t0 * s.pose;
  pointcloud::writeConf(dir / "registered.conf", registered);
}

// The modelling examples of Section 6 for any object, placed by its shape: `pullEdit` pulls
// the part around the point farthest from the centroid outward by 6 % of the bounding-box
// diagonal with a smooth falloff (an edit file for `pointfan edit`); `biteSphere` is a
// near-uniform sphere of points with outward normals, radius 12 % of the diagonal, centred at
// the point farthest from that one, for `pointfan csg --op difference`.
struct ModellingPlan {
  nlohmann::json pullEdit;
  pointcloud::PointCloud biteSphere;
};

ModellingPlan modellingPlan(const pointcloud::PointCloud& cloud) {
  ModellingPlan plan;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.positions) centroid += p;
  centroid /= double(std::max<std::size_t>(1, cloud.size()));
  auto farthestFrom = [&](const Eigen::Vector3d& from) {
    Eigen::Vector3d best = from;
    double bestDistance = -1.0;
    for (const auto& p : cloud.positions) {
      const double d = (p - from).squaredNorm();
      if (d > bestDistance) bestDistance = d, best = p;
    }
    return best;
  };
  const double diagonal = pointcloud::boundingBox(cloud.positions).diagonal().norm();
  const Eigen::Vector3d tip = farthestFrom(centroid);
  const Eigen::Vector3d pull = 0.06 * diagonal * (tip - centroid).normalized();
  plan.pullEdit = {
      {"transform", {1, 0, 0, pull.x(), 0, 1, 0, pull.y(), 0, 0, 1, pull.z(), 0, 0, 0, 1}},
      {"region", {{"center", {tip.x(), tip.y(), tip.z()}}, {"radius", 0.12 * diagonal}}},
      {"falloff", 0.12 * diagonal}};
  const Eigen::Vector3d centre = farthestFrom(tip);
  const double radius = 0.12 * diagonal;
  const int n = 6000;  // Fibonacci spiral: near-uniform spacing, so the fans close
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - z * z);
    const double phi = 2.399963229728653 * i;
    const Eigen::Vector3d u(r * std::cos(phi), r * std::sin(phi), z);
    plan.biteSphere.positions.push_back(centre + radius * u);
    plan.biteSphere.normals.push_back(u.cast<float>());
  }
  return plan;
}

}  // namespace

void add_demo_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<DemoArgs>();
  auto* cmd = app.add_subcommand(
      "demo", std::string(moduleCommandDescription("demo")));
  cmd->add_option("--out", args->out, "Output folder (created): report.html and what it shows")
      ->required();
  cmd->add_option("--mesh", args->mesh,
                  "Mesh scanned virtually (default: the set-up's meshes/bunny00.off)");
  cmd->add_option("--scans", args->scans,
                  "A Stanford .conf of real range scans, instead of virtual scans");
  cmd->add_option("--reference", args->reference,
                  "Reference mesh for the metrics (default: the scanned mesh)");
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
  cmd->add_flag("--quick", args->quick,
                "A small run (a few seconds): fewer, smaller scans, fast baselines only");
  cmd->add_flag("--no-table", args->noTable, "Skip the timing table");
  cmd->callback([args, &cli] {
    cli.setAction([args, &cli] {
      DemoArgs a = *args;
      if (a.quick) {
        a.views = std::min(a.views, 4);
        a.points = std::min<std::size_t>(a.points, 4000);
        a.methods = {"cgal-delaunay", "pcl-gp3", "open3d-bpa"};
      }
      const bool virtualScans = a.scans.empty();
      const fs::path mesh =
          a.mesh.empty() ? fs::path(defaultDataDir()) / "meshes/bunny00.off" : fs::path(a.mesh);
      if (virtualScans)
        requireInputFile(mesh);
      else
        requireInputFile(a.scans);
      const fs::path reference = !a.reference.empty() ? fs::path(a.reference)
                                 : virtualScans       ? mesh
                                                      : fs::path();
      if (!reference.empty()) requireInputFile(reference);

      const fs::path dir = a.out;
      std::error_code ec;
      fs::create_directories(dir / "steps", ec);
      if (!fs::is_directory(dir / "steps")) throw InputError(a.out + ": cannot create the folder");
      cli.declareOutput(dir);
      ChildLimits limits;
      limits.seconds = a.timeLimit;
      const std::string threads = std::to_string(cli.threads), seed = std::to_string(cli.seed);

      std::vector<Step> steps;
      int stepNo = 0;
      const int totalSteps = 19 + int(a.methods.size());
      // run() hands out references into `steps`, kept for the report: no reallocation.
      steps.reserve(std::size_t(totalSteps) + 1);
      auto run = [&](const std::string& name, std::vector<std::string> command,
                     bool required) -> const ChildResult& {
        reportProgress(cli.progress(), "demo: " + name, double(stepNo++) / totalSteps);
        command.insert(command.end(), {"--threads", threads, "--seed", seed});
        steps.push_back({name, runChild(command, limits, dir / "steps" / (name + ".json"))});
        const ChildResult& r = steps.back().result;
        cli.out() << "demo: " << name << ": " << r.describe() << " (" << fmt(r.wallSeconds, "%.1f")
                  << " s)\n";
        if (required && !r.ok())
          throw JobFailed("demo step '" + name + "' " + r.describe() + ": " + r.stderrTail);
        return r;
      };
      auto file = [&](const std::string& name) { return (dir / name).string(); };

      // 1-2. Scans and registration.
      fs::path conf = a.scans;
      if (virtualScans) {
        run("scan",
            {"scan", mesh.string(), "--out", file("scans"), "--views", std::to_string(a.views),
             "--width", a.quick ? "200" : "480", "--height", a.quick ? "150" : "360", "--noise",
             "0.001", "--pose-error-deg", "3", "--pose-error-mm", "3"},
            true);
        conf = dir / "scans" / "scans.conf";
      }
      run("merge",
          {"merge", "--conf", conf.string(), "--out", file("merged.ply"), "--poses", "refine",
           "--out-conf", file("registered.conf")},
          true);
      // The merge is in the first scan's frame; the reference mesh is in the world frame of the
      // virtual scans. The first scan's true pose takes the merged cloud (and the registered
      // poses) there, so that every candidate is rendered and measured where the reference is;
      // registration errors are relative to the first scan and do not change.
      if (virtualScans) toWorldFrame(dir, pointcloud::readConf(dir / "scans" / "truth.conf"));
      // 3-5. Smoothing, reduction, fans and splats.
      run("smooth",
          {"smooth", file("merged.ply"), "--out", file("smoothed.ply"), "--iterations", "5"}, true);
      run("reduce",
          {"reduce", file("smoothed.ply"), "--out", file("reduced.ply"), "--points",
           std::to_string(a.points)},
          true);
      run("fans", {"fans", file("reduced.ply"), "--out", file("fans.ply")}, true);
      run("normals", {"normals", file("reduced.ply"), "--out", file("splats.ply")}, true);
      // 6. Baselines.
      std::vector<std::pair<std::string, std::string>> candidates = {
          {"fans", file("fans.ply")}, {"splats", file("splats.ply")}};
      for (const auto& method : a.methods) {
        const std::string in =
            method == "open3d-tsdf" ? file("registered.conf") : file("reduced.ply");
        const auto& r = run(
            method, {"reconstruct", in, "--method", method, "--out", file(method + ".ply")}, false);
        if (r.ok()) candidates.emplace_back(method, file(method + ".ply"));
      }
      // 7. Modelling (Section 6): a multiresolution edit and a CSG difference of the reduced
      // cloud, shown as fans from the same cameras as the unedited fans.
      bool modelled = false;
      {
        fs::create_directories(dir / "modelling", ec);
        const ModellingPlan plan = modellingPlan(pointcloud::readPointCloud(dir / "reduced.ply"));
        pointcloud::writeTextFileAtomically(dir / "modelling" / "pull.json",
                                            plan.pullEdit.dump(2) + "\n");
        pointcloud::writePly(dir / "modelling" / "sphere.ply", plan.biteSphere);
        const bool edited =
            run("edit",
                {"edit", file("reduced.ply"), "--level", "0.1", "--edit",
                 file("modelling/pull.json"), "--out", file("modelling/edited.ply")},
                false)
                .ok() &&
            run("edit-fans",
                {"fans", file("modelling/edited.ply"), "--out", file("modelling/edited-fans.ply")},
                false)
                .ok();
        // The merged scans are open where no scanner looked (under the object): --allow-open
        // lets CSG go on, with its warning in the step's JSON.
        const bool cut =
            run("csg",
                {"csg", file("reduced.ply"), file("modelling/sphere.ply"), "--op", "difference",
                 "--out", file("modelling/csg.ply"), "--allow-open"},
                false)
                .ok() &&
            run("csg-fans",
                {"fans", file("modelling/csg.ply"), "--out", file("modelling/csg-fans.ply")}, false)
                .ok();
        if (edited && cut) {
          modelled = run("render-modelling",
                         {"render", file("fans.ply"), file("modelling/edited-fans.ply"),
                          file("modelling/csg-fans.ply"), "--out", file("modelling/images"),
                          "--views", "4", "--size", a.quick ? "160" : "320"},
                         false)
                         .ok();
        }
      }
      // 7b. Figure 7 of the paper (Section 5.1): the same cloud reduced to 42 % by the
      // distance term M_d alone and by the full information content M, each measured as the
      // distance from the original points to the fans of the reduced cloud, and both shown as
      // fans from the same cameras.
      const nlohmann::json *figure7d = nullptr, *figure7m = nullptr;
      bool figure7 = false;
      {
        fs::create_directories(dir / "figure7", ec);
        const fs::path source = virtualScans         ? mesh
                                : !reference.empty() ? reference
                                                     : dir / "smoothed.ply";
        const auto& rd = run("figure7-distances",
                             {"reduce", source.string(), "--out", file("figure7/distances.ply"),
                              "--keep", "0.42", "--weights", "d=1", "--measure"},
                             false);
        if (rd.ok()) figure7d = &rd.json;
        const auto& rm = run("figure7-information",
                             {"reduce", source.string(), "--out", file("figure7/information.ply"),
                              "--keep", "0.42", "--measure"},
                             false);
        if (rm.ok()) figure7m = &rm.json;
        if (figure7d && figure7m &&
            run("figure7-fans-distances",
                {"fans", file("figure7/distances.ply"), "--out",
                 file("figure7/distances-fans.ply")},
                false)
                .ok() &&
            run("figure7-fans-information",
                {"fans", file("figure7/information.ply"), "--out",
                 file("figure7/information-fans.ply")},
                false)
                .ok()) {
          figure7 = run("render-figure7",
                        {"render", file("figure7/distances-fans.ply"),
                         file("figure7/information-fans.ply"), "--out", file("figure7/images"),
                         "--views", "4", "--size", a.quick ? "200" : "360"},
                        false)
                        .ok();
        }
      }
      // 8. Evaluation.
      const ChildResult* evaluation = nullptr;
      if (!reference.empty()) {
        std::vector<std::string> command = {"evaluate",
                                            "--reference",
                                            reference.string(),
                                            "--out",
                                            file("eval"),
                                            "--views",
                                            std::to_string(a.views),
                                            "--size",
                                            a.quick ? "160" : "384"};
        for (const auto& [name, path] : candidates)
          command.insert(command.end(), {"--candidate", name + "=" + path});
        evaluation = &run("evaluate", command, true);
      }
      // 9. The timing table.
      const ChildResult* table = nullptr;
      if (!a.noTable) {
        std::string methods = "fans";
        for (const auto& m : a.methods)
          if (m != "open3d-tsdf") methods += "," + m;
        std::vector<std::string> command = {"table1",
                                            "--out",
                                            file("table1"),
                                            "--sizes",
                                            a.quick ? "1248,2600" : "1248,9223,47109",
                                            "--methods",
                                            methods,
                                            "--time-limit",
                                            fmt(a.timeLimit, "%.0f")};
        if (virtualScans) command.insert(command.end(), {"--source", mesh.string()});
        ChildLimits tableLimits = limits;
        tableLimits.seconds = a.timeLimit * double(a.methods.size() + 2) * 3;
        steps.push_back({"table1", runChild(command, tableLimits, dir / "steps" / "table1.json")});
        table = &steps.back().result;
        cli.out() << "demo: table1: " << table->describe() << "\n";
      }

      // Registration errors against the truth (virtual scans only).
      nlohmann::json registration = nlohmann::json::array();
      if (virtualScans) {
        const auto truth = pointcloud::readConf(dir / "scans" / "truth.conf");
        const auto start = pointcloud::readConf(dir / "scans" / "scans.conf");
        const auto found = pointcloud::readConf(dir / "registered.conf");
        // Poses are compared relative to the first scan: registration fixes scan 0's frame.
        for (std::size_t i = 0;
             i < truth.scans.size() && i < found.scans.size() && i < start.scans.size(); ++i) {
          const Eigen::Matrix4d t = truth.scans[0].pose.inverse() * truth.scans[i].pose;
          const Eigen::Matrix4d s = start.scans[0].pose.inverse() * start.scans[i].pose;
          const Eigen::Matrix4d f = found.scans[0].pose.inverse() * found.scans[i].pose;
          const auto [r0, t0] = poseError(t, s);
          const auto [r1, t1] = poseError(t, f);
          registration.push_back({{"scan", truth.scans[i].file.filename().string()},
                                  {"start_rotation_deg", r0},
                                  {"start_translation", t0},
                                  {"rotation_deg", r1},
                                  {"translation", t1}});
        }
      }

      // The report.
      std::ostringstream html;
      html << "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>pointfan "
              "demo</title>\n"
           << "<style>body{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 "
              "1em;color:#222}"
              "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px "
              "8px;text-align:right}"
              "th{background:#f4f4f4}td:first-child,th:first-child{text-align:left}img{display:"
              "block}"
              ".grid "
              "td{padding:2px;text-align:center;font-size:12px}code{background:#f4f4f4;padding:1px "
              "4px}</style>\n"
           << "<script>window.addEventListener('load',()=>{const im=[...document.images];"
              "const bad=im.filter(i=>!(i.complete&&i.naturalWidth>0));"
              "document.body.dataset.images=im.length;document.body.dataset.imagesFailed=bad."
              "length;});</script>\n"
           << "</head><body>\n<h1>pointfan: point clouds against reconstructed meshes</h1>\n"
           << "<p>After L. Linsen, <i>Point Cloud Representation</i> (2001): a scanned object "
              "shown as triangle fans over "
              "angle-criterion neighbourhoods, with no mesh generation, compared with the "
              "reconstructions in use today.</p>\n";
      html << "<h2>Pipeline</h2>\n<table><tr><th>step</th><th>command</th><th>result</"
              "th><th>seconds</th></tr>\n";
      for (const auto& s : steps)
        html << "<tr><td>" << htmlEscape(s.name) << "</td><td style=\"text-align:left\"><code>"
             << htmlEscape(commandLine(s.result.args)) << "</code></td><td>"
             << htmlEscape(s.result.describe()) << "</td><td>" << fmt(s.result.wallSeconds, "%.2f")
             << "</td></tr>\n";
      html << "</table>\n";

      // Merge figures.
      const nlohmann::json* merge = nullptr;
      for (const auto& s : steps)
        if (s.name == "merge") merge = &s.result.json;
      if (merge) {
        html << "<h2>Registration and merging</h2>\n<p>" << jsonNumber(*merge, "points_in", "%.0f")
             << " scan points in, " << jsonNumber(*merge, "overlap_points", "%.0f")
             << " in overlaps, " << jsonNumber(*merge, "points_out", "%.0f")
             << " out after overlap smoothing and reduction; converged: "
             << (merge->value("converged", false) ? "yes" : "no") << ".</p>\n";
        if (merge->contains("scans")) {
          html << "<table><tr><th>scan</th><th>points</th><th>RMSE</th><th>fitness</th>";
          if (!registration.empty())
            html << "<th>start error (deg / units)</th><th>final error (deg / units)</th>";
          html << "</tr>\n";
          std::size_t i = 0;
          for (const auto& sc : (*merge)["scans"]) {
            html << "<tr><td>"
                 << htmlEscape(fs::path(sc.value("file", std::string())).filename().string())
                 << "</td><td>" << jsonNumber(sc, "points", "%.0f") << "</td><td>"
                 << jsonNumber(sc, "rmse") << "</td><td>" << jsonNumber(sc, "fitness", "%.3f")
                 << "</td>";
            if (i < registration.size())
              html << "<td>" << fmt(registration[i]["start_rotation_deg"].get<double>(), "%.3f")
                   << " / " << fmt(registration[i]["start_translation"].get<double>())
                   << "</td><td>" << fmt(registration[i]["rotation_deg"].get<double>(), "%.3f")
                   << " / " << fmt(registration[i]["translation"].get<double>()) << "</td>";
            html << "</tr>\n";
            ++i;
          }
          html << "</table>\n";
        }
        if (merge->contains("seconds"))
          html << "<p>Seconds: registration "
               << jsonNumber((*merge)["seconds"], "registration", "%.2f") << ", merge "
               << jsonNumber((*merge)["seconds"], "merge", "%.2f") << ", overlap smoothing "
               << jsonNumber((*merge)["seconds"], "overlap_smoothing", "%.2f")
               << ", overlap reduction "
               << jsonNumber((*merge)["seconds"], "overlap_reduction", "%.2f") << ".</p>\n";
      }

      // A picture-grid cell: the image at `rel` (relative to the report), or "-" when missing.
      auto image = [&](const std::string& rel, int width) {
        if (!fs::exists(dir / rel)) return std::string("<td>-</td>");
        return "<td><img src=\"" + htmlEscape(rel) + "\" width=\"" + std::to_string(width) +
               "\" alt=\"" + htmlEscape(rel) + "\"></td>";
      };
      // Table rows of `render`'s shaded images, one row per view, one column per stem
      // ("DIR/images/I-NAME"; the file is STEM-vNN-shaded.png).
      auto viewRows = [&](const std::vector<std::string>& stems, int views, int width) {
        std::string rows;
        for (int v = 0; v < views; ++v) {
          char suffix[32];
          std::snprintf(suffix, sizeof suffix, "-v%02d-shaded.png", v);
          rows += "<tr><td>" + std::to_string(v) + "</td>";
          for (const auto& stem : stems) rows += image(stem + suffix, width);
          rows += "</tr>\n";
        }
        return rows;
      };

      // Metrics and pictures.
      if (evaluation && evaluation->ok()) {
        const auto& ev = evaluation->json;
        html << "<h2>Metrics against the reference</h2>\n<p>Reference: <code>"
             << htmlEscape(reference.string()) << "</code>, " << ev.value("views", 0)
             << " views. Image metrics on the shaded images (PSNR capped at "
             << jsonNumber(ev, "psnr_cap_db", "%.0f")
             << " dB); depth RMSE and normal error on pixels both hit; "
             << "Chamfer and Hausdorff from dense surface samples both ways; F-score at 0.5 % of "
                "the diagonal.</p>\n"
             << "<table><tr><th>candidate</th><th>PSNR</th><th>SSIM</th><th>depth "
                "RMSE</th><th>normal error (deg)</th>"
             << "<th>coverage</th><th>silhouette "
                "IoU</th><th>Chamfer</th><th>Hausdorff</th><th>F-score</th></tr>\n";
        for (const auto& [name, path] : candidates) {
          if (!ev["candidates"].contains(name)) continue;
          const auto& c = ev["candidates"][name];
          html << "<tr><td>" << htmlEscape(name) << "</td><td>" << jsonNumber(c, "psnr", "%.2f")
               << "</td><td>" << jsonNumber(c, "ssim", "%.4f") << "</td><td>"
               << jsonNumber(c, "depth_rmse") << "</td><td>"
               << jsonNumber(c, "normal_error_deg", "%.2f") << "</td><td>"
               << jsonNumber(c, "coverage", "%.4f") << "</td><td>"
               << jsonNumber(c, "silhouette_iou", "%.4f") << "</td><td>" << jsonNumber(c, "chamfer")
               << "</td><td>" << jsonNumber(c, "hausdorff") << "</td><td>"
               << jsonNumber(c, "fscore", "%.4f") << "</td></tr>\n";
        }
        html << "</table>\n";
        for (const char* kind : {"shaded", "shaded-diff"}) {
          html << "<h3>"
               << (std::string(kind) == "shaded" ? "Pictures from the same cameras"
                                                 : "Difference to the reference")
               << "</h3>\n<table class=\"grid\"><tr><th>view</th>";
          if (std::string(kind) == "shaded") html << "<th>reference</th>";
          for (const auto& [name, path] : candidates) html << "<th>" << htmlEscape(name) << "</th>";
          html << "</tr>\n";
          for (int v = 0; v < ev.value("views", 0); ++v) {
            char suffix[16];
            std::snprintf(suffix, sizeof suffix, "-v%02d-", v);
            html << "<tr><td>" << v << "</td>";
            if (std::string(kind) == "shaded")
              html << image("eval/reference" + std::string(suffix) + "shaded.png", 160);
            for (const auto& [name, path] : candidates)
              html << image("eval/" + name + suffix + kind + ".png", 160);
            html << "</tr>\n";
          }
          html << "</table>\n";
        }
        html << "<h3>Distance to the reference (histograms)</h3>\n<table class=\"grid\"><tr>";
        for (const auto& [name, path] : candidates) html << "<th>" << htmlEscape(name) << "</th>";
        html << "</tr><tr>";
        for (const auto& [name, path] : candidates)
          html << image("eval/" + name + "-distances-histogram.png", 220);
        html
            << "</tr></table>\n<p>Per-point distances: <code>eval/NAME-distances.ply</code> (float "
               "property "
               "<code>distance</code>; opens in MeshLab and CloudCompare as a scalar field).</p>\n";
      } else if (evaluation) {
        html << "<h2>Metrics</h2><p>The evaluation " << htmlEscape(evaluation->describe()) << ": "
             << htmlEscape(evaluation->stderrTail) << "</p>\n";
      } else {
        html << "<h2>Metrics</h2><p>No reference mesh was given (<code>--reference</code>), so no "
                "metrics.</p>\n";
      }

      // Modelling pictures.
      if (modelled) {
        html
            << "<h2>Modelling (Section 6)</h2>\n<p>Multiresolution editing: <code>pointfan edit "
               "reduced.ply --level 0.1 --edit modelling/pull.json</code> reduces the cloud to 10 "
               "%, moves that level (the part around the point farthest from the centre, pulled "
               "out by 6 % of the diagonal with a smooth falloff) and reinserts the deleted points "
               "with their detail vectors in local frames. Point-cloud CSG: <code>pointfan csg "
               "reduced.ply modelling/sphere.ply --op difference</code> removes a sphere of "
               "points from the other end. Both results are shown as fans, from the same "
               "cameras as the unedited fans.</p>\n<table class=\"grid\"><tr><th>view</th>"
               "<th>fans</th><th>edited</th><th>CSG difference</th></tr>\n";
        html << viewRows({"modelling/images/0-fans", "modelling/images/1-edited-fans",
                          "modelling/images/2-csg-fans"},
                         4, 240)
             << "</table>\n";
      }

      if (figure7) {
        html << "<h2>Information content: the paper's Figure 7 (Section 5.1)</h2>\n<p>The same "
                "cloud reduced to 42 % by the distance term M<sub>d</sub> alone (<code>pointfan "
                "reduce --keep 0.42 --weights d=1</code>) and by the full information content M "
                "(<code>--keep 0.42</code>: M<sub>d</sub> + M<sub>p</sub> + M<sub>c</sub> + "
                "M<sub>u</sub>), each measured as the distance from the original points to the "
                "triangle fans of the reduced cloud (<code>--measure</code>), and both shown as "
                "fans from the same cameras. The paper's claim: the full M keeps the fine detail "
                "that M<sub>d</sub> alone smooths away, so its distance is lower.</p>\n"
             << "<table><tr><th>weights</th><th>points kept</th><th>mean distance</th>"
                "<th>95th percentile</th><th>max</th></tr>\n";
        for (const auto& [name, j] :
             {std::pair{"M<sub>d</sub> alone", figure7d}, std::pair{"full M", figure7m}})
          html << "<tr><td>" << name << "</td><td>" << jsonNumber(*j, "points_out", "%.0f")
               << " of " << jsonNumber(*j, "points_in", "%.0f") << "</td><td>"
               << jsonNumber(*j, "fan_distance_mean") << "</td><td>"
               << jsonNumber(*j, "fan_distance_p95") << "</td><td>"
               << jsonNumber(*j, "fan_distance_max") << "</td></tr>\n";
        html << "</table>\n<table class=\"grid\"><tr><th>view</th><th>M<sub>d</sub> alone</th>"
                "<th>full M</th></tr>\n";
        html << viewRows({"figure7/images/0-distances-fans", "figure7/images/1-information-fans"},
                         4, 360)
             << "</table>\n";
      }

      // Timing table.
      if (table && table->ok() && fs::exists(dir / "table1" / "table1.json")) {
        std::ifstream in(dir / "table1" / "table1.json");
        const auto t = nlohmann::json::parse(in);
        html << "<h2>Timing: the paper's Table 1 on this machine</h2>\n<p>"
             << htmlEscape(t["machine"].value("cpu", std::string())) << ", "
             << t["machine"].value("cores", 0)
             << " cores. Seconds of computing, each method in its own process. "
             << "Full table: <code>pointfan table1 --out "
                "DIR</code>.</p>\n<table><tr><th>method</th><th>points</th>"
             << "<th>seconds</th><th>status</th></tr>\n";
        for (const auto& r : t["rows"])
          html << "<tr><td>" << htmlEscape(r.value("method", std::string())) << "</td><td>"
               << r.value("points", 0) << "</td><td>" << jsonNumber(r, "seconds", "%.3f")
               << "</td><td>" << htmlEscape(r.value("status", std::string())) << "</td></tr>\n";
        html << "</table>\n<img src=\"table1/table1.svg\" alt=\"time against points\" "
                "width=\"720\">\n"
             << "<h3>As printed in the paper (2001 "
                "machines)</h3>\n<table><tr><th>method</th><th>points</th><th>computer</"
                "th><th>time</th></tr>\n";
        for (const auto& r : t["paper"])
          html << "<tr><td>" << htmlEscape(r["method"].get<std::string>()) << "</td><td>"
               << r["points"] << "</td><td>" << htmlEscape(r["computer"].get<std::string>())
               << "</td><td>" << htmlEscape(r["time"].get<std::string>()) << "</td></tr>\n";
        html << "</table>\n";
      }
      html << "<h2>Data</h2>\n<p>Stanford Bunny: Stanford Computer Graphics Laboratory, Stanford "
              "3D Scanning Repository "
              "(range scans and the zippered reference mesh). <code>bunny00.off</code> is the "
              "Stanford bunny as re-meshed "
              "and shipped with CGAL's demo data (Debian package "
              "<code>libcgal-demo</code>).</p>\n</body></html>\n";
      pointcloud::writeTextFileAtomically(dir / "report.html", html.str());
      reportProgress(cli.progress(), "demo", 1.0);

      nlohmann::json stepsJson = nlohmann::json::array();
      for (const auto& s : steps)
        stepsJson.push_back({{"step", s.name},
                             {"status", s.result.describe()},
                             {"seconds", s.result.wallSeconds},
                             {"figures", s.result.json}});
      cli.json["steps"] = stepsJson;
      cli.json["registration_errors"] = registration;
      cli.json["report"] = (dir / "report.html").string();
      cli.out() << "demo: report written to " << (dir / "report.html").string() << "\n";
      return kOk;
    });
  });
}

}  // namespace pf::cli
