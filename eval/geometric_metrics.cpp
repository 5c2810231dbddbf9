#include "eval/geometric_metrics.h"

#include "eval/closest_point.h"
#include "eval/image_io.h"

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

namespace pf::eval {

namespace {

// Fraction of distances <= t, mean and max; and the normal agreement where both exist.
struct Direction {
  double mean = 0.0;
  double max = 0.0;
  double within = 0.0;
  double normalSum = 0.0;
  std::size_t normalCount = 0;
  std::vector<double> angleDeg;  // per sample with a normal, when asked for
};

Direction measure(const pointcloud::PointCloud& samples, const ClosestPointIndex& target,
                  double threshold, int threads, const ProgressCallback& progress,
                  const std::string& stage, bool keepAngles = false) {
  const auto hits = target.closestAll(samples.positions, threads, progress, stage);
  Direction d;
  std::size_t within = 0;
  for (std::size_t i = 0; i < hits.size(); ++i) {
    const ClosestHit& h = hits[i];
    d.mean += h.distance;
    d.max = std::max(d.max, h.distance);
    within += h.distance <= threshold;
    if (samples.hasNormals() && h.normal.squaredNorm() > 0.0) {
      const Eigen::Vector3d n = samples.normals[i].cast<double>();
      if (n.squaredNorm() > 0.0) {
        const double agreement = std::min(1.0, std::abs(n.normalized().dot(h.normal)));
        d.normalSum += agreement;
        ++d.normalCount;
        if (keepAngles) d.angleDeg.push_back(std::acos(agreement) * (180.0 / M_PI));
      }
    }
  }
  if (!hits.empty()) {
    d.mean /= hits.size();
    d.within = double(within) / hits.size();
  }
  return d;
}

}  // namespace

pointcloud::PointCloud sampleSurface(const pointcloud::TriangleMesh& mesh, std::size_t count,
                                     std::uint64_t seed) {
  const auto& v = mesh.vertices.positions;
  std::vector<double> cumulative;
  cumulative.reserve(mesh.faces.size());
  double total = 0.0;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    for (std::uint32_t index : t) {
      if (index >= v.size()) {
        throw InputError("sampling: face " + std::to_string(f) + " uses vertex " +
                         std::to_string(index) + " of " + std::to_string(v.size()));
      }
    }
    const double area = 0.5 * (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).norm();
    total += std::isfinite(area) ? area : 0.0;
    cumulative.push_back(total);
  }
  if (!(total > 0.0)) throw InputError("sampling: the mesh has no faces of positive area");
  pointcloud::PointCloud samples;
  samples.positions.reserve(count);
  samples.normals.reserve(count);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (std::size_t i = 0; i < count; ++i) {
    const double pick = uniform(rng) * total;
    const std::size_t f = std::min<std::size_t>(
        std::upper_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin(),
        cumulative.size() - 1);
    const auto& t = mesh.faces[f];
    // sqrt(r1) makes the barycentric coordinates uniform over the triangle's area.
    const double r1 = std::sqrt(uniform(rng)), r2 = uniform(rng);
    const Eigen::Vector3d p = (1.0 - r1) * v[t[0]] + r1 * (1.0 - r2) * v[t[1]] + r1 * r2 * v[t[2]];
    samples.positions.push_back(p);
    samples.normals.push_back(
        (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).normalized().cast<float>());
  }
  return samples;
}

std::vector<double> distancesToMesh(const std::vector<Eigen::Vector3d>& points,
                                    const pointcloud::TriangleMesh& mesh, int threads,
                                    const ProgressCallback& progress) {
  const ClosestPointIndex index(mesh);
  const auto hits = index.closestAll(points, threads, progress, "distances");
  std::vector<double> distances(hits.size());
  for (std::size_t i = 0; i < hits.size(); ++i) distances[i] = hits[i].distance;
  return distances;
}

