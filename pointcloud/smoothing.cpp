#include "pointcloud/smoothing.h"

#include "pointcloud/knn.h"
#include "pointcloud/morton.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <utility>

namespace pf::pointcloud {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// A rhombus is skipped when an opposite vertex lies this close to the hinge line, relative to
// its distance from p: the plane of the triangle (and with it the flattening) is undefined
// there, and the near-zero area would only inject rounding noise.
constexpr double kCollinearSine = 1e-9;
// A ring polygon whose vector area is below this fraction of its squared size has no normal
// (collinear or coincident members): the same relative scale as kCollinearSine.
constexpr double kFlatPolygon = 1e-9;
// The least-squares problem is singular when sum_e c_{e,j}^2 (units: length^4) is this small
// relative to the fourth power of the ring's size; then the uniform weights are used.
constexpr double kSingularRelative = 1e-20;
// Points per parallel task: large enough to amortise scheduling, small enough for two cores
// to balance and for progress / cancellation to be seen well within a second.
constexpr std::size_t kGrain = 2048;

// The geometric weights on ring positions `rel` given relative to p (p at the origin, which
// keeps full precision far from the origin). Writes gamma[0..k) and returns the number of
// rhombi used, 0 when the problem is degenerate (gamma then untouched beyond zeroing).
//
// Boundary points (closed == false): the ring is open between its last and first member, so
// the first edge (p, q_1) has no q_0 and the last (p, q_k) no q_{k+1}. Only the edges with a
// complete rhombus, (p, q_2) .. (p, q_{k-1}), enter the least-squares problem. This keeps the
// defining property (a planar boundary neighbourhood is a fixed point) without inventing
// geometry beyond the gap; q_1 and q_k still get weights as opposite vertices.
int geometricWeights(const Eigen::Vector3d* rel, int k, bool closed, double* gamma) {
  std::fill(gamma, gamma + k, 0.0);
  if (k < 3) return 0;
  double sumCj2 = 0.0;
  double scale2 = 0.0;
  int used = 0;
  const int first = closed ? 0 : 1;
  const int last = closed ? k : k - 1;
  for (int m = first; m < last; ++m) {
    const int ii = (m + k - 1) % k;
    const int ll = (m + 1) % k;
    const Eigen::Vector3d& qi = rel[ii];
    const Eigen::Vector3d& qk = rel[m];
    const Eigen::Vector3d& ql = rel[ll];
    const double dJK = qk.norm();
    scale2 = std::max(scale2, dJK * dJK);
    if (!(dJK > 0.0) || !std::isfinite(dJK)) continue;
    const Eigen::Vector3d u = qk / dJK;
    // Flattening: j = p at the origin, the hinge along +x, i in the upper half plane and l
    // rotated about the hinge into the lower half plane (the side opposite i).
    const double xi = qi.dot(u);
    const double yi = (qi - xi * u).norm();
    const double xl = ql.dot(u);
    const double yl = -(ql - xl * u).norm();
    if (!(yi > kCollinearSine * qi.norm()) || !(-yl > kCollinearSine * ql.norm())) continue;
    // Signed areas, A_xyz = ((y - x) x (z - x)) / 2, with j = (0, 0), k = (dJK, 0).
    const double aIJK = 0.5 * yi * dJK;
    const double aLKJ = -0.5 * yl * dJK;
    const double aKIL = 0.5 * ((xi - dJK) * yl - yi * (xl - dJK));
    const double aJLI = 0.5 * (xl * yi - yl * xi);
    const double dIL = std::hypot(xi - xl, yi - yl);  // > 0: i and l lie on opposite sides
    const double f = dJK / dIL;
    const double ci = f * aLKJ;
    const double cj = -f * aKIL;
    const double ck = -f * aJLI;
    const double cl = f * aIJK;  // + sign: READING.md, Section 4 (the conversion printed -)
    // d/dp sum_e |c_j p + r_e|^2 = 0  =>  p* = -sum_e c_j r_e / sum_e c_j^2, and the weight of
    // ring member x is -sum_e c_{e,j} c_{e,x} / sum_e c_{e,j}^2.
    gamma[ii] -= cj * ci;
    gamma[m] -= cj * ck;
    gamma[ll] -= cj * cl;
    sumCj2 += cj * cj;
    ++used;
  }
  if (used == 0 || !std::isfinite(sumCj2) || !(sumCj2 > kSingularRelative * scale2 * scale2)) {
    std::fill(gamma, gamma + k, 0.0);
    return 0;
  }
  for (int x = 0; x < k; ++x) gamma[x] /= sumCj2;
  return used;
}

void requireFinite(const std::vector<Eigen::Vector3d>& positions) {
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (!positions[i].allFinite()) {
      std::ostringstream message;
      message << "smoothing: point " << i << " has non-finite coordinates (" << positions[i].x()
              << ", " << positions[i].y() << ", " << positions[i].z() << ")";
      throw InputError(message.str());
    }
  }
}

