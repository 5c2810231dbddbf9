// Figures 7, 8 and 11 of Linsen (2001), regenerated: Section 5 (reduction by information
// content, with colours, and refinement without details). See apps/pointfan/paper_figures.h.

#include "apps/pointfan/paper_figures.h"

#include "eval/renderer.h"
#include "pointcloud/fan_distance.h"
#include "pointcloud/fans.h"
#include "pointcloud/knn.h"
#include "pointcloud/reduction.h"
#include "pointcloud/refinement.h"
#include "pointcloud/sampling.h"

#include <algorithm>
#include <cmath>

namespace pf::cli::figures {

namespace {

using pointcloud::PointCloud;
using Clock = std::chrono::steady_clock;

// The weights of M_d alone.
pointcloud::InformationWeights distanceOnly() {
  pointcloud::InformationWeights w;
  w.p = w.c = w.u = w.colour = 0.0;
  return w;
}

// reducePointCloud to `keep` of the points with `weights`, no hierarchy; the seconds it took.
std::pair<PointCloud, double> reduced(const PointCloud& cloud, double keep,
                                      const pointcloud::InformationWeights& weights, int threads) {
  pointcloud::ReductionOptions o;
  o.weights = weights;
  o.keepFraction = keep;
  o.recordDetails = false;
  o.threads = threads;
  const auto start = Clock::now();
  auto result = pointcloud::reducePointCloud(cloud, o);
  return {std::move(result.cloud), secondsSince(start)};
}

// The colour pattern of Figure 8: bands across the body, in three colours, plus a spot; the
// colour edges do not follow the geometry, so only M_colour sees them.
Eigen::Vector3f patternColour(const Eigen::Vector3d& p) {
  const Eigen::Vector3f colours[] = {
      {0.85f, 0.15f, 0.1f}, {0.95f, 0.8f, 0.2f}, {0.15f, 0.35f, 0.8f}};
  if ((p - Eigen::Vector3d(-0.1, 0.1, 0.3)).norm() < 0.12) return {0.1f, 0.6f, 0.2f};
  const double t = 7.0 * (p.y() + 0.5 * p.x());
  const long band = static_cast<long>(std::floor(t));
  return colours[((band % 3) + 3) % 3];
}

pointcloud::FanOptions fanOptions(int threads) {
  pointcloud::FanOptions o;
  o.normals.neighbourhood.k = 8;
  o.normals.neighbourhood.threads = threads;
  return o;
}

// The median and the 95th percentile of the nearest-neighbour distances of `cloud`.
std::pair<double, double> spacings(const PointCloud& cloud) {
  const pointcloud::KnnIndex index(cloud.positions);
  std::vector<double> d = index.allNearest(1).squaredDistances;
  std::sort(d.begin(), d.end());
  return {std::sqrt(d[d.size() / 2]), std::sqrt(d[std::size_t(0.95 * double(d.size() - 1))])};
}

// For each point of `original`: its colour against the colour of the nearest point of `kept`;
// the RMS of the RGB differences.
double colourRms(const PointCloud& original, const PointCloud& kept) {
  const pointcloud::KnnIndex index(kept.positions);
  double sum = 0;
  for (std::size_t i = 0; i < original.size(); ++i) {
    const auto nearest = index.nearest(original.positions[i], 1);
    sum += (original.colors[i] - kept.colors[nearest[0].index]).squaredNorm();
  }
  return std::sqrt(sum / double(original.size()));
}

}  // namespace

Figure figure7(const FigureInputs& in) {
  Figure f;
  f.id = "7";
  f.caption =
      "Reducing a point cloud (a) only by considering distances (b) or by considering "
      "surface features as well (c).";
  const bool dragon = std::filesystem::exists(in.meshes / "ChineseDragon-10kv.off");
  const auto mesh = demoMesh(in, dragon ? "ChineseDragon-10kv.off" : "bunny00.off");
  PointCloud cloud = pointcloud::sampleSurface(mesh, in.points(40000), in.seed);
  cloud.normals.clear();
  constexpr double kKeep = 0.42;  // the paper's 42 %
  const auto [byDistance, secondsD] = reduced(cloud, kKeep, distanceOnly(), in.threads);
  const auto [byInformation, secondsM] = reduced(cloud, kKeep, {}, in.threads);
  const auto dD = pointcloud::distanceToFans(cloud.positions, byDistance, 8, 8, in.threads);
  const auto dM = pointcloud::distanceToFans(cloud.positions, byInformation, 8, 8, in.threads);
  const auto camera =
      figureCamera(pointcloud::boundingBox(cloud.positions), in.imageSize(), dragon ? 20 : -30, 20);
  f.panels.push_back(
      {"7a",
       writeImage(in, "figure7a.png", meshImage(fansOf(cloud, in.threads), camera, in.threads)),
       "(a) the cloud as fans"});
  f.panels.push_back({"7b",
                      writeImage(in, "figure7b.png",
                                 meshImage(fansOf(byDistance, in.threads), camera, in.threads)),
                      "(b) reduced to 42 % by M_d alone"});
  f.panels.push_back({"7c",
                      writeImage(in, "figure7c.png",
                                 meshImage(fansOf(byInformation, in.threads), camera, in.threads)),
                      "(c) reduced to 42 % by the full information content M"});
  f.shows =
      std::string("Random points on CGAL's ") +
      (dragon ? "ChineseDragon-10kv.off (a dragon, with teeth, as in the paper)" : "bunny00.off") +
      "; the error is the distance from every original point to the fans of the reduced "
      "cloud (as `pointfan reduce --measure` and the demo's Figure 7).";
  f.number("points_in", "points", double(cloud.size()), "points");
  f.number("points_out", "points kept", double(byInformation.size()), "points");
  f.number("diagonal", "bounding-box diagonal (for scale)",
           pointcloud::boundingBox(cloud.positions).diagonal().norm(), "model units");
  f.number("distance_mean_md", "(b) M_d: mean distance to the fans", dD.mean, "model units");
  f.number("distance_p95_md", "(b) M_d: 95th percentile", dD.p95, "model units");
  f.number("distance_max_md", "(b) M_d: largest", dD.max, "model units");
  f.number("distance_mean_m", "(c) M: mean distance to the fans", dM.mean, "model units");
  f.number("distance_p95_m", "(c) M: 95th percentile", dM.p95, "model units");
  f.number("distance_max_m", "(c) M: largest", dM.max, "model units");
  f.number("seconds_md", "(b) reduction", secondsD, "s");
  f.number("seconds_m", "(c) reduction", secondsM, "s");
  return f;
}

Figure figure8(const FigureInputs& in) {
  Figure f;
  f.id = "8";
  f.caption =
      "Reducing a point cloud (a) to 50% with (c) and without (b) taking care about the "
      "colour information.";
  const auto mesh = demoMesh(in, "bunny00.off");
  PointCloud cloud = pointcloud::sampleSurface(mesh, in.points(40000), in.seed);
  cloud.normals.clear();
  cloud.colors.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    cloud.colors[i] = patternColour(cloud.positions[i]);
  auto noColour = pointcloud::InformationWeights{};
  noColour.colour = 0.0;
  const auto [without, secondsWithout] = reduced(cloud, 0.5, noColour, in.threads);
  const auto [with, secondsWith] = reduced(cloud, 0.5, {}, in.threads);
  // Points on a colour edge: some of their 8 nearest have another colour.
  const pointcloud::KnnIndex index(cloud.positions, in.threads);
  const auto knn = index.allNearest(8, {in.threads, {}});
  std::vector<bool> edge(cloud.size(), false);
  std::size_t edges = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (int j = 0; j < knn.k && !edge[i]; ++j)
      edge[i] = cloud.colors[knn.indices[i * knn.k + j]] != cloud.colors[i];
    edges += edge[i] ? 1 : 0;
  }
  auto edgesKept = [&](const PointCloud& kept) {
    const pointcloud::KnnIndex original(cloud.positions);
    std::size_t count = 0;
    for (const auto& p : kept.positions) {
      const auto hit = original.nearest(p, 1);  // a kept point is one of the originals
      count += edge[hit[0].index] ? 1 : 0;
    }
    return double(count);
  };
  const auto camera =
      figureCamera(pointcloud::boundingBox(cloud.positions), in.imageSize(), -30, 15);
  const int radius = in.quick ? 1 : 2;
  f.panels.push_back({"8a",
                      writeImage(in, "figure8a.png",
                                 colourPointsImage(cloud.positions, cloud.colors, camera, radius)),
                      "(a) the coloured cloud, flat: each point a disc in its colour"});
  f.panels.push_back(
      {"8b",
       writeImage(in, "figure8b.png",
                  colourPointsImage(without.positions, without.colors, camera, radius)),
       "(b) reduced to 50 % without M_colour"});
  f.panels.push_back({"8c",
                      writeImage(in, "figure8c.png",
                                 colourPointsImage(with.positions, with.colors, camera, radius)),
                      "(c) reduced to 50 % with M_colour (weight 1, as the other terms)"});
  f.shows =
      "Random points on CGAL's bunny00.off coloured by a pattern of bands and a spot that "
      "ignores the geometry; drawn flat, as the paper does, so that only colour shows.";
  f.number("points_in", "points", double(cloud.size()), "points");
  f.number("points_out", "points kept", double(with.size()), "points");
  f.number("edge_points", "points on a colour edge", double(edges), "points");
  f.number("edge_kept_without", "(b) edge points kept without M_colour", edgesKept(without),
           "points");
  f.number("edge_kept_with", "(c) edge points kept with M_colour", edgesKept(with), "points");
  f.number("colour_rms_without", "(b) RMS colour error of the nearest kept point",
           colourRms(cloud, without), "RGB in [0, 1]");
  f.number("colour_rms_with", "(c) RMS colour error of the nearest kept point",
           colourRms(cloud, with), "RGB in [0, 1]");
  f.number("seconds_without", "(b) reduction", secondsWithout, "s");
  f.number("seconds_with", "(c) reduction", secondsWith, "s");
  return f;
}

