// pointfan merge: registration of range scans and merging them into one cloud
// (registration/pose_graph.h, registration/coarse.h, registration/merge.h).

#include "apps/pointfan/cli.h"
#include "pointcloud/conf.h"
#include "registration/coarse.h"
#include "registration/merge.h"
#include "registration/pose_graph.h"
#include "registration/range_scan.h"

#include <Eigen/LU>

#include <iomanip>
#include <memory>
#include <optional>
#include <sstream>

namespace pf::cli {

namespace {

namespace fs = std::filesystem;
using registration::RangeScan;

struct MergeArgs {
  std::string conf;
  std::vector<std::string> scans;
  std::string out;
  std::string outConf;
  std::string poses;  // empty = refine with --conf, coarse with a list of scans
  std::string icp = "point-to-plane";
  std::string reduction = "information";
  bool noSmoothing = false;
  bool noReduction = false;
  int smoothingIterations = 2;
};

nlohmann::json poseJson(const Eigen::Matrix4d& m) {
  nlohmann::json a = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) a.push_back(m(r, c));
  return a;
}

std::string scanName(const std::vector<RangeScan>& scans, const std::string& reason) {
  // "scan 3 ..." in a library reason becomes the file name, which the user knows.
  const std::string key = "scan ";
  const auto at = reason.find(key);
  if (at == std::string::npos) return reason;
  std::size_t end = at + key.size();
  std::size_t index = 0;
  bool digits = false;
  while (end < reason.size() && std::isdigit(static_cast<unsigned char>(reason[end]))) {
    index = index * 10 + std::size_t(reason[end] - '0');
    ++end;
    digits = true;
  }
  if (!digits || index >= scans.size()) return reason;
  return reason.substr(0, at) + scans[index].file.string() + reason.substr(end);
}

}  // namespace

