// Registration benchmark (one run, same data, same pairs): merging the ten Stanford bunny
// scans (362,272 points) from poses perturbed by 5-10 degrees and 5-10 mm.
//   - ours: registerAllViews (pairwise point-to-plane ICP + pose graph), then mergeScans
//     (overlap smoothing and reduction), timed per step;
//   - pairwise ICP on the pairs our graph kept: ours vs PCL's IterativeClosestPointWithNormals
//     vs Open3D's point-to-plane RegistrationICP, with the same coarse-to-fine distances;
//   - Open3D's multiway registration (pairwise ICP + PoseGraph + GlobalOptimization);
//   - CloudCompare's ICP (command line) on the first pair.
// Errors are against bun.conf, relative to scan 0. Prints one JSON object on stdout, with the
// machine, the commit, every process's threads and each peer's stopping rule and iterations
// (bench/bench_report.h). Every time is the median of --repeat runs, ours and the peers'
// alternating: ours (registration + merge), Open3D's multiway, CloudCompare, again; then, pair
// after pair, ours, Open3D, PCL on the same pair, the whole sweep again.
// The two peers' ICPs stop by one rule, Open3D's (peers.h Schedule: fitness and inlier RMSE
// changed by less than 1e-6 between two iterations, or 30 iterations per stage).
// Usage (--help lists every option with its default):
//        registration_bench [DATA_DIR] [--repeat N] [--threads N] [--no-cloudcompare]
//                           [--no-pcl] [--ours-only]
//   ours:  [--fine-samples N] [--coarse-samples N] [--final-distance S] [--rounds N]
//          [--median-factor F] [--keep-boundary] [--stages N] [--min-fitness F] [--seed N]
//   peers: [--peer-voxel M | --peer-voxel-spacings S] [--peer-coarse V] [--peer-stages V,V,..]
//          [--multiway-tutorial] [--multiway-min-fitness F] [--multiway-our-pairs]
// (--no-pcl leaves PCL out of the pairwise comparison; --ours-only times our registration and
// merge alone.)

#include "bench/bench_cli.h"
#include "bench/bench_report.h"
#include "bench/registration/peers.h"
#include "registration/icp.h"
#include "registration/merge.h"
#include "registration/pose_graph.h"
#include "registration/range_scan.h"

#include <oneapi/tbb/global_control.h>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <regex>
#include <sstream>
#include <thread>

#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using namespace pf;
constexpr double kDeg = M_PI / 180.0;

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Errors {
  double rotationDeg = 0;
  double translationMm = 0;
};

Errors relError(const Eigen::Matrix4d& truth, const Eigen::Matrix4d& found) {
  const Eigen::Matrix4d d = truth.inverse() * found;
  return {registration::rotationAngle(d) / kDeg, registration::translationLength(d) * 1e3};
}

Errors worstPoseError(const std::vector<Eigen::Matrix4d>& truth,
                      const std::vector<Eigen::Matrix4d>& found) {
  Errors worst;
  for (std::size_t i = 1; i < truth.size(); ++i) {
    const Errors e = relError(truth[0].inverse() * truth[i], found[0].inverse() * found[i]);
    worst.rotationDeg = std::max(worst.rotationDeg, e.rotationDeg);
    worst.translationMm = std::max(worst.translationMm, e.translationMm);
  }
  return worst;
}

// Per scan, the displacement of its centroid (mm) between truth and found, relative to scan
// 0: unlike the translation of the scanner origin, free of the rotation error's lever arm.
std::vector<double> centroidErrors(const std::vector<Eigen::Matrix4d>& truth,
                                   const std::vector<Eigen::Matrix4d>& found,
                                   const std::vector<pointcloud::PointCloud>& clouds) {
  std::vector<double> out;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : clouds[i].positions) c += p;
    c /= double(clouds[i].size());
    const Eigen::Matrix4d a = truth[0].inverse() * truth[i];
    const Eigen::Matrix4d b = found[0].inverse() * found[i];
    out.push_back(((a.topLeftCorner<3, 3>() * c + a.topRightCorner<3, 1>()) -
                   (b.topLeftCorner<3, 3>() * c + b.topRightCorner<3, 1>()))
                      .norm() *
                  1e3);
  }
  return out;
}

