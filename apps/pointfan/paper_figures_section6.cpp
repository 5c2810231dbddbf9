// Figures 12, 13, 14 and 15 of Linsen (2001), regenerated: Section 6 (multiresolution editing,
// the detail spectrum, CSG) and Section 7's merge of two scans. See apps/pointfan/paper_figures.h.

#include "apps/pointfan/paper_figures.h"

#include "eval/range_scanner.h"
#include "eval/renderer.h"
#include "pointcloud/conf.h"
#include "pointcloud/csg.h"
#include "pointcloud/editing.h"
#include "pointcloud/knn.h"
#include "pointcloud/reduction.h"
#include "pointcloud/sampling.h"
#include "pointcloud/spectrum.h"
#include "registration/merge.h"
#include "registration/range_scan.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace pf::cli::figures {

namespace {

using pointcloud::PointCloud;
using Clock = std::chrono::steady_clock;

// The point of `cloud` with the largest `score`.
template <typename F>
Eigen::Vector3d extreme(const PointCloud& cloud, F score) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < cloud.size(); ++i)
    if (score(cloud.positions[i]) > score(cloud.positions[best])) best = i;
  return cloud.positions[best];
}

// The kangaroo edit of Figure 12 on a bunny with +y up and its snout towards -x (CGAL's
// bunny00.off): snout and tail stretched, the ears shortened (handles at their tips), then the
// head turned by pi/4 about the sideways axis (z) so that it looks up. Landmarks are found on the
// cloud: snout = least x, tail = largest x, ears = the highest point and the highest one on the
// other side (in z) of the head.
std::vector<pointcloud::Edit> kangarooEdits(const PointCloud& cloud, double size) {
  const Eigen::Vector3d snout = extreme(cloud, [](const Eigen::Vector3d& p) { return -p.x(); });
  const Eigen::Vector3d tail = extreme(cloud, [](const Eigen::Vector3d& p) { return p.x(); });
  const Eigen::Vector3d ear1 = extreme(cloud, [](const Eigen::Vector3d& p) { return p.y(); });
  const Eigen::Vector3d ear2 = extreme(cloud, [&](const Eigen::Vector3d& p) {
    return std::abs(p.z() - ear1.z()) > 0.12 * size ? p.y() : -1e300;
  });
  pointcloud::Edit stretch;
  stretch.kind = pointcloud::EditKind::Handles;
  stretch.handles = {{snout, {-0.1 * size, 0.0, 0.0}, 0.15 * size},
                     {tail, {0.12 * size, 0.0, 0.0}, 0.15 * size},
                     {ear1, {0.0, -0.08 * size, 0.0}, 0.2 * size},
                     {ear2, {0.0, -0.08 * size, 0.0}, 0.2 * size}};
  // The head: a ball from the snout to the ears (whole within it, so that it turns rigidly;
  // the falloff bends the neck), turned about a point behind and below its centre.
  const Eigen::Vector3d ears = 0.5 * (ear1 + ear2);
  const Eigen::Vector3d head = 0.5 * (snout + ears);
  pointcloud::Edit turn;
  turn.kind = pointcloud::EditKind::Rotation;
  turn.axis = Eigen::Vector3d::UnitZ();
  turn.origin = head + Eigen::Vector3d(0.15 * size, -0.15 * size, 0.0);
  turn.angle = -M_PI / 4.0;  // clockwise seen from +z: the snout (at -x) goes up
  turn.region.shape = pointcloud::RegionShape::Sphere;
  turn.region.center = head;
  turn.region.radius = 0.5 * (snout - ears).norm() + 0.05 * size;
  turn.region.falloff = 0.15 * size;
  return {stretch, turn};
}