// What validate() cannot check without the cloud.
void checkOptions(const PointCloud& cloud, const SmoothingOptions& options) {
  if (!options.mask.empty() && options.mask.size() != cloud.size()) {
    throw InputError("smoothing: mask has " + std::to_string(options.mask.size()) +
                     " entries for " + std::to_string(cloud.size()) + " points");
  }
  requireFinite(cloud.positions);
}

// A factor as a user would write it (6 significant digits: 0.6307, not 0.630700).
std::string number(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

void checkNeighbourhoods(const PointCloud& cloud, const Neighbourhoods& nb) {
  const std::size_t n = cloud.size();
  if (nb.offsets.size() != n + 1 || nb.boundary.size() != n) {
    throw InputError("smoothing: neighbourhoods are for " + std::to_string(nb.size()) +
                     " points, the cloud has " + std::to_string(n));
  }
  if (nb.offsets.front() != 0 || nb.offsets.back() != nb.indices.size()) {
    throw InputError("smoothing: neighbourhood offsets do not span the index list");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (nb.offsets[i + 1] < nb.offsets[i]) {
      throw InputError("smoothing: neighbourhood offsets decrease at point " + std::to_string(i));
    }
  }
  for (std::size_t t = 0; t < nb.indices.size(); ++t) {
    if (nb.indices[t] >= n) {
      throw InputError("smoothing: neighbourhood entry " + std::to_string(t) + " is point " +
                       std::to_string(nb.indices[t]) + ", the cloud has " + std::to_string(n));
    }
  }
}

NeighbourhoodOptions neighbourhoodOptions(const SmoothingOptions& options) {
  NeighbourhoodOptions nbOptions = options.neighbourhood;
  nbOptions.threads = options.threads;
  nbOptions.progress = options.progress;
  return nbOptions;
}

// The unit normal of a ring for the geometric operator: the vector area of the ring polygon,
// sum_x (q_x - p) x (q_{x+1} - p) cyclically, whose value does not depend on p (the cross terms
// with p cancel around a closed polygon) but which is evaluated relative to p for precision far
// from the origin. An open ring is closed by its chord across the gap: on a plane the polygon
// still lies in the plane. Every input is a ring member, so the support stays within the ring.
// False when the polygon has no area relative to its size (collinear or coincident members).
bool ringNormal(const std::vector<Eigen::Vector3d>& in, const IndexRange& ring,
                const Eigen::Vector3d& p, Eigen::Vector3d& normal) {
  const std::size_t k = ring.size();
  if (k < 3) return false;
  Eigen::Vector3d area = Eigen::Vector3d::Zero();
  double scale2 = 0.0;
  Eigen::Vector3d previous = in[ring[k - 1]] - p;
  for (std::size_t x = 0; x < k; ++x) {
    const Eigen::Vector3d current = in[ring[x]] - p;
    area += previous.cross(current);
    scale2 = std::max(scale2, current.squaredNorm());
    previous = current;
  }
  const double length = area.norm();
  if (!std::isfinite(length) || !(length > kFlatPolygon * scale2)) return false;
  normal = area / length;
  return true;
}

// The per-point weights of one operator, flat like the rings (gamma[offsets[i] + x] belongs to
// ring member x of point i), and the step scale of each point.
struct StepWeights {
  std::vector<double> gamma;
  std::vector<double> scale;  // 0 = the point does not move
  // Geometric: the normal of each boundary point's ring at the positions where its rings were
  // built (zero when it has none), fixed until they are rebuilt (see stepGeometric).
  std::vector<Eigen::Vector3d> boundaryNormal;
};

// Computes the weights of every point the mask lets move from `positions`. Each point reads
// only `positions` and writes only its own entries, so neither order nor thread count can
// change a bit.
void computeWeights(const std::vector<Eigen::Vector3d>& positions, const Neighbourhoods& nb,
                    const SmoothingOptions& options, StepWeights& weights,
                    std::vector<std::uint8_t>& fellBack) {
  const std::size_t n = positions.size();
  const bool geometric =
      options.op == SmoothingOperator::Linsen || options.op == SmoothingOperator::Geometric;
  const bool fixBoundary = options.boundary == BoundaryPolicy::Fixed;
  weights.gamma.resize(nb.indices.size());
  weights.scale.resize(n);
  // The boundary normals only when the rings are new (run() clears them then), not at every
  // update of the weights (updateWeights), which would let them feed back again.
  const bool normals =
      options.op == SmoothingOperator::Geometric && weights.boundaryNormal.size() != n;
  if (normals) weights.boundaryNormal.assign(n, Eigen::Vector3d::Zero());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      std::vector<Eigen::Vector3d> rel;
                      for (std::size_t i = range.begin(); i != range.end(); ++i) {
                        const IndexRange ring = nb.ring(i);
                        double* gamma = weights.gamma.data() + nb.offsets[i];
                        const int k = static_cast<int>(ring.size());
                        const bool moves = (options.mask.empty() || options.mask[i]) && k > 0 &&
                                           !(fixBoundary && nb.isBoundary(i));
                        weights.scale[i] = moves ? 1.0 : 0.0;
                        if (!moves) continue;
                        if (normals && nb.isBoundary(i)) {
                          Eigen::Vector3d normal;
                          if (ringNormal(positions, ring, positions[i], normal))
                            weights.boundaryNormal[i] = normal;
                        }
                        if (geometric) {
                          rel.resize(k);
                          for (int x = 0; x < k; ++x) rel[x] = positions[ring[x]] - positions[i];
                          if (geometricWeights(rel.data(), k, !nb.isBoundary(i), gamma) > 0) {
                            if (options.normaliseSteps) {
                              // Taubin's lambda|mu analysis assumes the spectrum of I - W within
                              // [0, 2], as for convex weights. The geometric weights take both
                              // signs (on a square lattice ring of eight they are +1/2 and -1/4,
                              // sum |gamma| = 3, and the symbol of I - W reaches 4), so the mu step
                              // would amplify the highest frequencies. Scaling the point's step by
                              // 2 / (1 + sum |gamma|) keeps its Gershgorin disc within Re <= 2; the
                              // fixed points (planes) are unchanged and convex weights (a regular
                              // ring: the uniform Laplacian) are not scaled.
                              double radius = 0.0;
                              for (int x = 0; x < k; ++x) radius += std::abs(gamma[x]);
                              weights.scale[i] = 1.0 / std::max(1.0, 0.5 * (1.0 + radius));
                            }
                            continue;
                          }
                          fellBack[i] = 1;
                        }
                        std::fill(gamma, gamma + k, 1.0 / double(k));
                      }
                    });
}

