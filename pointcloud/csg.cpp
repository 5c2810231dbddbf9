// Section 6.3 of Linsen (2001): CSG of closed point clouds. The set operations: both clouds'
// rings and closedness, their fans, the inside/outside of each against the other
// (pointcloud/inside_outside.h), and the points each operation keeps.

#include "pointcloud/csg.h"

#include "pointcloud/inside_outside.h"
#include "pointcloud/knn.h"
#include "pointcloud/morton.h"
#include "pointcloud/neighbourhood.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_invoke.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <sstream>

namespace pf::pointcloud {

namespace {

double secondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

void checkOptions(const CsgOptions& o) {
  if (o.k < 3) throw InputError("csg: k = " + std::to_string(o.k) + " must be at least 3");
  if (o.rays < 1 || o.rays % 2 == 0)
    throw InputError("csg: rays = " + std::to_string(o.rays) + " must be odd and positive");
  if (!(o.maxBoundaryFraction >= 0 && o.maxBoundaryFraction <= 1))
    throw InputError("csg: maxBoundaryFraction must be in [0, 1]");
}

InsideOutsideOptions voteOptions(const CsgOptions& o) {
  InsideOutsideOptions v;
  v.rays = o.rays;
  v.seed = o.seed;
  v.everyEdge = o.everyEdge;
  return v;
}

// The rings of `points` (over a kNN index of their own).
Neighbourhoods neighbourhoodsOf(const std::vector<Eigen::Vector3d>& points, const CsgOptions& o) {
  if (points.size() < 3) {  // no fan: every point alone
    Neighbourhoods nb;
    nb.offsets.assign(points.size() + 1, 0);
    nb.boundary.assign(points.size(), 1);
    nb.planeNormals.assign(points.size(), Eigen::Vector3f::UnitZ());
    return nb;
  }
  NeighbourhoodOptions no;
  no.k = o.k;
  no.maxAngle = o.maxAngle;
  no.threads = o.threads;
  return computeNeighbourhoods(KnnIndex(points, o.threads), points, no);
}

// Per point, 1 where it lies on an open rim: its ring does not close (a boundary point of
// Section 3) and every member of its ring lies within 30 degrees of its plane. Why the second
// condition: at the fold of a thin part (an ear, a horn, the tip of a tail) the nearest points
// include the part's other side, a thickness below; projected into the plane it falls on the
// same side as the near one, so the ring has a gap there although the surface goes on. Those
// points are not a rim: counted as one, samples of 7 of CGAL's 55 closed demo meshes (cow,
// camel, elk, hand, man, cheese, mpi_triang; 300,000 points each) had runs of 16-84 boundary
// points and were refused as open. On a real rim the ring's members follow the surface, whose
// bend over a ring is far below 30 degrees.
std::vector<std::uint8_t> rimPoints(const Neighbourhoods& nb,
                                    const std::vector<Eigen::Vector3d>& positions) {
  const double sin30 = 0.5;
  std::vector<std::uint8_t> rim(nb.size(), 0);
  for (std::size_t i = 0; i < nb.size(); ++i) {
    if (!nb.isBoundary(i)) continue;
    const Eigen::Vector3d n = nb.planeNormals[i].cast<double>();
    bool folded = false;
    for (std::uint32_t j : nb.ring(i)) {
      const Eigen::Vector3d d = positions[j] - positions[i];
      folded = folded || std::abs(d.dot(n)) > sin30 * d.norm();
    }
    rim[i] = folded ? 0 : 1;
  }
  return rim;
}

// The largest set of rim points connected through their rings.
std::size_t largestRun(const Neighbourhoods& nb, const std::vector<std::uint8_t>& rim) {
  const std::size_t n = nb.size();
  std::vector<std::uint8_t> seen(n, 0);
  std::vector<std::uint32_t> stack;
  std::size_t largest = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!rim[i] || seen[i]) continue;
    std::size_t size = 0;
    seen[i] = 1;
    stack.assign(1, std::uint32_t(i));
    while (!stack.empty()) {
      const std::uint32_t x = stack.back();
      stack.pop_back();
      ++size;
      for (std::uint32_t j : nb.ring(x))
        if (rim[j] && !seen[j]) seen[j] = 1, stack.push_back(j);
    }
    largest = std::max(largest, size);
  }
  return largest;
}

// The closedness check; returns the warning (empty when closed), throws without allowOpen.
std::string checkClosed(const std::string& name, std::size_t boundary, std::size_t run,
                        std::size_t n, const CsgOptions& o) {
  const bool many = double(boundary) > o.maxBoundaryFraction * double(n);
  const bool rim = n >= 3 && run >= o.maxBoundaryRun;
  if (n == 0 || (!many && !rim)) return {};
  std::ostringstream msg;
  msg.precision(3);
  msg << name << ": " << boundary << " of " << n << " points (" << 100.0 * double(boundary) / n
      << " %) are boundary points";
  if (many) msg << ", more than " << 100.0 * o.maxBoundaryFraction << " %";
  if (rim) msg << ", " << run << " of them in one connected run (a rim)";
  msg << ": the cloud is not closed, and CSG needs closed surfaces";
  if (!o.allowOpen)
    throw InputError(msg.str() + " (to take it anyway: --allow-open, CsgOptions::allowOpen)");
  return msg.str() + " (taken anyway: inside/outside may be wrong)";
}

