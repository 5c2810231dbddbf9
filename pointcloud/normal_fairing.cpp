// Fairing along the normals with fixed points: a discrete thin-plate energy minimised by CGLS.

#include "pointcloud/normal_fairing.h"

#include "pointcloud/knn.h"
#include "pointcloud/parallel.h"
#include "pointcloud/progress.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <string>

namespace pf::pointcloud {

namespace {

// The normal of the least-squares plane of p[i] and its neighbours, centred on p[i] so that
// nothing is lost far from the origin.
Eigen::Vector3d planeNormal(const std::vector<Eigen::Vector3d>& p, std::size_t i,
                            const KnnGraph& g) {
  const std::uint32_t* nb = g.indices.data() + i * std::size_t(g.k);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int x = 0; x < g.k; ++x) mean += p[nb[x]] - p[i];
  mean /= double(g.k + 1);
  Eigen::Matrix3d cov = mean * mean.transpose();
  for (int x = 0; x < g.k; ++x) {
    const Eigen::Vector3d d = (p[nb[x]] - p[i]) - mean;
    cov.noalias() += d * d.transpose();
  }
  if (!cov.allFinite() || cov.trace() == 0) return Eigen::Vector3d::UnitZ();
  cov /= cov.trace();  // computeDirect's closed form is well conditioned at unit trace
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  const Eigen::Vector3d n = eig.eigenvectors().col(0);
  const double len = n.norm();
  if (!(len > 0) || !n.allFinite()) return Eigen::Vector3d::UnitZ();
  return n / len;
}

// The Laplacian's weights of point i over its neighbours: closest to uniform (1/k) among those
// that sum to 1 and reproduce linear functions in the tangent plane of `normal`
// (sum w_j (p_j - p_i) has no tangential part). The uniform weights of an irregular sampling
// leave a tangential drift of a third of a spacing, which the normals' tilt (a tenth of a
// radian on facets' edges or under noise) turns into a normal Laplacian of about the size of
// the kinks removed: on a noisy plane (5000 points, noise 0.07 spacings, every tenth point
// fixed on the plane) uniform weights left 0.42 of the noise, these 0.007. On a boundary the
// reproducing weights extrapolate (some negative, down to about -1 on that plane's edges, where
// falling back to uniform weights left 0.06 of the noise); only collinear neighbours or weights
// below kMostNegativeWeight (i far outside its neighbours) get the uniform ones.
constexpr double kMostNegativeWeight = -2.0;

void laplacianWeights(const std::vector<Eigen::Vector3d>& p, std::size_t i,
                      const Eigen::Vector3d& normal, const KnnGraph& g, float* w) {
  const int k = g.k;
  const std::uint32_t* nb = g.indices.data() + i * std::size_t(k);
  const Eigen::Vector3d e1 = normal.unitOrthogonal(), e2 = normal.cross(e1);
  Eigen::Matrix3d mm = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double scale = 0;
  for (int x = 0; x < k; ++x) scale = std::max(scale, (p[nb[x]] - p[i]).norm());
  for (int x = 0; x < k; ++x) {
    const Eigen::Vector3d d = p[nb[x]] - p[i];
    const Eigen::Vector3d a(1.0, d.dot(e1) / scale, d.dot(e2) / scale);
    mm.noalias() += a * a.transpose();
    mean += a / double(k);
  }
  bool uniform = !(scale > 0);
  if (!uniform) {
    // M M^T lambda = (1, 0, 0) - M 1/k, and w = 1/k + M^T lambda.
    const Eigen::Vector3d rhs(0.0, -mean.y(), -mean.z());
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(mm);
    const Eigen::Vector3d lambda = ldlt.solve(rhs);
    uniform = ldlt.info() != Eigen::Success || !lambda.allFinite() || ldlt.rcond() < 1e-6;
    for (int x = 0; x < k && !uniform; ++x) {
      const Eigen::Vector3d d = p[nb[x]] - p[i];
      const double wx = 1.0 / double(k) + lambda.x() + lambda.y() * d.dot(e1) / scale +
                        lambda.z() * d.dot(e2) / scale;
      uniform = wx < kMostNegativeWeight;
      w[x] = float(wx);
    }
  }
  if (uniform)
    for (int x = 0; x < k; ++x) w[x] = float(1.0 / double(k));
}

// Serial, so that the result does not depend on the thread count.
double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

// A sparse matrix by rows: row r holds (column[e], value[e]) for e in [start[r], start[r + 1]).
struct SparseRows {
  std::vector<std::size_t> start = {0};
  std::vector<std::uint32_t> column;
  std::vector<float> value;