// One Jacobi step: out[i] = in[i] + factor * scale_i * (p*_i - in[i]), with
// p*_i - in[i] = sum_x gamma_x (q_x - in[i]) (equal because sum_x gamma_x = 1, and exact far
// from the origin). Each point reads only `in`.
void step(const std::vector<Eigen::Vector3d>& in, std::vector<Eigen::Vector3d>& out,
          const Neighbourhoods& nb, const StepWeights& weights, double factor,
          ProgressCounter& counter) {
  const std::size_t n = in.size();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i) {
                        if (weights.scale[i] == 0.0) {
                          out[i] = in[i];
                          continue;
                        }
                        const IndexRange ring = nb.ring(i);
                        const double* gamma = weights.gamma.data() + nb.offsets[i];
                        const Eigen::Vector3d p = in[i];
                        Eigen::Vector3d delta = Eigen::Vector3d::Zero();
                        for (std::size_t x = 0; x < ring.size(); ++x) {
                          delta += gamma[x] * (in[ring[x]] - p);
                        }
                        out[i] = p + (factor * weights.scale[i]) * delta;
                      }
                      counter.add(range.size());
                    });
}

// One Jacobi step of the geometric operator: out[i] = in[i] + factor * delta with
// delta = n n^T u + scale_i (I - n n^T) g, u = mean_x (q_x - p) the uniform Laplacian and
// g = sum_x gamma_x (q_x - p) the paper's operator. The normal comes from `in`, so the step
// reads only `in`, like step(). Rings without a normal take step()'s step with the paper's
// operator alone (which itself falls back to the uniform weights on rings without area).
// Boundary points use the normal of their ring where the rings were built, not the current one:
// there the centroid lies half a spacing inside, so n.(c - p) multiplies any tilt of n by that
// lever arm, and the normal of a thin open ring tilts with every rounding error of its
// members; recomputed each step this fed back and grew 10x per iteration on a tilted irregular
// plane (1e-15 to 4e-4 in 10 iterations). Fixed, it cannot feed back. A closed ring surrounds
// p (small lever arm) and its polygon is well conditioned, so it follows the current shape.
void stepGeometric(const std::vector<Eigen::Vector3d>& in, std::vector<Eigen::Vector3d>& out,
                   const Neighbourhoods& nb, const StepWeights& weights, double factor,
                   ProgressCounter& counter) {
  const std::size_t n = in.size();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i) {
                        if (weights.scale[i] == 0.0) {
                          out[i] = in[i];
                          continue;
                        }
                        const IndexRange ring = nb.ring(i);
                        const double* gamma = weights.gamma.data() + nb.offsets[i];
                        const Eigen::Vector3d p = in[i];
                        Eigen::Vector3d uniform = Eigen::Vector3d::Zero();
                        Eigen::Vector3d paper = Eigen::Vector3d::Zero();
                        for (std::size_t x = 0; x < ring.size(); ++x) {
                          const Eigen::Vector3d d = in[ring[x]] - p;
                          uniform += d;
                          paper += gamma[x] * d;
                        }
                        uniform /= double(ring.size());
                        Eigen::Vector3d normal = weights.boundaryNormal[i];
                        const bool hasNormal = nb.isBoundary(i) ? normal.squaredNorm() > 0.0
                                                                : ringNormal(in, ring, p, normal);
                        if (!hasNormal) {
                          out[i] = p + (factor * weights.scale[i]) * paper;
                          continue;
                        }
                        const Eigen::Vector3d tangential = paper - normal.dot(paper) * normal;
                        const Eigen::Vector3d delta =
                            normal.dot(uniform) * normal + weights.scale[i] * tangential;
                        out[i] = p + factor * delta;
                      }
                      counter.add(range.size());
                    });
}

