// Figures 1, 2, 3 and 5 of Linsen (2001), regenerated: Section 3 (neighbourhoods and fans) and
// Section 4 (smoothing). See apps/pointfan/paper_figures.h.

#include "apps/pointfan/paper_figures.h"
#include "apps/pointfan/report.h"

#include "eval/renderer.h"
#include "pointcloud/fans.h"
#include "pointcloud/knn.h"
#include "pointcloud/neighbourhood.h"
#include "pointcloud/sampling.h"
#include "pointcloud/smoothing.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

namespace pf::cli::figures {

namespace {

using pointcloud::PointCloud;
using Clock = std::chrono::steady_clock;

// An orthonormal frame (x, y) of the plane with normal n.
std::pair<Eigen::Vector3d, Eigen::Vector3d> planeFrame(const Eigen::Vector3d& n) {
  const Eigen::Vector3d x = n.unitOrthogonal();
  return {x, n.cross(x).normalized()};
}

// The largest angle, degrees, between angularly successive members of `ring` about p in the
// plane with normal n (360 for fewer than two members).
double largestGapDeg(const std::vector<Eigen::Vector3d>& positions, std::uint32_t p,
                     const std::vector<std::uint32_t>& ring, const Eigen::Vector3d& n) {
  if (ring.size() < 2) return 360.0;
  const auto [x, y] = planeFrame(n);
  std::vector<double> angles;
  for (const auto q : ring) {
    const Eigen::Vector3d d = positions[q] - positions[p];
    angles.push_back(std::atan2(d.dot(y), d.dot(x)));
  }
  std::sort(angles.begin(), angles.end());
  double gap = angles.front() + 2 * M_PI - angles.back();
  for (std::size_t i = 1; i < angles.size(); ++i) gap = std::max(gap, angles[i] - angles[i - 1]);
  return gap * 180.0 / M_PI;
}

// One panel of Figure 1: the candidates of p projected into its plane (grey), p (black), the
// ring (coloured) with its fan, sorted by angle; the largest gap written under it.
std::string ringSvg(const std::vector<Eigen::Vector3d>& positions, std::uint32_t p,
                    const std::vector<std::uint32_t>& candidates,
                    const std::vector<std::uint32_t>& ring, const Eigen::Vector3d& n,
                    const std::string& title, const char* colour, double gapDeg) {
  const auto [x, y] = planeFrame(n);
  auto project = [&](std::uint32_t q) {
    const Eigen::Vector3d d = positions[q] - positions[p];
    return Eigen::Vector2d(d.dot(x), d.dot(y));
  };
  double reach = 1e-12;
  for (const auto q : candidates) reach = std::max(reach, project(q).norm());
  constexpr double kSize = 320, kHalf = 140;
  auto sx = [&](const Eigen::Vector2d& v) { return kSize / 2 + kHalf * v.x() / reach; };
  auto sy = [&](const Eigen::Vector2d& v) { return kSize / 2 + 10 - kHalf * v.y() / reach; };
  std::vector<std::pair<double, std::uint32_t>> sorted;
  for (const auto q : ring) sorted.push_back({std::atan2(project(q).y(), project(q).x()), q});
  std::sort(sorted.begin(), sorted.end());
  std::ostringstream svg;
  svg << svgPlotHeader(kSize, kSize + 30, 10, title);
  const Eigen::Vector2d o(0, 0);
  // The fan: a triangle for each pair of successive members less than pi apart.
  for (std::size_t i = 0; i < sorted.size() && sorted.size() > 1; ++i) {
    const auto& a = sorted[i];
    const auto& b = sorted[(i + 1) % sorted.size()];
    double gap = b.first - a.first;
    if (gap <= 0) gap += 2 * M_PI;
    if (gap >= M_PI) continue;
    const Eigen::Vector2d pa = project(a.second), pb = project(b.second);
    svg << "<polygon points=\"" << sx(o) << "," << sy(o) << " " << sx(pa) << "," << sy(pa) << " "
        << sx(pb) << "," << sy(pb) << "\" fill=\"" << colour << "\" fill-opacity=\"0.18\" stroke=\""
        << colour << "\" stroke-width=\"1\"/>\n";
  }
  for (const auto q : candidates) {
    const Eigen::Vector2d v = project(q);
    svg << "<circle cx=\"" << sx(v) << "\" cy=\"" << sy(v) << "\" r=\"3\" fill=\"#aaa\"/>\n";
  }
  for (const auto& [angle, q] : sorted) {
    const Eigen::Vector2d v = project(q);
    svg << "<circle cx=\"" << sx(v) << "\" cy=\"" << sy(v) << "\" r=\"5\" fill=\"" << colour
        << "\"/>\n";
  }
  svg << "<circle cx=\"" << sx(o) << "\" cy=\"" << sy(o) << "\" r=\"5\" fill=\"black\"/>"
      << "<text x=\"" << sx(o) + 7 << "\" y=\"" << sy(o) - 7
      << "\" font-weight=\"bold\">p</text>\n";
  char text[96];
  std::snprintf(text, sizeof text, "%zu neighbours; largest gap %.0f degrees", ring.size(), gapDeg);
  svg << "<text x=\"10\" y=\"" << kSize + 22 << "\">" << text << "</text>\n</svg>\n";
  return svg.str();
}

// The 2D top view of triangles over positions (x, y), for Figure 3.
std::string trianglesSvg(const std::vector<Eigen::Vector3d>& positions,
                         const std::vector<pointcloud::Triangle>& triangles,
                         const std::vector<Eigen::Vector3d>& frame, const std::string& title,
                         const char* colour) {
  const pointcloud::BoundingBox box = pointcloud::boundingBox(frame);
  const double scale = 300.0 / std::max(box.diagonal().x(), box.diagonal().y());
  auto sx = [&](const Eigen::Vector3d& p) { return 10 + scale * (p.x() - box.min.x()); };
  auto sy = [&](const Eigen::Vector3d& p) { return 40 + scale * (box.max.y() - p.y()); };
  std::ostringstream svg;
  svg << svgPlotHeader(320, 350, 10, title);
  for (const auto& t : triangles) {
    svg << "<polygon points=\"";
    for (const auto v : t) svg << sx(positions[v]) << "," << sy(positions[v]) << " ";
    svg << "\" fill=\"" << colour << "\" fill-opacity=\"0.06\" stroke=\"" << colour
        << "\" stroke-width=\"0.7\"/>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

// The three angles of triangle t, radians.
std::array<double, 3> triangleAngles(const std::vector<Eigen::Vector3d>& p,
                                     const pointcloud::Triangle& t) {
  std::array<double, 3> a{};
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d u = p[t[(i + 1) % 3]] - p[t[i]], v = p[t[(i + 2) % 3]] - p[t[i]];
    a[i] = std::atan2(u.cross(v).norm(), u.dot(v));
  }
  return a;
}

}  // namespace

Figure figure1(const FigureInputs& in) {
  Figure f;
  f.id = "1";
  f.caption = "Necessity of the angle criterion for choosing the neighbours of a point p.";
  const auto mesh = demoMesh(in, "bunny00.off");
  const PointCloud cloud = pointcloud::sampleSurface(mesh, in.points(20000), in.seed);
  const auto& pos = cloud.positions;
  constexpr int kK = 8;
  pointcloud::KnnIndex index(pos, in.threads);
  pointcloud::NeighbourhoodOptions options;
  options.k = kK;
  options.threads = in.threads;
  const auto rings = pointcloud::computeNeighbourhoods(index, pos, options);
  const auto knn = index.allNearest(3 * kK, {in.threads, {}});
  // Per point: the k nearest as a ring, in the plane of the Section 3 fit (the same plane the
  // angle criterion sorts in), and its largest gap.
  std::size_t oneSided = 0, halfSided = 0, repaired = 0;
  std::uint32_t worst = 0;
  double worstGap = -1;
  std::uint32_t anyWorst = 0;  // the widest one-sided ring even where the criterion cannot close
  double anyGap = -1;
  for (std::uint32_t i = 0; i < pos.size(); ++i) {
    const std::vector<std::uint32_t> nearest(knn.indices.begin() + std::ptrdiff_t(i) * knn.k,
                                             knn.indices.begin() + std::ptrdiff_t(i) * knn.k + kK);
    const Eigen::Vector3d n = rings.planeNormals[i].cast<double>();
    const double gap = largestGapDeg(pos, i, nearest, n);
    if (gap <= 90.0) continue;
    ++oneSided;
    halfSided += gap >= 180.0 ? 1 : 0;
    if (anyGap < 0 || gap > anyGap) anyGap = gap, anyWorst = i;
    if (rings.isBoundary(i)) continue;
    ++repaired;
    if (gap > worstGap) worstGap = gap, worst = i;
  }
  if (worstGap < 0) worst = anyWorst, worstGap = std::max(anyGap, 0.0);
  const Eigen::Vector3d n = rings.planeNormals[worst].cast<double>();
  const std::vector<std::uint32_t> candidates(
      knn.indices.begin() + std::ptrdiff_t(worst) * knn.k,
      knn.indices.begin() + std::ptrdiff_t(worst + 1) * knn.k);
  const std::vector<std::uint32_t> nearest(candidates.begin(), candidates.begin() + kK);
  const auto ring = rings.ring(worst);
  const std::vector<std::uint32_t> angleRing(ring.begin(), ring.end());
  const double angleGap = largestGapDeg(pos, worst, angleRing, n);
  f.panels.push_back(
      {"1a",
       writeSvg(
           in, "figure1a.svg",
           ringSvg(pos, worst, candidates, nearest, n, "(a) the 8 nearest", "#d62728", worstGap)),
       "(a) the k = 8 nearest neighbours of p, sorted in its plane, with their fan"});
  f.panels.push_back({"1b",
                      writeSvg(in, "figure1b.svg",
                               ringSvg(pos, worst, candidates, angleRing, n,
                                       "(b) the angle criterion", "#1f77b4", angleGap)),
                      "(b) the neighbours chosen with the angle criterion (no gap above 90 "
                      "degrees) among the 24 nearest candidates (grey)"});
  f.shows =
      "A random sampling of CGAL's bunny00.off; of its points, the one whose 8 nearest "
      "neighbours leave the widest gap although the angle criterion closes its ring.";
  f.number("points", "points sampled", double(pos.size()), "points");
  f.number("k", "neighbours k", kK);
  f.number("one_sided", "points whose 8 nearest leave a gap above 90 degrees", double(oneSided),
           "points");
  f.number("half_sided",
           "points whose 8 nearest lie in one half of the plane (gap of 180 "
           "degrees or more)",
           double(halfSided), "points");
  f.number("one_sided_closed",
           "points whose 8 nearest leave a gap above 90 degrees where the angle-criterion ring "
           "closes (repaired)",
           double(repaired), "points");
  f.number("shown_gap_nearest_deg", "largest gap of the shown point's 8 nearest", worstGap, "deg");
  f.number("shown_gap_angle_deg", "largest gap of its angle-criterion ring", angleGap, "deg");
  f.number("shown_ring_size", "members of its angle-criterion ring", double(angleRing.size()));
  return f;
}

Figure figure2(const FigureInputs& in) {
  Figure f;
  f.id = "2";
  f.caption =
      "(a) Plotting the points of a point cloud. (b) Drawing an accumulation of pieces of "
      "the represented surface. (c) Our visualization of a point cloud representation.";
  const auto mesh = demoMesh(in, "bunny00.off");
  PointCloud cloud = pointcloud::sampleSurface(mesh, in.points(40000), in.seed);
  cloud.normals.clear();  // everything below comes from the points alone
  const auto camera =
      figureCamera(pointcloud::boundingBox(cloud.positions), in.imageSize(), -30, 15);
  pointcloud::FanOptions options;
  options.normals.neighbourhood.k = 8;
  options.normals.neighbourhood.threads = in.threads;
  options.triangles = pointcloud::FanTriangleSet::kAll;  // the paper's fans, as they are
  const auto fans = pointcloud::computeFans(cloud, options);
  options.triangles = pointcloud::FanTriangleSet::kSelected;
  const std::size_t selected = pointcloud::computeFans(cloud, options).mesh.faces.size();
  const std::vector<Eigen::Vector3f> black(cloud.size(), Eigen::Vector3f::Zero());
  f.panels.push_back(
      {"2a", writeImage(in, "figure2a.png", colourPointsImage(cloud.positions, black, camera, 0)),
       "(a) the points, one pixel each"});
  double splatRadius = 0;
  const auto splats =
      shadedImage([&](eval::Renderer& r) { splatRadius = r.addSplats(fans.mesh.vertices); }, camera,
                  in.threads);
  f.panels.push_back({"2b", writeImage(in, "figure2b.png", splats),
                      "(b) oriented discs (splats) of 1.5 times the median spacing"});
  const auto start = Clock::now();
  const auto image = meshImage(fans.mesh, camera, in.threads);
  const double renderSeconds = secondsSince(start);
  f.panels.push_back({"2c", writeImage(in, "figure2c.png", image),
                      "(c) the triangle fans, k = 8, Phong-shaded with the oriented normals"});
  f.shows =
      "Random points on CGAL's bunny00.off, without their normals: the fans' normals are "
      "the Section 3 plane fits, oriented by the minimal spanning tree.";
  const double n = double(cloud.size());
  f.number("points", "points", n, "points");
  f.number("triangles", "fan triangles after removing duplicates", double(fans.mesh.faces.size()));
  f.number("triangles_before_dedup", "fan triangles before", double(fans.trianglesBeforeDedup));
  f.number("triangles_per_point", "triangles per point (paper: about 2.5 for k = 6)",
           double(fans.mesh.faces.size()) / n);
  f.number("selected_triangles_per_point",
           "triangles per point of `pointfan fans` by default (--triangles select: no two "
           "overlapping at a shared corner, gaps closed)",
           double(selected) / n);
  f.number("boundary_points", "boundary points (ring does not close)", double(fans.boundaryPoints));
  f.number("splat_radius", "splat radius", splatRadius, "model units");
  f.number("seconds_neighbourhoods", "neighbourhoods", fans.secondsNeighbourhoods, "s");
  f.number("seconds_orientation", "orientation", fans.secondsOrientation, "s");
  f.number("seconds_fans", "fans and duplicates", fans.secondsFans, "s");
  f.number("seconds_render", "rendering (c)", renderSeconds, "s");
  return f;
}

Figure figure3(const FigureInputs& in) {
  Figure f;
  f.id = "3";
  f.caption =
      "The Laplace-operator applied to a triangular mesh (a) changes the triangle shapes "
      "(b), in contrast to our smoothing operator (c).";
  // A triangular mesh of an irregularly sampled, slightly noisy plane: a grid whose columns
  // crowd to the left (x = t^1.7) and whose rows are jittered, each cell cut into two triangles.
  // The operators move the points over their Section 3 rings; the mesh's triangles are drawn at
  // the moved points.
  std::mt19937_64 rng(in.seed);
  std::uniform_real_distribution<double> jitter(-0.25, 0.25);
  std::normal_distribution<double> noise(0.0, 0.004);
  constexpr int kColumns = 20, kRows = 16;
  PointCloud cloud;
  for (int j = 0; j < kRows; ++j)
    for (int i = 0; i < kColumns; ++i) {
      const double t = double(i) / (kColumns - 1);
      const double y = (j + (j > 0 && j < kRows - 1 ? jitter(rng) : 0.0)) / (kRows - 1);
      cloud.positions.push_back({std::pow(t, 1.7), y, noise(rng)});
    }
  const std::size_t n = cloud.size();
  std::vector<pointcloud::Triangle> triangles;
  for (std::uint32_t j = 0; j + 1 < kRows; ++j)
    for (std::uint32_t i = 0; i + 1 < kColumns; ++i) {
      const std::uint32_t a = j * kColumns + i, b = a + 1, c = a + kColumns + 1, d = a + kColumns;
      triangles.push_back({a, b, c});
      triangles.push_back({a, c, d});
    }
  pointcloud::NeighbourhoodOptions nopt;
  nopt.k = 8;
  nopt.threads = in.threads;
  const auto rings = pointcloud::computeNeighbourhoods(cloud.positions, nopt);
  auto smooth = [&](pointcloud::SmoothingOperator op) {
    pointcloud::SmoothingOptions o;
    o.op = op;
    o.iterations = 10;
    o.boundary = pointcloud::BoundaryPolicy::Fixed;  // the patch's rim stays where it is
    o.updateNormals = false;
    o.threads = in.threads;
    o.neighbourhood = nopt;
    return pointcloud::smoothPointCloud(cloud, rings, o).cloud.positions;
  };
  const auto laplace = smooth(pointcloud::SmoothingOperator::Laplace);
  const auto linsen = smooth(pointcloud::SmoothingOperator::Linsen);
  auto measure = [&](const std::vector<Eigen::Vector3d>& p, const std::string& key,
                     const std::string& name) {
    double sliding = 0, height = 0, angle = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      sliding += (p[i] - cloud.positions[i]).head<2>().norm();
      height += p[i].z() * p[i].z();
    }
    for (const auto& t : triangles) {
      const auto a = triangleAngles(cloud.positions, t), b = triangleAngles(p, t);
      for (int i = 0; i < 3; ++i) angle += std::abs(a[i] - b[i]);
    }
    f.number(key + "_sliding", name + ": mean movement within the plane", sliding / double(n),
             "model units");
    f.number(key + "_angle_change_deg", name + ": mean change of a triangle angle",
             angle / (3.0 * double(triangles.size())) * 180.0 / M_PI, "deg");
    f.number(key + "_height_rms", name + ": RMS height (the noise left)",
             std::sqrt(height / double(n)), "model units");
  };
  double height = 0;
  for (const auto& p : cloud.positions) height += p.z() * p.z();
  f.number("points", "points", double(n), "points");
  f.number("triangles", "triangles of the mesh", double(triangles.size()));
  f.number("input_height_rms", "input: RMS height (noise, sigma 0.004)",
           std::sqrt(height / double(n)), "model units");
  measure(laplace, "laplace", "Laplace");
  measure(linsen, "linsen", "ours");
  f.panels.push_back(
      {"3a",
       writeSvg(in, "figure3a.svg",
                trianglesSvg(cloud.positions, triangles, cloud.positions, "(a) the mesh", "#444")),
       "(a) a mesh of an irregularly sampled noisy plane, seen from above"});
  f.panels.push_back({"3b",
                      writeSvg(in, "figure3b.svg",
                               trianglesSvg(laplace, triangles, cloud.positions,
                                            "(b) Laplace, 10 steps", "#d62728")),
                      "(b) after 10 steps of the uniform Laplacian (lambda 0.6307)"});
  f.panels.push_back({"3c",
                      writeSvg(in, "figure3c.svg",
                               trianglesSvg(linsen, triangles, cloud.positions,
                                            "(c) ours, 10 iterations", "#1f77b4")),
                      "(c) after 10 lambda|mu iterations of the paper's operator"});
  f.shows =
      "The same triangles drawn at the smoothed positions; both operators work over the "
      "Section 3 rings (k = 8) of the points, and the rim (open rings) is held fixed.";
  return f;
}

Figure figure5(const FigureInputs& in) {
  Figure f;
  f.id = "5";
  f.caption = "Error elimination by applying our smoothing operator.";
  const auto mesh = demoMesh(in, "bunny00.off");
  PointCloud cloud = pointcloud::sampleSurface(mesh, in.points(30000), in.seed);
  // Distortion along the true normals, sigma 0.4 % of the bounding-box diagonal.
  const double sigma = 0.004 * pointcloud::boundingBox(cloud.positions).diagonal().norm();
  std::mt19937_64 rng(in.seed + 5);
  std::normal_distribution<double> noise(0.0, sigma);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    cloud.positions[i] += noise(rng) * cloud.normals[i].cast<double>();
  cloud.normals.clear();
  pointcloud::SmoothingOptions o;
  o.op = pointcloud::SmoothingOperator::Linsen;
  o.iterations = 10;
  o.threads = in.threads;
  o.neighbourhood.k = 8;
  const auto start = Clock::now();
  const auto smoothed = pointcloud::smoothPointCloud(cloud, o);
  const double seconds = secondsSince(start);
  o.op = pointcloud::SmoothingOperator::Taubin;
  const auto taubin = pointcloud::smoothPointCloud(cloud, o);
  const auto camera =
      figureCamera(pointcloud::boundingBox(cloud.positions), in.imageSize(), -30, 15);
  f.panels.push_back(
      {"5a",
       writeImage(in, "figure5a.png", meshImage(fansOf(cloud, in.threads), camera, in.threads)),
       "(a) the distorted points as fans"});
  f.panels.push_back({"5b",
                      writeImage(in, "figure5b.png",
                                 meshImage(fansOf(smoothed.cloud, in.threads), camera, in.threads)),
                      "(b) after 10 lambda|mu iterations of the paper's operator, k = 8"});
  f.shows =
      "Random points on CGAL's bunny00.off moved along the surface normal by Gaussian "
      "noise; distances are to the bunny mesh itself.";
  f.number("points", "points", double(cloud.size()), "points");
  f.number("noise_sigma", "noise sigma", sigma, "model units");
  f.number("rms_before", "RMS distance to the surface, distorted",
           rmsDistanceToMesh(cloud.positions, mesh, in.threads), "model units");
  f.number("rms_after", "RMS distance, after our operator",
           rmsDistanceToMesh(smoothed.cloud.positions, mesh, in.threads), "model units");
  f.number("rms_after_taubin", "RMS distance, after Taubin's (same iterations, for comparison)",
           rmsDistanceToMesh(taubin.cloud.positions, mesh, in.threads), "model units");
  f.number("mean_displacement", "mean displacement, ours", smoothed.meanDisplacement,
           "model units");
  f.number("seconds_smoothing", "smoothing, ours", seconds, "s");
  return f;
}

}  // namespace pf::cli::figures