// The terrain of Figure 13: an n x n grid over the unit square, jittered by up to 0.3 of its
// spacing, with ridged fractal heights (sums of 1 - |sin| over octaves: sharp ridges and peaks
// on broad hills).
PointCloud terrain(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3), angle(0.0, 2 * M_PI);
  struct Octave {
    double frequency, amplitude, cx, cy, phase;
  };
  std::vector<Octave> octaves;
  for (int o = 0; o < 6; ++o) {
    const double a = angle(rng);
    octaves.push_back(
        {3.0 * std::pow(2.0, o), 0.12 * std::pow(0.5, o), std::cos(a), std::sin(a), angle(rng)});
  }
  PointCloud cloud;
  const double h = 1.0 / (n - 1);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = (i + jitter(rng)) * h, y = (j + jitter(rng)) * h;
      double z = 0;
      for (const auto& o : octaves)
        z +=
            o.amplitude * (1.0 - std::abs(std::sin(o.frequency * (o.cx * x + o.cy * y) + o.phase)));
      cloud.positions.push_back({x, y, z});
    }
  return cloud;
}

// What a height field's filters change: its height range, the standard deviation of its
// heights (a flatter landscape has less), and its roughness: the RMS of each height minus the
// mean height of its 8 nearest points (in 3D).
struct HeightFigures {
  double range = 0, deviation = 0, roughness = 0;
};

HeightFigures heightFigures(const PointCloud& cloud, int threads) {
  const pointcloud::KnnIndex index(cloud.positions, threads);
  const auto knn = index.allNearest(8, {threads, {}});
  double lo = 1e300, hi = -1e300, sum = 0, mean = 0, square = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double z = cloud.positions[i].z();
    lo = std::min(lo, z);
    hi = std::max(hi, z);
    mean += z;
    square += z * z;
    double around = 0;
    for (int j = 0; j < knn.k; ++j) around += cloud.positions[knn.indices[i * knn.k + j]].z();
    const double r = z - around / knn.k;
    sum += r * r;
  }
  const double n = double(cloud.size());
  mean /= n;
  return {hi - lo, std::sqrt(std::max(0.0, square / n - mean * mean)), std::sqrt(sum / n)};
}

// n points on a Fibonacci spiral over the sphere (near-uniform spacing), outward normals.
PointCloud spiralSphere(const Eigen::Vector3d& centre, double radius, std::size_t n) {
  PointCloud s;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double y = 1.0 - 2.0 * (double(i) + 0.5) / double(n), r = std::sqrt(1.0 - y * y);
    const Eigen::Vector3d d(r * std::cos(golden * double(i)), y, r * std::sin(golden * double(i)));
    s.positions.push_back(centre + radius * d);
    s.normals.push_back(d.cast<float>());
  }
  return s;
}

double meshArea(const pointcloud::TriangleMesh& mesh) {
  double area = 0;
  const auto& p = mesh.vertices.positions;
  for (const auto& t : mesh.faces)
    area += 0.5 * (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]).norm();
  return area;
}

// The points of `cloud` in the slab |z - z0| < half, coloured by `colour(i)`, for a section.
std::pair<std::vector<Eigen::Vector3d>, std::vector<Eigen::Vector3f>> slab(
    const PointCloud& cloud, double z0, double half,
    const std::function<Eigen::Vector3f(std::size_t)>& colour) {
  std::pair<std::vector<Eigen::Vector3d>, std::vector<Eigen::Vector3f>> s;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (std::abs(cloud.positions[i].z() - z0) < half) {
      s.first.push_back(cloud.positions[i]);
      s.second.push_back(colour(i));
    }
  return s;
}

const Eigen::Vector3f kGrey(0.35f, 0.35f, 0.35f), kRed(0.85f, 0.15f, 0.1f),
    kBlue(0.1f, 0.3f, 0.85f);

}  // namespace