// The steps run on the points in Morton order: a step gathers every point's ring from the
// previous positions, and in the caller's order (e.g. area-sampled points, or scans stuck
// together) ring members lie anywhere in memory. Measured with bench/smoothing at 10^6 points,
// k = 16, 20 steps: 1.58 s in the caller's order (a sixth of the whole run, as much as the
// kNN searches), 0.46 s in Morton order. Each point's arithmetic (its ring order, weights and
// step) is the same in either layout, so the result is bit-identical; the rings themselves
// are the caller-order ones (kNN ties broken by the caller's indices), delivered by slot
// (computeNeighbourhoodsBySlot) or renamed here (given rings, rebuilds).
struct MortonLayout {
  std::vector<std::uint32_t> order;  // slot -> caller's index
  std::vector<std::uint32_t> slot;   // caller's index -> slot

  explicit MortonLayout(std::vector<std::uint32_t> mortonOrder)
      : order(std::move(mortonOrder)), slot(order.size()) {
    for (std::size_t s = 0; s < order.size(); ++s) slot[order[s]] = std::uint32_t(s);
  }

  template <class T>
  std::vector<T> toSlots(const std::vector<T>& byIndex) const {
    std::vector<T> out(order.size());
    for (std::size_t s = 0; s < order.size(); ++s) out[s] = byIndex[order[s]];
    return out;
  }
  template <class T>
  std::vector<T> toIndices(const std::vector<T>& bySlot) const {
    std::vector<T> out(order.size());
    for (std::size_t s = 0; s < order.size(); ++s) out[order[s]] = bySlot[s];
    return out;
  }
  // The rings (offsets, members, boundary flags) by slot, members named by slot; no normals.
  Neighbourhoods toSlots(const Neighbourhoods& nb) const {
    const std::size_t n = order.size();
    Neighbourhoods out;
    out.offsets.resize(n + 1);
    out.offsets[0] = 0;
    for (std::size_t s = 0; s < n; ++s)
      out.offsets[s + 1] = out.offsets[s] + (nb.offsets[order[s] + 1] - nb.offsets[order[s]]);
    out.indices.resize(nb.indices.size());
    out.boundary.resize(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                        for (std::size_t s = range.begin(); s != range.end(); ++s) {
                          const IndexRange ring = nb.ring(order[s]);
                          std::uint32_t* members = out.indices.data() + out.offsets[s];
                          for (std::size_t x = 0; x < ring.size(); ++x) members[x] = slot[ring[x]];
                          out.boundary[s] = nb.boundary[order[s]];
                        }
                      });
    return out;
  }
};