Figure figure11(const FigureInputs& in) {
  Figure f;
  f.id = "11";
  f.caption =
      "Refining a point cloud, thus raising the number of points to 1000% of the "
      "original amount.";
  const auto mesh = demoMesh(in, "bunny00.off");
  PointCloud cloud = pointcloud::sampleSurface(mesh, in.points(4000), in.seed);
  cloud.normals.clear();
  pointcloud::RefinementOptions o;
  o.factor = 10.0;  // 1000 %
  const auto start = Clock::now();
  const auto refined = pointcloud::refinePointCloud(cloud, o);
  const double seconds = secondsSince(start);
  std::vector<Eigen::Vector3d> inserted(
      refined.cloud.positions.begin() + std::ptrdiff_t(cloud.size()),
      refined.cloud.positions.end());
  const auto camera =
      figureCamera(pointcloud::boundingBox(cloud.positions), in.imageSize(), -30, 15);
  const auto before = pointcloud::computeFans(cloud, fanOptions(in.threads));
  const auto after = pointcloud::computeFans(refined.cloud, fanOptions(in.threads));
  f.panels.push_back({"11a",
                      writeImage(in, "figure11a.png", meshImage(before.mesh, camera, in.threads)),
                      "(a) the cloud as fans"});
  f.panels.push_back(
      {"11b",
       writeImage(in, "figure11b.png",
                  shadedImage([&](eval::Renderer& r) { r.addSplats(after.mesh.vertices); }, camera,
                              in.threads)),
       "(b) refined to 1000 % (Section 5.3, no detail information), as splats"});
  f.panels.push_back({"11c",
                      writeImage(in, "figure11c.png", meshImage(after.mesh, camera, in.threads)),
                      "(c) the refined cloud as fans, k = 8"});
  f.shows =
      "Random points on CGAL's bunny00.off refined without details: each inserted point is "
      "the M-weighted mean of three ring members, moved by the smoothing operator; its "
      "distance to the bunny mesh says how well it lands on the surface, the spread of the "
      "nearest-neighbour distances how evenly the points are spread (the holes of (c) are "
      "where the k = 8 nearest of crowded inserted points do not reach across).";
  const auto [medianIn, p95In] = spacings(cloud);
  const auto [medianOut, p95Out] = spacings(refined.cloud);
  f.number("points_in", "points", double(cloud.size()), "points");
  f.number("points_out", "points after refinement", double(refined.cloud.size()), "points");
  f.number("ratio", "points out / points in", double(refined.cloud.size()) / double(cloud.size()));
  f.number("rms_inserted", "RMS distance of the inserted points to the surface",
           rmsDistanceToMesh(inserted, mesh, in.threads), "model units");
  f.number("spacing_in", "input: median nearest-neighbour distance", medianIn, "model units");
  f.number("spacing_spread_in", "input: 95th percentile / median of those distances",
           p95In / medianIn);
  f.number("spacing_out", "refined: median nearest-neighbour distance", medianOut, "model units");
  f.number("spacing_spread_out", "refined: 95th percentile / median of those distances",
           p95Out / medianOut);
  f.number("boundary_in", "input: boundary points of the fans", double(before.boundaryPoints),
           "points");
  f.number("boundary_out", "refined: boundary points of the fans", double(after.boundaryPoints),
           "points");
  f.number("seconds_refinement", "refinement", seconds, "s");
  return f;
}

}  // namespace pf::cli::figures