Figure figure12(const FigureInputs& in) {
  Figure f;
  f.id = "12";
  f.caption = "Multiresolution editing.";
  const auto mesh = demoMesh(in, "bunny00.off");
  PointCloud cloud = pointcloud::sampleSurface(mesh, in.points(40000), in.seed);
  cloud.normals.clear();
  const double size = pointcloud::boundingBox(cloud.positions).diagonal().maxCoeff();
  pointcloud::ReductionOptions ro;
  ro.keepFraction = 0.03;  // the paper's 3 %
  ro.threads = in.threads;
  auto start = Clock::now();
  const auto reduction = pointcloud::reducePointCloud(cloud, ro);
  const double secondsReduction = secondsSince(start);
  const auto edits = kangarooEdits(cloud, size);
  std::vector<Eigen::Vector3d> coarse = reduction.hierarchy.coarse.positions;
  pointcloud::applyEdits(edits, coarse, in.threads);
  PointCloud edited = reduction.hierarchy.coarse;
  edited.positions = coarse;
  start = Clock::now();
  const auto result = pointcloud::editHierarchy(reduction.hierarchy, 0.03, edits, in.threads);
  const double secondsEdit = secondsSince(start);
  // Points the edits leave alone, and how far the reinsertion moved them.
  std::vector<Eigen::Vector3d> moved = cloud.positions;
  pointcloud::applyEdits(edits, moved, in.threads);
  std::size_t untouched = 0, still = 0;
  double drift = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (moved[i] != cloud.positions[i]) continue;
    ++untouched;
    const double d = (result.cloud.positions[i] - cloud.positions[i]).norm();
    drift = std::max(drift, d);
    constexpr double kStill = 1e-9;  // relative to the object's size: rounding only
    still += d <= kStill * size ? 1 : 0;
  }
  pointcloud::BoundingBox box = pointcloud::boundingBox(cloud.positions);
  const auto after = pointcloud::boundingBox(result.cloud.positions);
  box.min = box.min.cwiseMin(after.min);
  box.max = box.max.cwiseMax(after.max);
  const auto camera = figureCamera(box, in.imageSize(), 0, 10);
  f.panels.push_back(
      {"12a",
       writeImage(in, "figure12a.png", meshImage(fansOf(cloud, in.threads), camera, in.threads)),
       "(a) the original cloud as fans"});
  f.panels.push_back(
      {"12b",
       writeImage(in, "figure12b.png",
                  meshImage(fansOf(reduction.hierarchy.coarse, in.threads), camera, in.threads)),
       "(b) reduced to 3 %"});
  f.panels.push_back(
      {"12c",
       writeImage(in, "figure12c.png", meshImage(fansOf(edited, in.threads), camera, in.threads)),
       "(c) the 3 % level edited: head turned by pi/4, snout and tail "
       "stretched, ears shortened"});
  f.panels.push_back({"12d",
                      writeImage(in, "figure12d.png",
                                 meshImage(fansOf(result.cloud, in.threads), camera, in.threads)),
                      "(d) the details reinserted up to the original level"});
  f.shows =
      "Random points on CGAL's bunny00.off; the edits are found on the cloud (snout = "
      "least x, tail = largest x, ear tips = the highest points) and applied to the coarse "
      "level only; the other 97 % come back with their local-frame detail vectors.";
  f.number("points", "points", double(cloud.size()), "points");
  f.number("level_points", "points of the edited level (3 %)", double(result.levelPoints),
           "points");
  f.number("moved_level_points", "of these, moved by the edits", double(result.movedPoints),
           "points");
  f.number("points_out", "points after reinsertion", double(result.cloud.size()), "points");
  f.number("untouched_points", "points the edits would not move themselves", double(untouched),
           "points");
  f.number("untouched_still", "of these, back exactly where they were (within 1e-9 of the size)",
           double(still), "points");
  f.number("untouched_max_drift",
           "their largest displacement after reinsertion (near the edits, through the rings)",
           drift, "model units");
  f.number("seconds_reduction", "reduction with detail vectors", secondsReduction, "s");
  f.number("seconds_edit", "edit and reinsertion", secondsEdit, "s");
  return f;
}

