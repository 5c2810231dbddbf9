// Section 5.1 of Linsen (2001): information content of a point.

#include "pointcloud/information.h"

#include "pointcloud/progress.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdlib>
#include <sstream>

namespace pf::pointcloud {

namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

}  // namespace

InformationWeights parseInformationWeights(const std::string& text) {
  InformationWeights w{0, 0, 0, 0, 0};
  std::stringstream items(text);
  std::string item;
  int given = 0;
  while (std::getline(items, item, ',')) {
    item = trim(item);
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      throw InputError("--weights '" + text + "': '" + item + "' is not KEY=VALUE");
    const std::string key = trim(item.substr(0, eq));
    const std::string value = trim(item.substr(eq + 1));
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(v))
      throw InputError("--weights '" + text + "': value of '" + key + "' is not a number: '" +
                       value + "'");
    if (v < 0) throw InputError("--weights '" + text + "': weight '" + key + "' is negative");
    if (key == "d")
      w.d = v;
    else if (key == "p")
      w.p = v;
    else if (key == "c")
      w.c = v;
    else if (key == "u")
      w.u = v;
    else if (key == "colour" || key == "color")
      w.colour = v;
    else
      throw InputError("--weights '" + text + "': unknown key '" + key +
                       "' (expected d, p, c, u, colour)");
    ++given;
  }
  if (given == 0) return InformationWeights{};
  if (w.d + w.p + w.c + w.u + w.colour <= 0)
    throw InputError("--weights '" + text + "': all weights are zero");
  return w;
}

namespace {

// The ids 0..size-1: informationTermsOf over the neighbours as given.
struct AllOf {
  std::size_t n;
  std::size_t size() const { return n; }
  std::size_t operator[](std::size_t j) const { return j; }
};

}  // namespace

InformationTerms informationTerms(const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                                  const std::vector<Eigen::Vector3d>& neighbours,
                                  const std::vector<Eigen::Vector3d>& neighbourNormals,
                                  const Eigen::Vector3f* colour,
                                  const std::vector<Eigen::Vector3f>* neighbourColours) {
  return informationTermsOf(p, n, AllOf{neighbours.size()}, neighbours, neighbourNormals, colour,
                            neighbourColours);
}

Eigen::Vector3d leastSquaresNormal(const Eigen::Vector3d& centre,
                                   const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 2) {
    if (points.empty()) return Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d d = points[0] - centre;
    if (d.squaredNorm() == 0) return Eigen::Vector3d::UnitZ();
    return d.unitOrthogonal();
  }
  // Centred on `centre` (one of the points of the fit) so that nothing is lost far from the
  // origin; the plane passes through the mean of centre and points.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& q : points) mean += q - centre;
  mean /= double(points.size() + 1);
  Eigen::Matrix3d cov = mean * mean.transpose();  // the centre's own term
  for (const auto& q : points) {
    const Eigen::Vector3d d = (q - centre) - mean;
    cov.noalias() += d * d.transpose();
  }
  if (!cov.allFinite() || cov.trace() == 0) return Eigen::Vector3d::UnitZ();
  // Scaled to unit trace: computeDirect's closed form is well conditioned at any model size.
  cov /= cov.trace();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  Eigen::Vector3d n = eig.eigenvectors().col(0);
  const double len = n.norm();
  if (!(len > 0) || !n.allFinite()) return Eigen::Vector3d::UnitZ();
  return n / len;
}

}  // namespace pf::pointcloud