GeometricMetrics compareGeometry(const pointcloud::TriangleMesh& reference,
                                 const pointcloud::TriangleMesh& candidate,
                                 const GeometricOptions& o) {
  if (reference.faces.empty()) throw InputError("geometric metrics: the reference has no faces");
  if (candidate.vertices.empty())
    throw InputError("geometric metrics: the candidate has no points");
  GeometricMetrics m;
  const ClosestPointIndex referenceIndex(reference);
  m.threshold =
      o.fscoreFraction * pointcloud::boundingBox(reference.vertices.positions).diagonal().norm();

  const pointcloud::PointCloud referenceSamples = sampleSurface(reference, o.samples, o.seed);
  const bool candidateIsMesh = !candidate.faces.empty();
  pointcloud::PointCloud candidateSamples;
  if (candidateIsMesh) {
    // A different seed, so the two samplings are independent even for identical meshes.
    candidateSamples = sampleSurface(candidate, o.samples, o.seed + 0x5DEECE66Dull);
  } else {
    candidateSamples.positions = candidate.vertices.positions;
    if (candidate.vertices.hasNormals()) candidateSamples.normals = candidate.vertices.normals;
  }
  std::unique_ptr<ClosestPointIndex> candidateIndex =
      candidateIsMesh ? std::make_unique<ClosestPointIndex>(candidate)
                      : std::make_unique<ClosestPointIndex>(candidate.vertices);

  const Direction c2r = measure(candidateSamples, referenceIndex, m.threshold, o.threads,
                                o.progress, "candidate to reference", true);
  const Direction r2c = measure(referenceSamples, *candidateIndex, m.threshold, o.threads,
                                o.progress, "reference to candidate");
  m.referenceSamples = referenceSamples.size();
  m.candidateSamples = candidateSamples.size();
  m.candidateToReferenceMean = c2r.mean;
  m.referenceToCandidateMean = r2c.mean;
  m.candidateToReferenceMax = c2r.max;
  m.referenceToCandidateMax = r2c.max;
  m.chamfer = 0.5 * (c2r.mean + r2c.mean);
  m.hausdorff = std::max(c2r.max, r2c.max);
  m.precision = c2r.within;
  m.recall = r2c.within;
  m.fscore =
      m.precision + m.recall > 0.0 ? 2.0 * m.precision * m.recall / (m.precision + m.recall) : 0.0;
  if (c2r.normalCount + r2c.normalCount > 0 &&
      (candidateIsMesh || candidate.vertices.hasNormals())) {
    m.normalConsistency =
        (c2r.normalSum + r2c.normalSum) / double(c2r.normalCount + r2c.normalCount);
  }
  if (!c2r.angleDeg.empty()) {
    std::vector<double> angles = c2r.angleDeg;
    double sum = 0.0;
    for (double a : angles) sum += a;
    m.normalAngleMeanDeg = sum / double(angles.size());
    // The nearest-rank 95th percentile.
    const std::size_t rank =
        std::min(angles.size() - 1, std::size_t(std::ceil(0.95 * double(angles.size()))) - 1);
    std::nth_element(angles.begin(), angles.begin() + rank, angles.end());
    m.normalAngleP95Deg = angles[rank];
  }
  const auto vertexHits = referenceIndex.closestAll(candidate.vertices.positions, o.threads,
                                                    o.progress, "vertex distances");
  m.vertexDistances.resize(vertexHits.size());
  for (std::size_t i = 0; i < vertexHits.size(); ++i) m.vertexDistances[i] = vertexHits[i].distance;
  return m;
}

pointcloud::PointCloud distanceCloud(const pointcloud::PointCloud& points,
                                     const std::vector<double>& distances, double colourMax) {
  if (distances.size() != points.size()) {
    throw InputError("distance cloud: " + std::to_string(distances.size()) + " distances for " +
                     std::to_string(points.size()) + " points");
  }
  pointcloud::PointCloud out;
  out.positions = points.positions;
  if (points.hasNormals()) out.normals = points.normals;
  if (!(colourMax > 0.0)) {
    colourMax = 0.0;
    for (double d : distances) colourMax = std::max(colourMax, d);
    if (!(colourMax > 0.0)) colourMax = 1.0;
  }
  pointcloud::ScalarField field;
  field.name = "distance";
  field.plyType = "float";
  field.values = distances;
  // CloudCompare's command line loads only PLY properties named scalar_* as scalar fields:
  // the same values under that name make the file open there with its distances.
  pointcloud::ScalarField forCloudCompare = field;
  forCloudCompare.name = "scalar_distance";
  out.scalars.push_back(std::move(field));
  out.scalars.push_back(std::move(forCloudCompare));
  out.colors.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    float rgb[3];
    rampColour(distances[i] / colourMax, rgb);
    out.colors[i] = Eigen::Vector3f(rgb[0], rgb[1], rgb[2]);
  }
  return out;
}

cv::Mat distanceHistogram(const std::vector<double>& distances, double maxValue, int bins,
                          int width, int height) {
  if (!(maxValue > 0.0)) {
    maxValue = 0.0;
    for (double d : distances) maxValue = std::max(maxValue, d);
    if (!(maxValue > 0.0)) maxValue = 1.0;
  }
  bins = std::max(1, bins);
  std::vector<std::size_t> counts(bins, 0);
  for (double d : distances) {
    const int b = std::clamp(int(d / maxValue * bins), 0, bins - 1);
    ++counts[b];
  }
  const std::size_t top = std::max<std::size_t>(1, *std::max_element(counts.begin(), counts.end()));
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 10, right = width - 10, bottom = height - 30, topY = 10;
  const double barWidth = double(right - left) / bins;
  for (int b = 0; b < bins; ++b) {
    const int x0 = left + int(b * barWidth), x1 = left + int((b + 1) * barWidth) - 1;
    const int y0 = bottom - int(double(counts[b]) / top * (bottom - topY));
    float rgb[3];
    rampColour((b + 0.5) / bins, rgb);
    cv::rectangle(image, cv::Point(x0, y0), cv::Point(std::max(x0, x1), bottom),
                  cv::Scalar(rgb[2] * 255, rgb[1] * 255, rgb[0] * 255), cv::FILLED);
  }
  cv::line(image, cv::Point(left, bottom), cv::Point(right, bottom), cv::Scalar(0, 0, 0));
  char label[64];
  std::snprintf(label, sizeof label, "%.3g", maxValue);
  cv::putText(image, "0", cv::Point(left, height - 10), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0));
  cv::putText(image, label, cv::Point(right - 60, height - 10), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0));
  std::snprintf(label, sizeof label, "%zu distances", distances.size());
  cv::putText(image, label, cv::Point(width / 2 - 50, height - 10), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0));
  return image;
}

}  // namespace pf::eval