Figure figure13(const FigureInputs& in) {
  Figure f;
  f.id = "13";
  f.caption =
      "Modelling a point cloud (a) by using a low pass filter (b), a stopband filter (c), "
      "and enhancement (d).";
  const int n = in.quick ? 70 : 160;
  const PointCloud cloud = terrain(n, in.seed);
  pointcloud::ReductionOptions ro;
  ro.keepFraction = 0.01;
  ro.threads = in.threads;
  const auto start = Clock::now();
  const auto reduction = pointcloud::reducePointCloud(cloud, ro);
  const double secondsReduction = secondsSince(start);
  struct Filtered {
    const char* key;
    const char* label;
    pointcloud::SpectrumFilter filter;
  };
  const Filtered filters[] = {
      {"low_pass", "(b) low pass at 3 %: the details of the finer levels zeroed",
       pointcloud::lowPassFilter(0.03)},
      {"stop_band", "(c) stop band (1 %, 5 %]: the details of those levels zeroed",
       pointcloud::stopBandFilter(0.01, 0.05)},
      {"enhance", "(d) enhancement: every detail doubled", pointcloud::enhanceFilter(2.0)},
  };
  const auto camera = figureCamera(pointcloud::boundingBox(cloud.positions), in.imageSize(), 25, 35,
                                   Eigen::Vector3d::UnitZ());
  const HeightFigures input = heightFigures(cloud, in.threads);
  f.number("points", "points", double(cloud.size()), "points");
  f.number("coarse_points", "points of the coarsest level (1 %)",
           double(reduction.hierarchy.coarse.size()), "points");
  f.number("seconds_reduction", "reduction with detail vectors", secondsReduction, "s");
  f.number("input_height_range", "(a) height range", input.range, "model units");
  f.number("input_height_sd", "(a) standard deviation of the heights", input.deviation,
           "model units");
  f.number("input_roughness", "(a) roughness: RMS height minus the mean of the 8 nearest",
           input.roughness, "model units");
  f.panels.push_back(
      {"13a",
       writeImage(in, "figure13a.png", meshImage(fansOf(cloud, in.threads), camera, in.threads)),
       "(a) the terrain as fans"});
  const char* ids[] = {"13b", "13c", "13d"};
  for (std::size_t i = 0; i < 3; ++i) {
    const auto t = Clock::now();
    const auto out = pointcloud::filteredCloud(reduction.hierarchy, filters[i].filter);
    const double seconds = secondsSince(t);
    const HeightFigures h = heightFigures(out.cloud, in.threads);
    double moved = 0;  // issue 20's stability: how far a filtered point lands from its original
    for (std::size_t p = 0; p < out.cloud.size(); ++p)
      moved = std::max(moved, (out.cloud.positions[p] - cloud.positions[out.ids[p]]).norm());
    const std::string key = filters[i].key;
    const std::string label(filters[i].label, 3);
    f.number(key + "_height_range", label + " height range", h.range, "model units");
    f.number(key + "_height_sd", label + " standard deviation of the heights", h.deviation,
             "model units");
    f.number(key + "_roughness", label + " roughness", h.roughness, "model units");
    f.number(key + "_largest_move", label + " largest distance of a point from its original", moved,
             "model units");
    f.number(key + "_seconds", label + " filter and reinsertion", seconds, "s");
    f.panels.push_back({ids[i],
                        writeImage(in, std::string("figure") + ids[i] + ".png",
                                   meshImage(fansOf(out.cloud, in.threads), camera, in.threads)),
                        filters[i].label});
  }
  f.shows =
      "A terrain made here: a jittered grid with ridged fractal heights (six octaves of "
      "1 - |sin|), reduced to 1 % with detail vectors; levels are fractions of the points "
      "(coarse = small), as `pointfan filter` takes them.";
  return f;
}