SmoothingResult run(const PointCloud& cloud, const Neighbourhoods* given,
                    const SmoothingOptions& options) {
  const auto runStart = Clock::now();
  checkOptions(cloud, options);
  const std::size_t n = cloud.size();
  const std::size_t kMin = static_cast<std::size_t>(std::max(options.neighbourhood.k, 0)) + 1;
  if (!given && n < kMin) {
    throw InputError("smoothing: k = " + std::to_string(options.neighbourhood.k) +
                     " needs at least " + std::to_string(kMin) + " points, the cloud has " +
                     std::to_string(n));
  }
  if (given) checkNeighbourhoods(cloud, *given);

  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  const NeighbourhoodOptions nbOptions = neighbourhoodOptions(options);

  SmoothingResult result;
  Neighbourhoods own;    // in the caller's order
  Neighbourhoods rings;  // by slot
  auto rebuild = [&](const std::vector<Eigen::Vector3d>& positions) {
    const auto start = Clock::now();
    own = computeNeighbourhoods(positions, nbOptions);
    ++result.neighbourhoodBuilds;
    result.secondsNeighbourhoods += secondsSince(start);
  };
  // The first rings come by slot from an index whose Morton order is the layout's.
  std::vector<std::uint32_t> order;
  if (given) {
    order = arena.execute([&] { return mortonOrder(cloud.positions, options.threads); });
  } else {
    const auto start = Clock::now();
    const KnnIndex index(cloud.positions, options.threads);
    rings = computeNeighbourhoodsBySlot(index, cloud.positions, nbOptions);
    order = index.order();
    ++result.neighbourhoodBuilds;
    result.secondsNeighbourhoods += secondsSince(start);
  }
  const MortonLayout layout(std::move(order));
  if (given) rings = arena.execute([&] { return layout.toSlots(*given); });
  SmoothingOptions slotOptions = options;  // the mask by slot
  if (!options.mask.empty()) slotOptions.mask = layout.toSlots(options.mask);

  std::vector<Eigen::Vector3d> current = layout.toSlots(cloud.positions);
  std::vector<Eigen::Vector3d> next(n);
  std::vector<std::uint8_t> fellBack(n, 0);  // by slot
  StepWeights weights;
  const bool twoSteps = options.op != SmoothingOperator::Laplace;
  const auto stepWith = options.op == SmoothingOperator::Geometric ? stepGeometric : step;
  const std::size_t steps = std::size_t(options.iterations) * (twoSteps ? 2 : 1);
  {
    ProgressCounter counter(options.progress, "smoothing", steps * n);
    for (int it = 0; it < options.iterations; ++it) {
      const bool rebuilt = it == 0 || (options.rebuildEvery > 0 && it % options.rebuildEvery == 0);
      if (it > 0 && rebuilt) {
        rebuild(layout.toIndices(current));
        rings = arena.execute([&] { return layout.toSlots(own); });
        own = {};
      }
      arena.execute([&] {
        if (rebuilt) weights.boundaryNormal.clear();
        if (rebuilt || options.updateWeights)
          computeWeights(current, rings, slotOptions, weights, fellBack);
        stepWith(current, next, rings, weights, options.lambda, counter);
        current.swap(next);
        if (twoSteps) {
          if (options.updateWeights) computeWeights(current, rings, slotOptions, weights, fellBack);
          stepWith(current, next, rings, weights, options.mu, counter);
          current.swap(next);
        }
      });
      ++result.iterations;
    }
    counter.finish();
  }
  rings = {};
  next = {};
  weights = {};

  result.cloud = cloud;
  result.cloud.positions = layout.toIndices(current);
  current = {};
  const std::vector<Eigen::Vector3d>& smoothed = result.cloud.positions;
  result.cloud.normals.clear();
  if (cloud.hasNormals() && options.updateNormals && n >= kMin) {
    // The plane normals of the smoothed positions carry no orientation; the input normal of
    // the same point does, and smoothing moves a point far less than it turns its surface.
    rebuild(smoothed);
    result.cloud.normals = cloud.normals;
    for (std::size_t i = 0; i < n; ++i) {
      if (!options.mask.empty() && !options.mask[i]) continue;
      Eigen::Vector3f normal = own.planeNormals[i];
      if (!normal.allFinite() || normal.squaredNorm() == 0.0f) continue;
      if (normal.dot(cloud.normals[i]) < 0.0f) normal = -normal;
      result.cloud.normals[i] = normal;
    }
  }

  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!options.mask.empty() && !options.mask[i]) continue;
    const double d = (smoothed[i] - cloud.positions[i]).norm();
    sum += d;
    result.maxDisplacement = std::max(result.maxDisplacement, d);
    ++result.smoothedPoints;
  }
  for (std::size_t s = 0; s < n; ++s)  // a count: its order does not matter
    if (slotOptions.mask.empty() || slotOptions.mask[s]) result.fallbacks += fellBack[s];
  result.meanDisplacement = result.smoothedPoints ? sum / double(result.smoothedPoints) : 0.0;
  result.secondsSmoothing = secondsSince(runStart) - result.secondsNeighbourhoods;
  return result;
}

}  // namespace