void add_merge_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<MergeArgs>();
  CLI::App* cmd = app.add_subcommand("merge", std::string(moduleCommandDescription("merge")));
  cmd->add_option("SCAN", args->scans, "Scan files (.ply, ...), the first one fixed");
  cmd->add_option("--conf", args->conf, "Stanford .conf file listing the scans and their poses");
  cmd->add_option("--out", args->out, "Merged cloud (.ply); carries normals, scan_id")->required();
  cmd->add_option("--out-conf", args->outConf, "Also write the registered poses as a .conf");
  cmd->add_option("--poses", args->poses,
                  "given: use the poses as they are; refine: ICP + pose graph from them; coarse: "
                  "find them from no pose (FPFH), then refine. Default: refine with --conf, "
                  "coarse with a list of scans")
      ->check(CLI::IsMember({"given", "refine", "coarse"}));
  cmd->add_option("--icp", args->icp, "Pairwise ICP: point-to-plane or generalized")
      ->capture_default_str()
      ->check(CLI::IsMember({"point-to-plane", "generalized"}));
  cmd->add_option("--overlap-reduction", args->reduction,
                  "information (Section 5.1: least information first among the redundant overlap "
                  "points, until the overlap has the single scans' spacing) or thinning "
                  "(spacing-based, greedy)")
      ->capture_default_str()
      ->check(CLI::IsMember({"thinning", "information"}));
  cmd->add_option("--smoothing-iterations", args->smoothingIterations,
                  "Iterations of the overlap smoothing (Section 4 operator, lambda|mu)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--no-overlap-smoothing", args->noSmoothing, "Do not smooth the overlap");
  cmd->add_flag("--no-overlap-reduction", args->noReduction, "Do not reduce the overlap");
  cmd->callback([args, &cli] {
    cli.setAction([args, &cli] {
      if (args->conf.empty() == args->scans.empty())
        throw InputError("merge: give either --conf FILE.conf or a list of scans, not both");
      const std::string mode = !args->poses.empty() ? args->poses
                               : args->conf.empty() ? "coarse"
                                                    : "refine";
      // Read the scans (nothing is written before registration succeeded).
      std::vector<RangeScan> scans;
      cli.timed("read", [&] {
        std::vector<pointcloud::ConfScan> entries;
        if (!args->conf.empty()) {
          requireInputFile(args->conf);
          entries = pointcloud::readConf(args->conf).scans;
        } else {
          for (const auto& s : args->scans) entries.push_back({s, Eigen::Matrix4d::Identity()});
        }
        registration::ScanNormalOptions normals;
        normals.threads = cli.threads;
        for (const auto& e : entries) {
          RangeScan scan;
          scan.file = e.file;
          scan.pose = e.pose;
          scan.cloud = cli.read(e.file).mesh.vertices;
          if (scan.cloud.empty()) throw InputError(e.file.string() + ": the scan has no points");
          if (!scan.cloud.hasNormals())
            scan.cloud.normals = registration::scanNormals(scan.cloud, {}, normals);
          scans.push_back(std::move(scan));
        }
      });

      registration::MultiviewOptions multiview;
      multiview.icp.method = args->icp == "generalized" ? registration::IcpMethod::Generalized
                                                        : registration::IcpMethod::PointToPlane;
      multiview.threads = cli.threads;
      multiview.progress = cli.progress();
      std::vector<pointcloud::PointCloud> clouds;
      std::vector<Eigen::Matrix4d> poses;
      for (const auto& s : scans) {
        clouds.push_back(s.cloud);
        poses.push_back(s.pose);
      }
      std::vector<double> rmse, fitness;
      std::optional<bool> converged;  // no registration ran with --poses given
      cli.timed("registration", [&] {
        if (mode == "coarse") {
          registration::CoarseOptions coarse;
          coarse.seed = cli.seed;
          coarse.threads = cli.threads;
          coarse.icp = multiview.icp;
          coarse.icp.threads = cli.threads;
          for (std::size_t i = 1; i < scans.size(); ++i) {
            const auto r = registration::alignCoarse(clouds[i], clouds[i - 1], coarse);
            if (!r.refined.converged)
              throw JobFailed("registration failed: " + scans[i].file.string() + " onto " +
                              scans[i - 1].file.string() + ": " + r.refined.reason);
            poses[i] = poses[i - 1] * r.refined.transform;
          }
        }
        if (mode == "given") {
          registration::scanFigures(clouds, poses, multiview.icp.finalDistance,
                                    multiview.figureSamples, cli.threads, rmse, fitness);
          return;
        }
        const auto result = registration::registerAllViews(clouds, poses, multiview);
        if (!result.converged)
          throw JobFailed("registration failed: " + scanName(scans, result.reason));
        converged = result.converged;
        poses = result.poses;
        rmse = result.rmse;
        fitness = result.fitness;
      });

      const Eigen::Matrix4d firstInverse = poses[0].inverse();
      for (std::size_t i = 0; i < scans.size(); ++i) scans[i].pose = poses[i];
      registration::MergeOptions merge;
      merge.smoothOverlap = !args->noSmoothing;
      merge.reduceOverlap = !args->noReduction;
      merge.reduction = args->reduction == "information"
                            ? registration::OverlapReduction::Information
                            : registration::OverlapReduction::Thinning;
      merge.smoothingIterations = args->smoothingIterations;
      merge.threads = cli.threads;
      merge.progress = cli.progress();
      registration::MergeResult merged = registration::mergeScans(scans, merge);
      cli.time("merge", merged.secondsMerge);
      if (merge.smoothOverlap) cli.time("overlap_smoothing", merged.secondsSmoothing);
      if (merge.reduceOverlap) cli.time("overlap_reduction", merged.secondsReduction);

      // The scan id of every point travels in the file as a scalar property.
      pointcloud::ScalarField ids{"scan_id", scans.size() <= 256 ? "uchar" : "int", {}};
      ids.values.assign(merged.cloud.scanIds.begin(), merged.cloud.scanIds.end());
      merged.cloud.scalars.push_back(std::move(ids));
      pointcloud::WriteOptions write;
      write.progress = cli.progress();
      for (std::size_t s = 0; s < merged.cloud.scanners.size(); ++s) {
        std::ostringstream line;
        line << std::setprecision(17) << "pointfan_scanner " << s << ' '
             << merged.cloud.scanners[s].x() << ' ' << merged.cloud.scanners[s].y() << ' '
             << merged.cloud.scanners[s].z();
        write.comments.push_back(line.str());
      }
      cli.declareOutput(args->out);
      if (!args->outConf.empty()) cli.declareOutput(args->outConf);
      cli.timed("write", [&] {
        pointcloud::writePly(args->out, merged.cloud, write);
        if (!args->outConf.empty()) {
          pointcloud::Conf out;
          for (const auto& s : scans) out.scans.push_back({s.file, firstInverse * s.pose});
          pointcloud::writeConf(args->outConf, out);
        }
      });

      nlohmann::json list = nlohmann::json::array();
      for (std::size_t i = 0; i < scans.size(); ++i) {
        nlohmann::json s;
        s["file"] = scans[i].file.string();
        s["points"] = scans[i].cloud.size();
        s["pose"] = poseJson(firstInverse * poses[i]);
        s["rmse"] = rmse[i];
        s["fitness"] = fitness[i];
        list.push_back(s);
      }
      cli.json["scans"] = list;
      cli.json["poses"] = mode;
      if (converged) cli.json["converged"] = *converged;
      cli.json["points_in"] = merged.pointsIn;
      cli.json["points_out"] = merged.pointsOut;
      cli.json["overlap_points"] = merged.overlapPoints;
      cli.json["spacing"] = merged.spacing;
      if (merge.reduceOverlap) cli.json["overlap_reduction"] = args->reduction;
      cli.json["overlap_spacing_before"] = merged.overlapSpacingBefore;
      cli.json["overlap_spacing_after"] = merged.overlapSpacingAfter;
      cli.json["single_scan_spacing"] = merged.singleScanSpacing;
      cli.json["overlap_points_after"] = merged.overlapPointsAfter;
      cli.json["overlap_single_scan_points"] = merged.singleScanPoints;
      cli.out() << "merged " << scans.size() << " scans (" << mode << " poses): " << merged.pointsIn
                << " points in, " << merged.overlapPoints << " in the overlap, " << merged.pointsOut
                << " out -> " << args->out << "\n";
      return kOk;
    });
  });
}

}  // namespace pf::cli