Figure figure14(const FigureInputs& in) {
  Figure f;
  f.id = "14";
  f.caption = "Union of two solids in point cloud representation.";
  const auto mesh = demoMesh(in, "bunny00.off");
  const PointCloud bunny = pointcloud::sampleSurface(mesh, in.points(30000), in.seed);
  // A ball over the bunny's back, sampled as densely as the bunny.
  const auto box = pointcloud::boundingBox(bunny.positions);
  const double size = box.diagonal().maxCoeff();
  const Eigen::Vector3d centre =
      0.5 * (box.min + box.max) + Eigen::Vector3d(0.25 * size, 0.15 * size, 0.0);
  const double radius = 0.25 * size;
  const double area = 4 * M_PI * radius * radius;
  const PointCloud ball =
      spiralSphere(centre, radius, std::size_t(double(bunny.size()) * area / meshArea(mesh)));
  pointcloud::CsgOptions co;
  co.threads = in.threads;
  co.seed = in.seed;
  co.nameA = "bunny";
  co.nameB = "ball";
  const auto start = Clock::now();
  const auto result = pointcloud::csg(bunny, ball, pointcloud::CsgOperation::Union, co);
  const double seconds = secondsSince(start);
  // The analytic answer for the bunny's points: inside the ball when nearer its centre than the
  // radius; compared beyond two sample spacings from the sphere, where the classification must
  // be right.
  const double spacing = std::sqrt(meshArea(mesh) / double(bunny.size()));
  std::size_t checked = 0, agree = 0;
  for (std::size_t i = 0; i < bunny.size(); ++i) {
    const double d = (bunny.positions[i] - centre).norm() - radius;
    if (std::abs(d) < 2 * spacing) continue;
    ++checked;
    agree += (result.aInsideB[i] != 0) == (d < 0) ? 1 : 0;
  }
  const auto camera = figureCamera(
      result.cloud.positions.empty() ? box : pointcloud::boundingBox(result.cloud.positions),
      in.imageSize(), -30, 20);
  f.panels.push_back({"14a",
                      writeImage(in, "figure14a.png",
                                 shadedImage(
                                     [&](eval::Renderer& r) {
                                       eval::addForEvaluation(r, fansOf(bunny, in.threads));
                                       eval::addForEvaluation(r, fansOf(ball, in.threads));
                                     },
                                     camera, in.threads)),
                      "(a) the two clouds, the bunny and a ball, as fans"});
  f.panels.push_back({"14b",
                      writeImage(in, "figure14b.png",
                                 meshImage(fansOf(result.cloud, in.threads), camera, in.threads)),
                      "(b) their union as fans"});
  // Sections through the ball's centre, seen along z: before, both clouds fill each other's
  // inside; after, no point is left inside the solid.
  const auto sectionCamera = figureCamera(box, in.imageSize(), 0, 0);
  const double half = 1.5 * spacing;
  PointCloud both = bunny;
  both.positions.insert(both.positions.end(), ball.positions.begin(), ball.positions.end());
  const auto before =
      slab(both, centre.z(), half, [&](std::size_t i) { return i < bunny.size() ? kGrey : kRed; });
  const auto afterSlab = slab(result.cloud, centre.z(), half,
                              [&](std::size_t i) { return i < result.keptA ? kGrey : kRed; });
  const int dot = in.quick ? 1 : 2;
  f.panels.push_back(
      {"14c",
       writeImage(in, "figure14c.png",
                  colourPointsImage(before.first, before.second, sectionCamera, dot)),
       "(c) a slab of 3 spacings through the ball's centre, before: bunny grey, "
       "ball red"});
  f.panels.push_back(
      {"14d",
       writeImage(in, "figure14d.png",
                  colourPointsImage(afterSlab.first, afterSlab.second, sectionCamera, dot)),
       "(d) the same slab of the union: no points inside"});
  f.shows =
      "Random points on CGAL's bunny00.off and a Fibonacci sphere of the same density; "
      "Section 6.3 CSG (`pointfan csg --op union`) at its defaults.";
  f.number("points_a", "bunny points", double(bunny.size()), "points");
  f.number("points_b", "ball points", double(ball.size()), "points");
  f.number("kept_a", "bunny points kept (outside the ball)", double(result.keptA), "points");
  f.number("kept_b", "ball points kept (outside the bunny)", double(result.keptB), "points");
  f.number("points_out", "points of the union", double(result.cloud.size()), "points");
  f.number("checked_a", "bunny points beyond 2 spacings from the sphere", double(checked),
           "points");
  f.number("agree_a", "of these, classified as the analytic answer says", double(agree), "points");
  f.number("seconds_csg", "CSG", seconds, "s");
  return f;
}