void validate(const SmoothingOptions& options) {
  // The names are the words shared by the command line (--iterations, --lambda, --mu,
  // --rebuild-every) and the Python module (iterations, lambda_, mu, rebuild_every).
  validate(options.neighbourhood);
  if (options.iterations < 0)
    throw InputError("iterations = " + std::to_string(options.iterations) + ": must be >= 0");
  if (!std::isfinite(options.lambda) || !(options.lambda > 0.0))
    throw InputError("lambda = " + number(options.lambda) + ": must be a finite number > 0");
  if (!std::isfinite(options.mu))
    throw InputError("mu = " + number(options.mu) + ": must be finite");
  if (options.rebuildEvery < 0)
    throw InputError("rebuild every = " + std::to_string(options.rebuildEvery) +
                     ": must be >= 0 (0 = once at the start)");
}

RingWeights linsenWeights(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& ring,
                          bool closed) {
  RingWeights weights;
  const int k = static_cast<int>(ring.size());
  weights.gamma.assign(ring.size(), 0.0);
  if (k == 0) {
    weights.fallback = true;
    return weights;
  }
  std::vector<Eigen::Vector3d> rel(ring.size());
  for (int x = 0; x < k; ++x) rel[x] = ring[x] - p;
  weights.edgesUsed = geometricWeights(rel.data(), k, closed, weights.gamma.data());
  if (weights.edgesUsed == 0) {
    weights.fallback = true;
    std::fill(weights.gamma.begin(), weights.gamma.end(), 1.0 / double(k));
  }
  return weights;
}

Eigen::Vector3d linsenPoint(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& ring,
                            bool closed) {
  const RingWeights weights = linsenWeights(p, ring, closed);
  Eigen::Vector3d delta = Eigen::Vector3d::Zero();
  for (std::size_t x = 0; x < ring.size(); ++x) delta += weights.gamma[x] * (ring[x] - p);
  return p + delta;
}

SmoothingResult smoothPointCloud(const PointCloud& cloud, const SmoothingOptions& options) {
  validate(options);  // first, as the CLI and the Python module do before reading their input
  if (cloud.empty()) throw InputError("smoothing: the cloud has no points");
  return run(cloud, nullptr, options);
}

SmoothingResult smoothPointCloud(const PointCloud& cloud, const Neighbourhoods& neighbourhoods,
                                 const SmoothingOptions& options) {
  validate(options);
  return run(cloud, &neighbourhoods, options);
}

}  // namespace pf::pointcloud
