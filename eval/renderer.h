#pragma once
// An Embree ray caster for triangle sets (meshes, and fans: meshes whose vertices carry
// normals) and point splats (the paper's Figure 2 (a), (b)): shaded, depth, normal and mask
// images from pinhole cameras.

#include "eval/camera.h"
#include "pointcloud/point_cloud.h"

#include <opencv2/core.hpp>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace pf::eval {

/// How the renderer runs.
struct RendererOptions {
  int threads = 0;  ///< worker threads for tracing and BVH builds, 0 = all cores
};

/// How a point cloud becomes splats.
struct SplatOptions {
  /// Splat radius, model units; 0 = `spacingFactor` times the cloud's median
  /// nearest-neighbour distance (estimateSpacing), so neighbouring splats overlap.
  double radius = 0.0;
  double spacingFactor = 1.5;  ///< radius / spacing when radius is 0
  /// Use discs facing the ray even when the cloud has normals (RTC DISC_POINT instead of
  /// ORIENTED_DISC_POINT).
  bool ignoreNormals = false;
};

/// The per-pixel buffers of one rendering, each camera.intrinsics.height rows x width cols,
/// row 0 at the top.
struct RenderedView {
  cv::Mat shaded;  ///< CV_8UC1 Phong-shaded grey, 0 (black) where nothing was hit
  cv::Mat depth;   ///< CV_32FC1 z-depth along the optical axis, model units; 0 = no hit
  cv::Mat
      normals;   ///< CV_32FC3 unit world-frame shading normal turned towards the camera; 0 = no hit
  cv::Mat mask;  ///< CV_8UC1 255 where a surface was hit, else 0
  cv::Mat incidence;  ///< CV_32FC1 |cos| of the angle between ray and geometric normal; 0 = no hit
};

/// Owns an Embree device and scene. Geometry is added once, then any number of cameras are
/// rendered (render() may be called from several threads at once). Tracing is parallel over
/// 16 x 16 pixel tiles (TBB), each tile cast as one ray stream (rtcIntersect1M).
/// Coordinates are stored relative to the first geometry's bounding-box centre, so objects
/// far from the origin keep their precision in Embree's single-precision floats.
class Renderer {
 public:
  explicit Renderer(const RendererOptions& options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Adds the faces of `mesh`. With vertex normals (hasNormals) they are interpolated for
  /// shading (Phong; a zero or non-finite vertex normal counts as its face's normal there),
  /// otherwise the face normal is used (vertexNormalsFromFaces gives Phong shading instead);
  /// lighting is two-sided, so either orientation shades alike. Throws InputError when the mesh has
  /// no faces, an index is out of range or a coordinate is not finite.
  void addMesh(const pointcloud::TriangleMesh& mesh);

  /// Adds the points of `cloud` as discs (oriented by the normals where the cloud has them
  /// and `options.ignoreNormals` is false); returns the radius used. Throws InputError for an
  /// empty cloud or non-finite coordinates.
  double addSplats(const pointcloud::PointCloud& cloud, const SplatOptions& options = {});

  /// Bounding box of everything added so far.
  pointcloud::BoundingBox bounds() const;

  /// Renders the scene from `camera`.
  RenderedView render(const Camera& camera) const;

  /// Renders the scene from `camera` into `view`, reusing its buffers where they already have
  /// the camera's size (every pixel is written); for loops over many views.
  void render(const Camera& camera, RenderedView& view) const;

  /// Casts the same primary rays as render() with the same tiling and threads, but keeps
  /// nothing but the number of hits: the plain ray throughput to compare render() against.
  std::size_t castPrimaryRays(const Camera& camera) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Area-weighted vertex normals of `mesh` (the sum of the unnormalised normals of the faces
/// around each vertex, normalised), for Phong shading of meshes that carry none; zero for a
/// vertex in no face or whose faces cancel. Faces with an index out of range are skipped.
std::vector<Eigen::Vector3f> vertexNormalsFromFaces(const pointcloud::TriangleMesh& mesh);

/// Adds `mesh` as the evaluation shows it: without faces as splats; with faces shaded by its
/// own vertex normals, else by vertexNormalsFromFaces (Phong, like a mesh that has them), or by
/// its face normals when `flatShading`. Returns how: "splats", "vertex normals",
/// "vertex normals from faces" or "face normals".
std::string addForEvaluation(Renderer& renderer, const pointcloud::TriangleMesh& mesh,
                             bool flatShading = false);

/// The median nearest-neighbour distance of up to `sampleCount` points of `cloud` (every
/// point when it has fewer; chosen with a fixed stride), model units; 0 for fewer than two
/// distinct points.
double estimateSpacing(const pointcloud::PointCloud& cloud, std::size_t sampleCount = 2000);

}  // namespace pf::eval