Figure figure15(const FigureInputs& in) {
  Figure f;
  f.id = "15";
  f.caption = "Merging two partly overlapping samples to build one single point cloud.";
  std::vector<registration::RangeScan> scans;
  const bool stanford = !in.stanford.empty();
  if (stanford) {
    const auto conf = pointcloud::readConf(in.stanford / "bun.conf");
    for (const char* name : {"bun000.ply", "bun045.ply"})
      for (const auto& s : conf.scans)
        if (s.file.filename() == name) scans.push_back(registration::loadScan(s.file, s.pose));
    if (scans.size() != 2)
      throw InputError((in.stanford / "bun.conf").string() + ": no bun000.ply and bun045.ply");
    f.shows =
        "The Stanford bunny's scans bun000 and bun045 at the poses of bun.conf (no "
        "further registration); the single scans' spacing is the median over both.";
  } else {
    const auto mesh = demoMesh(in, "bunny00.off");
    eval::ScanOptions so;
    so.views = 8;  // 45 degrees apart, as bun000 and bun045
    so.width = in.quick ? 240 : 480;
    so.height = in.quick ? 180 : 360;
    so.noiseSigma = 0.001;
    so.seed = in.seed;
    so.threads = in.threads;
    const auto scan = eval::scanMesh(mesh, so);
    for (int v = 0; v < 2; ++v) {
      registration::RangeScan s;
      s.cloud = scan.views[v].cloud;
      s.cloud.normals = registration::scanNormals(s.cloud);
      s.pose = scan.views[v].truePose.matrix();
      scans.push_back(std::move(s));
    }
    f.shows =
        "Without the Stanford scans (../shared/data): two virtual scans of CGAL's "
        "bunny00.off made by the range scanner of `pointfan scan`, 45 degrees apart, noise "
        "0.001, at their true poses.";
  }
  registration::MergeOptions raw;
  raw.smoothOverlap = raw.reduceOverlap = false;
  raw.threads = in.threads;
  const auto before = registration::mergeScans(scans, raw);
  registration::MergeOptions mo;
  mo.threads = in.threads;
  const auto start = Clock::now();
  const auto after = registration::mergeScans(scans, mo);
  const double seconds = secondsSince(start);
  const auto camera =
      figureCamera(pointcloud::boundingBox(before.cloud.positions), in.imageSize(), 20, 10);
  auto byScan = [](const PointCloud& c) {
    std::vector<Eigen::Vector3f> colours(c.size(), kGrey);
    for (std::size_t i = 0; i < c.size() && c.hasScanIds(); ++i)
      colours[i] = c.scanIds[i] == 0 ? kRed : kBlue;
    return colours;
  };
  const int dot = in.quick ? 1 : 2;
  f.panels.push_back(
      {"15a",
       writeImage(in, "figure15a.png",
                  colourPointsImage(before.cloud.positions, byScan(before.cloud), camera, dot)),
       "(a) the two samples stuck together (first red, second blue)"});
  f.panels.push_back(
      {"15b",
       writeImage(in, "figure15b.png",
                  colourPointsImage(after.cloud.positions, byScan(after.cloud), camera, dot)),
       "(b) merged: the overlap smoothed and reduced to the single scans' "
       "density"});
  f.panels.push_back({"15c",
                      writeImage(in, "figure15c.png",
                                 meshImage(fansOf(before.cloud, in.threads), camera, in.threads)),
                      "(c) the fans of (a)"});
  f.panels.push_back({"15d",
                      writeImage(in, "figure15d.png",
                                 meshImage(fansOf(after.cloud, in.threads), camera, in.threads)),
                      "(d) the fans of (b)"});
  f.number("stanford", "Stanford scans (1) or virtual scans (0)", stanford ? 1 : 0);
  f.number("points_scan0", "points of the first scan", double(scans[0].cloud.size()), "points");
  f.number("points_scan1", "points of the second scan", double(scans[1].cloud.size()), "points");
  f.number("points_out", "points after merging", double(after.pointsOut), "points");
  f.number("overlap_points", "points in the overlap", double(after.overlapPoints), "points");
  f.number("overlap_points_after", "overlap points left", double(after.overlapPointsAfter),
           "points");
  f.number("single_scan_spacing", "single scans' spacing in the overlap", after.singleScanSpacing,
           "model units");
  f.number("overlap_spacing_before", "overlap spacing before", after.overlapSpacingBefore,
           "model units");
  f.number("overlap_spacing_after", "overlap spacing after", after.overlapSpacingAfter,
           "model units");
  f.number("overlap_spacing_ratio", "overlap spacing after / single scans'",
           after.singleScanSpacing > 0 ? after.overlapSpacingAfter / after.singleScanSpacing : 0);
  f.number("seconds_smoothing", "overlap smoothing", after.secondsSmoothing, "s");
  f.number("seconds_reduction", "overlap reduction", after.secondsReduction, "s");
  f.number("seconds_merge", "merge in all", seconds, "s");
  return f;
}

}  // namespace pf::cli::figures