nlohmann::json toJson(const Errors& e) {
  return {{"worst_rotation_deg", e.rotationDeg}, {"worst_translation_mm", e.translationMm}};
}

void writeXyzNormals(const fs::path& p, const bench::PeerCloud& c, const Eigen::Matrix4d& t) {
  std::ofstream out(p);
  out.precision(9);
  for (std::size_t i = 0; i < c.positions.size(); ++i) {
    const Eigen::Vector3d q = t.topLeftCorner<3, 3>() * c.positions[i] + t.topRightCorner<3, 1>();
    out << q.x() << ' ' << q.y() << ' ' << q.z() << '\n';
  }
}

// The 4x4 matrix CloudCompare logs after -ICP (it prints the final transformation).
bool parseCloudCompareMatrix(const std::string& log, Eigen::Matrix4d& m) {
  const std::regex number(R"([-+]?\d*\.?\d+(?:[eE][-+]?\d+)?)");
  const auto at = log.rfind("Final transformation");
  const std::string tail = at == std::string::npos ? log : log.substr(at);
  std::vector<double> v;
  for (auto it = std::sregex_iterator(tail.begin(), tail.end(), number);
       it != std::sregex_iterator(); ++it)
    v.push_back(std::stod(it->str()));
  if (v.size() < 16) return false;
  for (int k = 0; k < 16; ++k) m(k / 4, k % 4) = v[std::size_t(k)];
  return true;
}