  // y = this * x, in parallel over rows.
  void multiply(const std::vector<double>& x, std::vector<double>& y, int threads) const {
    y.resize(start.size() - 1);
    parallelForRanges(y.size(), threads, 4096, [&](std::size_t begin, std::size_t end) {
      for (std::size_t r = begin; r != end; ++r) {
        double s = 0;
        for (std::size_t e = start[r]; e != start[r + 1]; ++e) s += double(value[e]) * x[column[e]];
        y[r] = s;
      }
    });
  }

  SparseRows transposed(std::size_t columns) const {
    SparseRows t;
    t.start.assign(columns + 1, 0);
    for (std::uint32_t c : column) ++t.start[c + 1];
    for (std::size_t c = 0; c < columns; ++c) t.start[c + 1] += t.start[c];
    t.column.resize(column.size());
    t.value.resize(value.size());
    std::vector<std::size_t> fill(t.start.begin(), t.start.end() - 1);
    for (std::size_t r = 0; r + 1 < start.size(); ++r)
      for (std::size_t e = start[r]; e != start[r + 1]; ++e) {
        const std::size_t at = fill[column[e]]++;
        t.column[at] = std::uint32_t(r);
        t.value[at] = value[e];
      }
    return t;
  }
};

}  // namespace

NormalFairingResult fairAlongNormals(std::vector<Eigen::Vector3d>& positions,
                                     const std::vector<std::uint8_t>& movable,
                                     const NormalFairingOptions& options) {
  if (movable.size() != positions.size())
    throw InputError("normal fairing: " + std::to_string(movable.size()) + " movable flags for " +
                     std::to_string(positions.size()) + " points");
  NormalFairingResult result;
  const std::size_t n = positions.size();
  for (std::uint8_t m : movable) result.movable += m ? 1 : 0;
  if (n < 3 || result.movable == 0 || options.neighbours < 1) return result;
  const int threads = options.threads;

  // Everything below runs in the kd-tree's Morton order (points near in space near in memory),
  // slot s holding point order[s]: at 10^6 points the loops over neighbours in the caller's
  // order (spectrum.cpp gives them by level) waited on memory.
  std::vector<std::uint32_t> order;
  std::vector<Eigen::Vector3d> pts(n);
  std::vector<std::uint8_t> mov(n);
  KnnGraph g;
  {
    const KnnIndex index(positions, threads);
    const KnnGraph byPoint =
        index.allNearest(std::min<int>(options.neighbours, int(n) - 1), {threads, {}});
    order = index.order();
    std::vector<std::uint32_t> slot(n);
    for (std::size_t x = 0; x < n; ++x) slot[order[x]] = std::uint32_t(x);
    g.k = byPoint.k;
    g.indices.resize(byPoint.indices.size());
    const std::size_t kk = std::size_t(g.k);
    parallelFor(n, threads, [&](std::size_t x) {
      const std::size_t i = order[x];
      pts[x] = positions[i];
      mov[x] = movable[i];
      for (std::size_t y = 0; y < kk; ++y)
        g.indices[x * kk + y] = slot[byPoint.indices[i * kk + y]];
    });
  }
  const int k = g.k;
  std::vector<std::int64_t> freeIndex(n, -1);  // column of each movable point
  for (std::size_t i = 0, f = 0; i < n; ++i)
    if (mov[i]) freeIndex[i] = std::int64_t(f++);
  std::vector<Eigen::Vector3d> normals(n);
  std::vector<float> weights(n * std::size_t(k));
  parallelFor(n, threads, [&](std::size_t i) {
    normals[i] = planeNormal(pts, i, g);
    laplacianWeights(pts, i, normals[i], g, weights.data() + i * std::size_t(k));
  });

  // The rows: the points whose Laplacian involves a movable point (the others are constant).
  // Row i in the offsets t of the movable points, with the weights w_ij (sum 1):
  // n_i . (sum_j w_ij (p_j + t_j n_j) - p_i - t_i n_i) = c_i + sum_j w_ij (n_i . n_j) t_j - t_i.
  std::vector<std::uint32_t> rows;
  for (std::size_t i = 0; i < n; ++i) {
    bool involved = mov[i] != 0;
    for (int x = 0; x < k && !involved; ++x) involved = mov[g.indices[i * k + x]] != 0;
    if (involved) rows.push_back(std::uint32_t(i));
  }
  SparseRows b;
  b.start.assign(rows.size() + 1, 0);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    std::size_t count = mov[rows[r]] ? 1 : 0;
    for (int x = 0; x < k; ++x) count += mov[g.indices[rows[r] * std::size_t(k) + x]] ? 1 : 0;
    b.start[r + 1] = b.start[r] + count;
  }
  b.column.resize(b.start.back());
  b.value.resize(b.start.back());
  std::vector<double> c(rows.size());
  parallelFor(rows.size(), threads, [&](std::size_t r) {
    const std::size_t i = rows[r];
    const std::uint32_t* nb = g.indices.data() + i * std::size_t(k);
    std::size_t e = b.start[r];
    if (mov[i]) {
      b.column[e] = std::uint32_t(freeIndex[i]);
      b.value[e++] = -1.0f;
    }
    const float* w = weights.data() + i * std::size_t(k);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int x = 0; x < k; ++x) {
      const std::uint32_t j = nb[x];
      mean += double(w[x]) * (pts[j] - pts[i]);
      if (!mov[j]) continue;
      b.column[e] = std::uint32_t(freeIndex[j]);
      b.value[e++] = float(double(w[x]) * normals[i].dot(normals[j]));
    }
    c[r] = normals[i].dot(mean);
  });
  const SparseRows bt = b.transposed(result.movable);

  // CGLS for min |B t + c|^2 from t = 0: the residual q = -(B t + c).
  std::vector<double> t(result.movable, 0.0), residual(rows.size()), s, p, q;
  for (std::size_t r = 0; r < rows.size(); ++r) residual[r] = -c[r];
  result.energyBefore = dot(residual, residual);
  bt.multiply(residual, s, threads);
  p = s;
  double gamma = dot(s, s);
  const double stop = options.tolerance * options.tolerance * gamma;
  while (result.iterations < options.maxIterations && gamma > stop && gamma > 0) {
    b.multiply(p, q, threads);
    const double qq = dot(q, q);
    if (!(qq > 0)) break;
    const double alpha = gamma / qq;
    for (std::size_t f = 0; f < t.size(); ++f) t[f] += alpha * p[f];
    for (std::size_t r = 0; r < residual.size(); ++r) residual[r] -= alpha * q[r];
    bt.multiply(residual, s, threads);
    const double next = dot(s, s);
    const double beta = next / gamma;
    for (std::size_t f = 0; f < p.size(); ++f) p[f] = s[f] + beta * p[f];
    gamma = next;
    ++result.iterations;
  }
  result.energyAfter = dot(residual, residual);
  for (std::size_t i = 0; i < n; ++i)
    if (mov[i]) positions[order[i]] += t[std::size_t(freeIndex[i])] * normals[i];
  return result;
}

}  // namespace pf::pointcloud