// The points' inside/outside of `surface` by the chosen classifier.
InsideOutside classify(const std::vector<Eigen::Vector3d>& points, const Neighbourhoods& nb,
                       const FanSurface& surface, const CsgOptions& o) {
  if (o.classifier == CsgClassifier::Tree)
    return classifyAlongSection3Tree(points, nb, surface, voteOptions(o));
  return classifyInsideOutside(points, nb, surface, voteOptions(o));
}

template <typename F>
auto inArena(int threads, F&& work) {
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  return arena.execute(std::forward<F>(work));
}

// A and B's kept points, attributes kept where both clouds have them.
PointCloud mergeKept(const PointCloud& a, const std::vector<bool>& keepA, const PointCloud& b,
                     const std::vector<bool>& keepB, bool flipB) {
  PointCloud pa = selectPoints(a, keepA), pb = selectPoints(b, keepB);
  PointCloud out;
  out.positions = std::move(pa.positions);
  out.positions.insert(out.positions.end(), pb.positions.begin(), pb.positions.end());
  const bool normals = a.hasNormals() && b.hasNormals();
  const bool colors = a.hasColors() && b.hasColors();
  if (normals) {
    out.normals = std::move(pa.normals);
    for (const auto& nrm : pb.normals) out.normals.push_back(flipB ? Eigen::Vector3f(-nrm) : nrm);
  }
  if (colors) {
    out.colors = std::move(pa.colors);
    out.colors.insert(out.colors.end(), pb.colors.begin(), pb.colors.end());
  }
  for (const ScalarField& fa : pa.scalars) {
    const ScalarField* fb = pb.scalar(fa.name);
    if (!fb || fb->plyType != fa.plyType) continue;
    ScalarField f = fa;
    f.values.insert(f.values.end(), fb->values.begin(), fb->values.end());
    out.scalars.push_back(std::move(f));
  }
  return out;
}

// A cloud's positions in Morton order, and that order (slot -> caller index). CSG runs on
// these copies: the rings, fans, tree walks and grids all look at neighbours, and in the
// caller's order (random, say) every such look missed the cache: 500,000 random sphere points
// each took 6.6 s in the caller's order, against 5.1 s in near-Morton order.
struct MortonCopy {
  std::vector<std::uint32_t> order;
  std::vector<Eigen::Vector3d> positions;
};

MortonCopy inMortonOrder(const std::vector<Eigen::Vector3d>& points, int threads) {
  MortonCopy copy;
  copy.order = mortonOrder(points, threads);
  copy.positions.resize(points.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 1 << 14),
                    [&](const auto& range) {
                      for (std::size_t s = range.begin(); s != range.end(); ++s)
                        copy.positions[s] = points[copy.order[s]];
                    });
  return copy;
}

// Per-slot labels back in the caller's order.
std::vector<std::uint8_t> inCallerOrder(const std::vector<std::uint8_t>& labels,
                                        const std::vector<std::uint32_t>& order) {
  std::vector<std::uint8_t> out(labels.size());
  for (std::size_t s = 0; s < labels.size(); ++s) out[order[s]] = labels[s];
  return out;
}

void checkFinite(const std::vector<Eigen::Vector3d>& points, const std::string& name) {
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!points[i].allFinite())
      throw InputError(name + ": point " + std::to_string(i) +
                       " has a coordinate that is not "
                       "finite");
}

}  // namespace

CsgClassifier parseCsgClassifier(const std::string& name) {
  if (name == "tree") return CsgClassifier::Tree;
  if (name == "rays") return CsgClassifier::Rays;
  throw InputError("--classifier " + name + ": must be tree or rays");
}

const char* csgClassifierName(CsgClassifier classifier) {
  return classifier == CsgClassifier::Tree ? "tree" : "rays";
}

CsgOperation parseCsgOperation(const std::string& name) {
  if (name == "union") return CsgOperation::Union;
  if (name == "intersection") return CsgOperation::Intersection;
  if (name == "difference") return CsgOperation::Difference;
  throw InputError("--op " + name + ": must be union, intersection or difference");
}

std::vector<std::uint8_t> classifyInside(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Vector3d>& surface,
                                         const CsgOptions& options) {
  checkOptions(options);
  checkFinite(points, options.nameA);
  checkFinite(surface, options.nameB);
  return inArena(options.threads, [&] {
    const MortonCopy p = inMortonOrder(points, options.threads);
    const MortonCopy q = inMortonOrder(surface, options.threads);
    const Neighbourhoods nbPoints = neighbourhoodsOf(p.positions, options);
    const Neighbourhoods nbSurface = neighbourhoodsOf(q.positions, options);
    const FanSurface s = buildFanSurface(q.positions, nbSurface, options.threads);
    reportProgress(options.progress, "classification", 0.0);
    const InsideOutside c = classify(p.positions, nbPoints, s, options);
    reportProgress(options.progress, "classification", 1.0);
    return inCallerOrder(c.inside, p.order);
  });
}