// CloudCompare's ICP on the pair (s, t), as a separate process (reading and writing
// included): its wall time, exit code and, when it ran, its pose error.
nlohmann::json runCloudCompare(const std::vector<bench::PeerCloud>& peers,
                               const std::vector<Eigen::Matrix4d>& start,
                               const std::vector<Eigen::Matrix4d>& truth, int s, int t) {
  nlohmann::json report;
  const fs::path dir = fs::temp_directory_path() / ("pf_reg_bench_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  writeXyzNormals(dir / "source.xyz", peers[std::size_t(s)],
                  start[std::size_t(t)].inverse() * start[std::size_t(s)]);
  writeXyzNormals(dir / "target.xyz", peers[std::size_t(t)], Eigen::Matrix4d::Identity());
  const std::string command = "cd " + dir.string() +
                              " && QT_QPA_PLATFORM=offscreen CloudCompare -SILENT -AUTO_SAVE OFF "
                              "-O source.xyz -O target.xyz -ICP -MIN_ERROR_DIFF 1e-8 -ITER 100 "
                              "> cc.log 2>&1";
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = std::system(command.c_str());
  const double sec = seconds(t0);
  // Silent mode writes the matrix to source_REGISTRATION_MATRIX_<date>.txt, not to the log.
  fs::path matrixFile = dir / "cc.log";
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.path().filename().string().find("REGISTRATION_MATRIX") != std::string::npos)
      matrixFile = entry.path();
  std::ifstream log(matrixFile);
  const std::string text((std::istreambuf_iterator<char>(log)), {});
  Eigen::Matrix4d m;
  report["seconds"] = sec;
  report["exit_code"] = rc;
  report["settings"] = {{"command", "-ICP -MIN_ERROR_DIFF 1e-8 -ITER 100"}};
  if (rc == 0 && parseCloudCompareMatrix(text, m)) {
    const Eigen::Matrix4d init = start[std::size_t(t)].inverse() * start[std::size_t(s)];
    const Errors e = relError(truth[std::size_t(t)].inverse() * truth[std::size_t(s)], m * init);
    report["pair"] = {s, t};
    report["rotation_deg"] = e.rotationDeg;
    report["translation_mm"] = e.translationMm;
  }
  fs::remove_all(dir);
  return report;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path data = fs::path(PF_SHARED_DATA_DIR) / "stanford-bunny/data";
  bool cloudCompare = true, pcl = true, oursOnly = false;
  std::uint64_t seed = 2026;  // of the perturbation; 2026 = tests/registration/pose_graph_test
  registration::MultiviewOptions multiview;
  double peerVoxel = 0, peerVoxelSpacings = 2.0;  // the peers' voxel: model units, or spacings
  double peerCoarse = 0;           // the peers' first stage, voxels (0: the tutorial's 15)
  std::vector<double> peerStages;  // all the peers' stages, voxels (empty: the tutorial's)
  // Open3D's multiway as its tutorial does it treats scans in sequence as certain odometry
  // edges and keeps every pair: on the bunny (not a sequence) that ended 37 degrees off. Every
  // edge uncertain (its line process may prune it) and pairs below fitness 0.3 left out made
  // it work (0.30 degrees); that is the default, --multiway-tutorial the recipe as printed.
  bench::MultiwayOptions multiwayOptions{true, 0.3};
  bool multiwayAllPairs = true;  // Open3D's multiway on every pair (its tutorial), or on ours
  CLI::App app{
      "Registration benchmark: merging the ten Stanford bunny scans, ours against "
      "PCL's and Open3D's ICP, Open3D's multiway registration and CloudCompare's ICP; "
      "one JSON object on stdout"};
  std::string dataDir = data.string();
  app.add_option("DATA_DIR", dataDir, "Folder holding bun.conf and the scans")
      ->capture_default_str();
  app.add_flag("!--no-cloudcompare", cloudCompare, "Leave CloudCompare's ICP out");
  app.add_flag("!--no-pcl", pcl, "Leave PCL out of the pairwise comparison");
  app.add_flag("--ours-only", oursOnly, "Time our registration and merge alone");
  int repeat = 3;
  app.add_option("--repeat", repeat, "Runs of every timed step, ours and the peers' alternating")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  int threads = 0;
  app.add_option("--threads", threads,
                 "Threads of ours (TBB) and of Open3D (OpenMP); 0 = all cores. PCL's ICP has "
                 "one thread")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  const std::string oursGroup = "ours";
  app.add_option("--fine-samples", multiview.icp.fineSamples,
                 "ICP: source points of the last stage (0 = all)")
      ->capture_default_str()
      ->group(oursGroup);
  app.add_option("--coarse-samples", multiview.icp.coarseSamples,
                 "ICP: source points of the stages before the last (0 = all)")
      ->capture_default_str()
      ->group(oursGroup);
  app.add_option("--final-distance", multiview.icp.finalDistance,
                 "ICP: largest pair distance of the last stage, point spacings")
      ->capture_default_str()
      ->group(oursGroup);
  app.add_option("--rounds", multiview.rounds, "Rounds of pairwise ICP and pose graph")
      ->capture_default_str()
      ->group(oursGroup);
  app.add_option("--median-factor", multiview.icp.medianFactor,
                 "ICP: pairs farther than this times the median distance are rejected")
      ->capture_default_str()
      ->group(oursGroup);
  app.add_flag("!--keep-boundary", multiview.icp.rejectBoundary,
               "ICP: keep pairs that end on a scan's boundary")
      ->group(oursGroup);
  app.add_option("--stages", multiview.icp.stages, "ICP: coarse-to-fine stages")
      ->capture_default_str()
      ->group(oursGroup);
  app.add_option("--min-fitness", multiview.minFitness,
                 "Pose graph: pairs with a lower fitness are left out")
      ->capture_default_str()
      ->group(oursGroup);
  app.add_option("--seed", seed, "Seed of the pose perturbation")
      ->capture_default_str()
      ->group(oursGroup);
  const std::string peersGroup = "peers";
  app.add_option("--peer-voxel", peerVoxel,
                 "The peers' voxel, model units (0 = --peer-voxel-spacings)")
      ->capture_default_str()
      ->group(peersGroup);
  app.add_option("--peer-voxel-spacings", peerVoxelSpacings, "The peers' voxel, point spacings")
      ->capture_default_str()
      ->group(peersGroup);
  app.add_option("--peer-coarse", peerCoarse,
                 "The peers' first stage, voxels (0 = the Open3D tutorial's 15)")
      ->capture_default_str()
      ->group(peersGroup);
  app.add_option("--peer-stages", peerStages,
                 "All the peers' stages, voxels, comma-separated (default: the tutorial's)")
      ->delimiter(',')
      ->group(peersGroup);
  bool multiwayTutorial = false;
  app.add_flag("--multiway-tutorial", multiwayTutorial,
               "Open3D's multiway as its tutorial prints it (odometry edges certain, every pair)")
      ->group(peersGroup);
  double multiwayMinFitness = multiwayOptions.minFitness;
  auto* minFitness = app.add_option("--multiway-min-fitness", multiwayMinFitness,
                                    "Open3D's multiway: pairs with a lower fitness are left out")
                         ->capture_default_str()
                         ->group(peersGroup);
  app.add_flag("!--multiway-our-pairs", multiwayAllPairs,
               "Open3D's multiway on the pairs our graph kept, not on every pair")
      ->group(peersGroup);
  if (const int code = pf::bench::parseCommandLine(app, argc, argv); code >= 0) return code;
  data = dataDir;
  const int cores = int(std::thread::hardware_concurrency());
  const int ourThreads = threads > 0 ? threads : cores;
  tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism,
                                  std::size_t(ourThreads));
  multiview.threads = ourThreads;
  const int open3dThreads = bench::setOpen3dThreads(ourThreads);
  bench::sendOpen3dLogToStderr();
  // --multiway-tutorial resets both multiway options; --multiway-min-fitness, when given, then
  // sets the fitness threshold.
  if (multiwayTutorial) multiwayOptions = {};
  if (minFitness->count() > 0) multiwayOptions.minFitness = multiwayMinFitness;
  const auto scans = registration::loadConfScans(data / "bun.conf");
  std::vector<pointcloud::PointCloud> clouds;
  std::vector<Eigen::Matrix4d> truth, start;
  std::size_t points = 0;
  // The perturbation of tests/registration/pose_graph_test.cpp (same seed, same draws).
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), mag(5.0, 10.0);
  auto unit = [&] {
    Eigen::Vector3d v;
    do v = Eigen::Vector3d(u(rng), u(rng), u(rng));
    while (v.norm() < 0.1 || v.norm() > 1.0);
    return v.normalized();
  };
  for (std::size_t i = 0; i < scans.size(); ++i) {
    clouds.push_back(scans[i].cloud);
    points += scans[i].cloud.size();
    truth.push_back(scans[i].pose);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : scans[i].cloud.positions) c += p;
    c = scans[i].pose.topLeftCorner<3, 3>() * (c / double(scans[i].cloud.size())) +
        scans[i].pose.topRightCorner<3, 1>();
    Eigen::Matrix4d perturb = Eigen::Matrix4d::Identity();
    if (i > 0) {
      const Eigen::Matrix3d r = Eigen::AngleAxisd(mag(rng) * kDeg, unit()).toRotationMatrix();
      perturb.topLeftCorner<3, 3>() = r;
      perturb.topRightCorner<3, 1>() = c - r * c + unit() * mag(rng) * 1e-3;
    }
    start.push_back(perturb * scans[i].pose);
  }
  nlohmann::json report = bench::reportHeader(repeat);
  report["threads"] = {
      {"ours", tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)},
      {"open3d", open3dThreads},
      {"pcl", 1},
      {"cloudcompare", cores}};
  report["threads_note"] =
      "ours: TBB global_control; open3d: omp_set_num_threads; pcl: its ICP is single-threaded "
      "(no parallel correspondence search); cloudcompare: a separate process on its default "
      "(QThread::idealThreadCount, the cores), which its command line does not set";
  // Ours, PCL and Open3D run in this process (one operator new: `allocator`); CloudCompare is
  // a program of its own, on glibc malloc.
  report["allocators"] = {{"ours", report["allocator"]},
                          {"open3d", report["allocator"]},
                          {"pcl", report["allocator"]},
                          {"cloudcompare", "system"}};
  report["scans"] = scans.size();
  report["seed"] = seed;
  report["points"] = points;
  report["start"] = toJson(worstPoseError(truth, start));

  // The peers' clouds and schedule (not timed).
  std::vector<bench::PeerCloud> peers;
  for (const auto& c : clouds) {
    bench::PeerCloud p;
    p.positions = c.positions;
    for (const auto& n : c.normals) p.normals.push_back(n.cast<double>());
    peers.push_back(std::move(p));
  }
  std::vector<double> spacing;
  for (const auto& c : clouds) spacing.push_back(registration::IcpTarget(c).spacing());
  double meanSpacing = 0;
  for (double sp : spacing) meanSpacing += sp / double(spacing.size());
  // The peers run their own recipe (Open3D's multiway tutorial): both clouds downsampled to a
  // voxel, two stages at 15 and 1.5 voxels. Driven with our schedule instead (first reach 40
  // spacings, full clouds, no rejection) they diverged on most pairs (~110 degrees off).
  const double voxel = peerVoxel > 0 ? peerVoxel : peerVoxelSpacings * meanSpacing;
  bench::Schedule schedule = bench::tutorialSchedule(voxel);
  if (peerCoarse > 0) schedule.distances.front() = peerCoarse * voxel;
  if (!peerStages.empty()) {
    schedule.distances.clear();
    for (double v : peerStages) schedule.distances.push_back(v * voxel);
  }

  // Whole registrations, alternating: ours (registration, then the merge), Open3D's multiway
  // registration (as its tutorial does it: every pair of scans, the tutorial schedule, a pose
  // graph pruned and optimised at the fine distance), CloudCompare's ICP on the first pair (a
  // separate process, reading and writing included); --repeat times. The results of the
  // first run are reported (all are deterministic but CloudCompare's, whose result is kept
  // from its first run too).
  registration::MultiviewResult ours;
  registration::MergeResult merged;
  std::vector<double> registrationRuns, mergeRuns, multiwayRuns, cloudCompareRuns;
  std::vector<Eigen::Matrix4d> multiwayPoses;
  std::size_t multiwayPairs = 0;
  nlohmann::json cloudCompareReport;
  std::chrono::steady_clock::time_point t0;
  for (int run = 0; run < repeat; ++run) {
    t0 = std::chrono::steady_clock::now();
    registration::MultiviewResult r = registration::registerAllViews(clouds, start, multiview);
    registrationRuns.push_back(seconds(t0));
    std::vector<registration::RangeScan> placed = scans;
    for (std::size_t i = 0; i < placed.size(); ++i) placed[i].pose = r.poses[i];
    t0 = std::chrono::steady_clock::now();
    registration::MergeResult m = registration::mergeScans(placed);
    mergeRuns.push_back(seconds(t0));
    if (run == 0) {
      ours = std::move(r);
      merged = std::move(m);
    }
    if (oursOnly) continue;
    std::vector<std::pair<int, int>> all;
    for (int i = 0; i < int(clouds.size()); ++i)
      for (int j = i + 1; j < int(clouds.size()); ++j) all.emplace_back(i, j);
    if (!multiwayAllPairs) {
      all.clear();
      for (const auto& e : ours.edges) all.emplace_back(int(e.source), int(e.target));
    }
    t0 = std::chrono::steady_clock::now();
    auto poses = bench::open3dMultiway(peers, start, all, schedule, schedule.distances.back(),
                                       multiwayOptions);
    multiwayRuns.push_back(seconds(t0));
    if (run == 0) {
      multiwayPoses = std::move(poses);
      multiwayPairs = all.size();
    }
    if (cloudCompare && !ours.edges.empty()) {
      const nlohmann::json cc = runCloudCompare(peers, start, truth, int(ours.edges.front().source),
                                                int(ours.edges.front().target));
      cloudCompareRuns.push_back(cc["seconds"].get<double>());
      if (run == 0) cloudCompareReport = cc;
    }
  }
  const double oursRegistration = bench::median(registrationRuns);
  const double oursMerge = bench::median(mergeRuns);
  report["ours"] = toJson(worstPoseError(truth, ours.poses));
  for (std::size_t i = 1; i < truth.size(); ++i) {
    const Errors e =
        relError(truth[0].inverse() * truth[i], ours.poses[0].inverse() * ours.poses[i]);
    report["ours"]["per_scan"].push_back({e.rotationDeg, e.translationMm});
  }
  // The overlaps' residuals at bun.conf and at our poses (same measure, every point): which
  // of the two lies lower tells whether a pose error is ours or bun.conf's. And each scan's
  // error as the displacement of its centroid, which, unlike the translation of the scanner
  // origin above, has no lever arm from the rotation error (the scans lie ~0.1 m from it).
  {
    std::vector<double> rmseTruth, fitTruth, rmseOurs, fitOurs;
    registration::scanFigures(clouds, truth, multiview.icp.finalDistance, 0, 0, rmseTruth,
                              fitTruth);
    registration::scanFigures(clouds, ours.poses, multiview.icp.finalDistance, 0, 0, rmseOurs,
                              fitOurs);
    const std::vector<double> centroid = centroidErrors(truth, ours.poses, clouds);
    for (std::size_t i = 0; i < truth.size(); ++i) {
      report["ours"]["centroid_mm"].push_back(centroid[i]);
      report["ours"]["rmse_mm"].push_back(rmseOurs[i] * 1e3);
      report["truth_rmse_mm"].push_back(rmseTruth[i] * 1e3);
    }
    report["ours"]["worst_centroid_mm"] = *std::max_element(centroid.begin(), centroid.end());
  }
  report["ours"]["converged"] = ours.converged;
  report["ours"]["pairs_tried"] = ours.pairsTried;
  report["ours"]["edges"] = ours.edges.size();
  report["ours"]["seconds"] = {{"registration", oursRegistration},
                               {"registration_runs", registrationRuns},
                               {"merge_total", oursMerge},
                               {"merge_total_runs", mergeRuns},
                               {"merge_overlap", merged.secondsMerge},
                               {"overlap_smoothing", merged.secondsSmoothing},
                               {"overlap_reduction", merged.secondsReduction},
                               {"total", oursRegistration + oursMerge}};
  report["ours"]["points_out"] = merged.pointsOut;
  report["ours"]["overlap_points"] = merged.overlapPoints;

  // Pairwise ICP on the pairs our graph kept, from the perturbed relative poses.
  if (oursOnly) {
    std::cout << report.dump(2) << "\n";
    return 0;
  }
  std::vector<std::pair<int, int>> pairs;
  for (const auto& e : ours.edges) pairs.emplace_back(int(e.source), int(e.target));
  report["peer_voxel"] = voxel;
  struct Method {
    explicit Method(std::string n) : name(std::move(n)) {}
    std::string name;
    std::vector<double> seconds;  // per run, over all pairs
    Errors worst;
    std::vector<double> rotations, translations;
    nlohmann::json iterations = nlohmann::json::array();  // per pair (first run)
    nlohmann::json stopped = nlohmann::json::array();
  };
  std::vector<Method> methods = {Method("ours"), Method("open3d")};
  if (pcl) methods.emplace_back("pcl");
  registration::IcpOptions pairOptions;  // registerIcp's defaults
  pairOptions.threads = ourThreads;
  // Pair after pair, ours and each peer on the same pair; the whole sweep --repeat times.
  for (int run = 0; run < repeat; ++run) {
    for (auto& m : methods) m.seconds.push_back(0.0);
    for (const auto& [s, t] : pairs) {
      const Eigen::Matrix4d init = start[t].inverse() * start[s];
      const Eigen::Matrix4d rel = truth[t].inverse() * truth[s];
      for (auto& m : methods) {
        t0 = std::chrono::steady_clock::now();
        Eigen::Matrix4d found;
        nlohmann::json iterations, stopped;
        if (m.name == "ours") {
          const auto r = registration::registerIcp(clouds[s], clouds[t], init, pairOptions);
          found = r.transform;
          iterations = r.iterations;
          stopped = r.converged ? "converged" : r.reason;
        } else {
          const bench::PeerIcpResult r =
              m.name == "pcl" ? bench::pclPointToPlane(peers[s], peers[t], init, schedule)
                              : bench::open3dPointToPlane(peers[s], peers[t], init, schedule);
          found = r.transform;
          iterations = r.iterations;
          stopped = r.stopped;
        }
        m.seconds.back() += seconds(t0);
        if (run > 0) continue;
        m.iterations.push_back(iterations);
        m.stopped.push_back(stopped);
        const Errors e = relError(rel, found);
        m.worst.rotationDeg = std::max(m.worst.rotationDeg, e.rotationDeg);
        m.worst.translationMm = std::max(m.worst.translationMm, e.translationMm);
        m.rotations.push_back(e.rotationDeg);
        m.translations.push_back(e.translationMm);
      }
    }
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  for (const auto& m : methods) {
    report["pairwise"][m.name] = toJson(m.worst);
    report["pairwise"][m.name]["median_rotation_deg"] = median(m.rotations);
    report["pairwise"][m.name]["median_translation_mm"] = median(m.translations);
    bench::putTime(report["pairwise"][m.name], "seconds", m.seconds);
    report["pairwise"][m.name]["iterations"] = m.iterations;
    report["pairwise"][m.name]["stopped"] = m.stopped;
  }
  report["pairwise"]["pairs"] = pairs.size();
  report["pairwise"]["pair_list"] = pairs;
  // Each ICP's settings, as it was called.
  {
    const auto& o = pairOptions;
    report["pairwise"]["ours"]["settings"] = {
        {"stopping_rule",
         "a stage stops when one iteration turns the source by less than the rotation epsilon "
         "and moves it by less than the translation epsilon (stages before the last: the stage "
         "epsilons), or after max_iterations"},
        {"max_iterations", o.maxIterations},
        {"stages", o.stages},
        {"rotation_epsilon_rad", o.rotationEpsilon},
        {"translation_epsilon_spacings", o.translationEpsilon},
        {"stage_rotation_epsilon_rad", o.stageRotationEpsilon},
        {"stage_translation_epsilon_spacings", o.stageTranslationEpsilon},
        {"initial_distance_spacings", o.initialDistance},
        {"final_distance_spacings", o.finalDistance}};
    const nlohmann::json peerRule = {
        {"stopping_rule",
         "a stage stops when, between two consecutive correspondence sets, the fitness changed "
         "by less than fitness_change and the inlier RMSE by less than rmse_change (model "
         "units), or after max_iterations (Open3D's ICPConvergenceCriteria as RegistrationICP "
         "applies it)"},
        {"fitness_change", schedule.fitnessChange},
        {"rmse_change", schedule.rmseChange},
        {"max_iterations", schedule.iterations},
        {"distances", schedule.distances},
        {"voxel", schedule.voxel}};
    report["pairwise"]["open3d"]["settings"] = peerRule;
    report["pairwise"]["open3d"]["settings"]["api"] =
        "ICPConvergenceCriteria(relative_fitness = fitness_change, relative_rmse = rmse_change, "
        "max_iteration = max_iterations) (its defaults: 1e-6, 1e-6, 30)";
    if (pcl) {
      report["pairwise"]["pcl"]["settings"] = peerRule;
      report["pairwise"]["pcl"]["settings"]["api"] =
          "setMaximumIterations(max_iterations); DefaultConvergenceCriteria replaced by the same "
          "rule (bench/registration/pcl_peer.cpp Open3dRule): PCL's transformation epsilon, "
          "relative and absolute MSE criteria are not used. It tests the correspondences an "
          "update was estimated from, so it may compute one update more than Open3D";
    }
  }

  // Open3D's multiway registration (timed above, alternating with ours).
  {
    report["open3d_multiway"] = toJson(worstPoseError(truth, multiwayPoses));
    bench::putTime(report["open3d_multiway"], "seconds", multiwayRuns);
    const std::vector<double> centroid = centroidErrors(truth, multiwayPoses, clouds);
    report["open3d_multiway"]["worst_centroid_mm"] =
        *std::max_element(centroid.begin(), centroid.end());
    report["open3d_multiway"]["pairs"] = multiwayPairs;
    report["open3d_multiway"]["all_uncertain"] = multiwayOptions.allUncertain;
    report["open3d_multiway"]["min_fitness"] = multiwayOptions.minFitness;
  }
  if (!cloudCompareReport.is_null()) {
    report["cloudcompare"] = cloudCompareReport;
    bench::putTime(report["cloudcompare"], "seconds", cloudCompareRuns);
  }

  std::cout << report.dump(2) << "\n";
  return 0;
}
