#pragma once
// Section 6.3 of Linsen (2001): constructive solid geometry on closed point clouds. For each
// cloud, walk a spanning tree of its points and test tree edges p -> q against the triangle
// fans of the other cloud: a crossing flips inside/outside from p to q. Two classifiers
// (CsgClassifier): the paper's walk along the Section 3 tree from one seed per component, or
// ray-parity votes away from the other surface with the edge tests only near it (the
// default). The result is simply the points the operation keeps: no cutting and stitching as
// with meshes. The classifiers themselves are pointcloud/inside_outside.h.

#include "pointcloud/point_cloud.h"
#include "pointcloud/progress.h"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace pf::pointcloud {

/// The operations of CSG.
enum class CsgOperation {
  Union,         ///< A outside B, and B outside A
  Intersection,  ///< A inside B, and B inside A
  Difference,    ///< A minus B: A outside B, and B inside A (normals of B flipped)
};

/// "union", "intersection" or "difference"; InputError naming the word otherwise.
CsgOperation parseCsgOperation(const std::string& name);

/// How csg decides which points of one cloud lie inside the other's solid.
enum class CsgClassifier {
  /// Section 6.3 as written: Section 3's minimal spanning tree of the cloud walked from a seed
  /// per component, flipped at every tree edge that meets the other cloud's fans
  /// (classifyAlongSection3Tree in pointcloud/inside_outside.h).
  Tree,
  /// Ray-parity votes away from the other surface, the Euclidean tree's edge tests only in a
  /// band near it (classifyInsideOutside in pointcloud/inside_outside.h).
  Rays,
};

/// "tree" or "rays"; InputError naming the word otherwise.
CsgClassifier parseCsgClassifier(const std::string& name);

/// The word of parseCsgClassifier for `classifier`.
const char* csgClassifierName(CsgClassifier classifier);

/// Options of csg.
struct CsgOptions {
  int k = 8;  ///< neighbours per point for the fans and the tree (>= 3)
  /// Gap limit of the rings, radians. Wider than Section 3's pi/2: random samples of closed
  /// surfaces have gaps above pi/2 at ~4 % of their points (measured), which would leave holes
  /// in the fans; true boundaries have gaps near pi.
  double maxAngle = 0.75 * M_PI;
  /// A cloud is not taken for closed when more than this fraction of its points are boundary
  /// points, or when boundary points form a connected run (through the rings) of at least
  /// maxBoundaryRun points: an open surface's rim, where sampling artefacts of closed surfaces
  /// give isolated boundary points (runs of <= 4 measured on random spheres of 5,000 - 500,000
  /// points). Boundary points here are rim points: rings that do not close and whose members
  /// all lie within 30 degrees of the ring's plane (at the fold of a thin part the ring holds
  /// the other side, steeply off the plane: not a rim). csg then throws InputError, or with
  /// allowOpen proceeds with a warning.
  double maxBoundaryFraction = 0.01;
  std::size_t maxBoundaryRun = 16;
  bool allowOpen = false;  ///< proceed on open clouds (CsgResult::warning says so)
  /// The inside/outside classifier. Rays by default, chosen by bench/csg (csg_classifier_bench,
  /// misclassified points farther than two spacings from the other surface): at its sizes both
  /// get none wrong on spheres and tori, near-uniform or random, but on a 100,000-point sample
  /// of the closed bunny (bunny00.off) with a sphere the tree walk got 41 of the sphere's points
  /// wrong, up to 20 spacings inside the bunny (passages through holes of the bunny's fans, each
  /// flipping a subtree); at four times the points it got 23 wrong on random spheres and 33 on
  /// the bunny. The rays got none wrong in any case. The tree's classification step is faster
  /// (0.54 against 0.88 s on the bunny), the whole csg within 10 %.
  CsgClassifier classifier = CsgClassifier::Rays;
  /// Tree classifier: trust every tree edge's test, the paper as written (for measurement; see
  /// classifyAlongSection3Tree).
  bool everyEdge = false;
  int rays = 7;               ///< rays per tree root for the parity vote (odd, >= 1)
  std::uint64_t seed = 1;     ///< directions of the rays
  int threads = 0;            ///< 0 = all cores
  std::string nameA = "A";    ///< how messages name the first cloud (its file)
  std::string nameB = "B";    ///< how messages name the second cloud
  ProgressCallback progress;  ///< stages "neighbourhoods", "fans", "classification"
};

/// What csg computed.
struct CsgResult {
  /// The kept points of A (in order, with their attributes), then those of B. Normals, colours
  /// and scalars are kept where both clouds have them (a scalar field by name and type).
  PointCloud cloud;
  std::vector<std::uint8_t> aInsideB;              ///< per point of A: 1 = inside the solid of B
  std::vector<std::uint8_t> bInsideA;              ///< per point of B: 1 = inside the solid of A
  std::size_t keptA = 0, keptB = 0;                ///< points of each cloud in the result
  std::size_t boundaryA = 0, boundaryB = 0;        ///< rim points (see maxBoundaryFraction)
  std::size_t boundaryRunA = 0, boundaryRunB = 0;  ///< largest connected run of them
  std::size_t trianglesA = 0, trianglesB = 0;      ///< fan triangles of each cloud
  std::size_t componentsA = 0, componentsB = 0;    ///< spanning-tree components (roots voted)
  std::size_t crossingsA = 0, crossingsB = 0;      ///< tree edges that cross the other surface
  /// Votes (of roots and band points) whose rays disagreed: a few where rays graze the other
  /// surface; many are a sign of an open or self-overlapping surface.
  std::size_t splitVotes = 0;
  /// Groups of points near the other surface (in the band where inside/outside is propagated
  /// along the tree) but clear of it by two sample spacings, each seeded by a ray vote.
  std::size_t bandVotes = 0;
  /// Tree classifier: tree edges that met the other surface at separate places (each flipped
  /// once: Section 6.3 assumes one crossing per edge).
  std::size_t multipleCrossings = 0;
  std::string warning;  ///< non-empty when an input was taken although it is not closed
  double secondsNeighbourhoods = 0;  ///< rings of both clouds
  double secondsFans = 0;            ///< fans and their bounding-volume hierarchies
  double secondsClassification = 0;  ///< trees, edge tests, root rays, propagation
};

/// For each point of `points`, whether it lies inside the closed surface of `surface` (1) or
/// not (0), by Section 6.3: the surface's fans (k neighbours), the points' spanning tree over
/// their own rings, edge crossings and ray-parity votes, as options.classifier says. The
/// building block of csg, exposed for tests and tools.
std::vector<std::uint8_t> classifyInside(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Vector3d>& surface,
                                         const CsgOptions& options = {});

/// CSG of the solids bounded by the closed clouds `a` and `b` (Linsen 2001, Section 6.3).
/// Throws InputError for a non-finite coordinate, k < 3, an even or non-positive ray count, or
/// (without allowOpen) a cloud with more than maxBoundaryFraction boundary points, naming the
/// cloud. An empty cloud bounds nothing: every point of the other is outside it.
CsgResult csg(const PointCloud& a, const PointCloud& b, CsgOperation operation,
              const CsgOptions& options = {});

}  // namespace pf::pointcloud