CsgResult csg(const PointCloud& a, const PointCloud& b, CsgOperation operation,
              const CsgOptions& options) {
  checkOptions(options);
  checkFinite(a.positions, options.nameA);
  checkFinite(b.positions, options.nameB);
  CsgResult result;
  inArena(options.threads, [&] {
    auto start = std::chrono::steady_clock::now();
    reportProgress(options.progress, "neighbourhoods", 0.0);
    // Everything below runs on Morton-ordered copies (see MortonCopy).
    const MortonCopy ma = inMortonOrder(a.positions, options.threads);
    const MortonCopy mb = inMortonOrder(b.positions, options.threads);
    const Neighbourhoods nbA = neighbourhoodsOf(ma.positions, options);
    const Neighbourhoods nbB = neighbourhoodsOf(mb.positions, options);
    reportProgress(options.progress, "neighbourhoods", 1.0);
    const std::vector<std::uint8_t> rimA = rimPoints(nbA, ma.positions);
    const std::vector<std::uint8_t> rimB = rimPoints(nbB, mb.positions);
    result.boundaryA = std::size_t(std::count(rimA.begin(), rimA.end(), std::uint8_t(1)));
    result.boundaryB = std::size_t(std::count(rimB.begin(), rimB.end(), std::uint8_t(1)));
    result.boundaryRunA = largestRun(nbA, rimA);
    result.boundaryRunB = largestRun(nbB, rimB);
    const std::string warnA =
        checkClosed(options.nameA, result.boundaryA, result.boundaryRunA, a.size(), options);
    const std::string warnB =
        checkClosed(options.nameB, result.boundaryB, result.boundaryRunB, b.size(), options);
    result.warning = warnA + (warnA.empty() || warnB.empty() ? "" : "; ") + warnB;
    result.secondsNeighbourhoods = secondsSince(start);

    start = std::chrono::steady_clock::now();
    reportProgress(options.progress, "fans", 0.0);
    // The two surfaces (and below the two classifications) are independent: run side by side,
    // their serial parts (the BVH's top levels, Kruskal's union-find, the breadth-first
    // walks) overlap.
    FanSurface surfaceA, surfaceB;
    tbb::parallel_invoke([&] { surfaceA = buildFanSurface(ma.positions, nbA, options.threads); },
                         [&] { surfaceB = buildFanSurface(mb.positions, nbB, options.threads); });
    result.trianglesA = surfaceA.triangles;
    result.trianglesB = surfaceB.triangles;
    reportProgress(options.progress, "fans", 1.0);
    result.secondsFans = secondsSince(start);

    start = std::chrono::steady_clock::now();
    InsideOutside aInB, bInA;  // A against the surface of B, and B against A
    reportProgress(options.progress, "classification", 0.0);
    tbb::parallel_invoke(
        [&] {
          aInB = classify(ma.positions, nbA, surfaceB, options);
          result.aInsideB = inCallerOrder(aInB.inside, ma.order);
        },
        [&] {
          bInA = classify(mb.positions, nbB, surfaceA, options);
          result.bInsideA = inCallerOrder(bInA.inside, mb.order);
        });
    reportProgress(options.progress, "classification", 1.0);
    result.componentsA = aInB.components;
    result.componentsB = bInA.components;
    result.crossingsA = aInB.crossingEdges;
    result.crossingsB = bInA.crossingEdges;
    result.splitVotes = aInB.splitVotes + bInA.splitVotes;
    result.bandVotes = aInB.bandVotes + bInA.bandVotes;
    result.multipleCrossings = aInB.multipleCrossingEdges + bInA.multipleCrossingEdges;
    result.secondsClassification = secondsSince(start);
  });

  // Which side of the other solid each operation keeps.
  const bool keepAInside = operation == CsgOperation::Intersection;
  const bool keepBInside = operation != CsgOperation::Union;
  std::vector<bool> keepA(a.size()), keepB(b.size());
  for (std::size_t i = 0; i < a.size(); ++i) keepA[i] = (result.aInsideB[i] != 0) == keepAInside;
  for (std::size_t i = 0; i < b.size(); ++i) keepB[i] = (result.bInsideA[i] != 0) == keepBInside;
  result.keptA = std::size_t(std::count(keepA.begin(), keepA.end(), true));
  result.keptB = std::size_t(std::count(keepB.begin(), keepB.end(), true));
  result.cloud = mergeKept(a, keepA, b, keepB, operation == CsgOperation::Difference);
  return result;
}

}  // namespace pf::pointcloud
