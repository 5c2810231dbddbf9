#include "eval/renderer.h"

#include "pointcloud/progress.h"
#include "tests/eval/shapes.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace pf::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Embree intersects in single precision: relative depth error of a few float ulps.
constexpr double kDepthRelative = 1e-5;
// A shaded grey level may differ by one step where float rounding straddles .5.
constexpr int kGreyStep = 1;

Camera headOn(double distance, int size, double fovDeg) {
  return lookAt({0, 0, distance}, {0, 0, 0}, Eigen::Vector3d::UnitY(),
                pointcloud::pinholeFromFov(size, size, fovDeg));
}

std::size_t hits(const RenderedView& v) {
  return std::size_t(cv::countNonZero(v.mask));
}

// The shading normals of the pixels that hit something, row by row.
std::vector<Eigen::Vector3f> hitNormals(const RenderedView& v) {
  std::vector<Eigen::Vector3f> normals;
  for (int y = 0; y < v.mask.rows; ++y) {
    for (int x = 0; x < v.mask.cols; ++x) {
      if (!v.mask.at<std::uint8_t>(y, x)) continue;
      const cv::Vec3f c = v.normals.at<cv::Vec3f>(y, x);
      normals.emplace_back(c[0], c[1], c[2]);
    }
  }
  return normals;
}

TEST(Renderer, UnitSquareHeadOnCoversItsProjectedArea) {
  Renderer renderer;
  renderer.addMesh(test::square(1.0));
  const double distance = 2.0;
  const Camera camera = headOn(distance, 256, 40.0);
  const RenderedView view = renderer.render(camera);
  const double side = camera.intrinsics.fx * 1.0 / distance;  // pixels
  // Pixel centres inside the projected square: off by at most one row or column per edge.
  const double perimeter = 4.0 * (side + 1.0);
  EXPECT_NEAR(double(hits(view)), side * side, perimeter);
  for (int y = 0; y < view.depth.rows; ++y) {
    for (int x = 0; x < view.depth.cols; ++x) {
      if (!view.mask.at<std::uint8_t>(y, x)) {
        EXPECT_EQ(view.depth.at<float>(y, x), 0.0f);
        continue;
      }
      EXPECT_NEAR(view.depth.at<float>(y, x), distance, kDepthRelative * distance);
      const cv::Vec3f n = view.normals.at<cv::Vec3f>(y, x);
      EXPECT_NEAR(n[2], 1.0f, 1e-6f);
      EXPECT_NEAR(view.incidence.at<float>(y, x), 1.0 / camera.rayDirection(x, y).norm(), 1e-5);
    }
  }
  EXPECT_EQ(renderer.castPrimaryRays(camera), hits(view));
}

TEST(Renderer, DepthOfATiltedPlaneIsAnalytic) {
  // The plane z = 0.3 x seen from (0, 0, 3): z-depth along each ray is analytic.
  pointcloud::TriangleMesh mesh;
  mesh.vertices.positions = {{-1, -1, -0.3}, {1, -1, 0.3}, {1, 1, 0.3}, {-1, 1, -0.3}};
  mesh.faces = {{0, 1, 2}, {0, 2, 3}};
  Renderer renderer;
  renderer.addMesh(mesh);
  const Camera camera = headOn(3.0, 64, 30.0);
  const RenderedView view = renderer.render(camera);
  ASSERT_GT(hits(view), 0u);
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      if (!view.mask.at<std::uint8_t>(y, x)) continue;
      const Eigen::Vector3d d = camera.rayDirection(x, y);  // z component -1
      // (0,0,3) + t d on z = 0.3 x: 3 - t = 0.3 t d.x
      const double t = 3.0 / (1.0 + 0.3 * d.x());
      EXPECT_NEAR(view.depth.at<float>(y, x), t, kDepthRelative * t);
    }
  }
}

TEST(Renderer, EitherOrientationShadesAlike) {
  pointcloud::TriangleMesh front = test::uvSphere(1.0, 24, 48);
  pointcloud::TriangleMesh back = front;
  for (auto& f : back.faces) std::swap(f[1], f[2]);
  for (auto& n : back.vertices.normals) n = -n;
  const Camera camera = headOn(4.0, 96, 40.0);
  Renderer a, b;
  a.addMesh(front);
  b.addMesh(back);
  const RenderedView va = a.render(camera), vb = b.render(camera);
  // Embree's triangle test is not watertight: a ray exactly through a shared edge (here the
  // image diagonals meet mesh edges) may slip through for one winding and reach the far side.
  // Allow that for a handful of pixels, and compare the shading everywhere else.
  const int hitsA = cv::countNonZero(va.mask);
  const int kEdgeSlips = std::max(2, hitsA / 1000);
  int differing = 0;
  for (int y = 0; y < va.shaded.rows; ++y) {
    for (int x = 0; x < va.shaded.cols; ++x) {
      const int d =
          std::abs(int(va.shaded.at<std::uint8_t>(y, x)) - int(vb.shaded.at<std::uint8_t>(y, x)));
      differing += d > kGreyStep;
    }
  }
  EXPECT_LE(differing, kEdgeSlips);
  EXPECT_LE(cv::countNonZero(va.mask != vb.mask), kEdgeSlips);
}

TEST(Renderer, InterpolatedNormalsShadeSmootherThanFaceNormals) {
  pointcloud::TriangleMesh smooth = test::uvSphere(1.0, 12, 24);
  pointcloud::TriangleMesh faceted = smooth;
  faceted.vertices.normals.clear();
  const Camera camera = headOn(4.0, 128, 40.0);
  Renderer a, b;
  a.addMesh(smooth);
  b.addMesh(faceted);
  const RenderedView va = a.render(camera), vb = b.render(camera);
  // Within one pixel row of the sphere the faceted image jumps at face edges; Phong shading
  // with the exact sphere normals varies gradually: compare total variation along the row.
  auto variation = [](const cv::Mat& shaded, int row) {
    double sum = 0.0;
    for (int x = 1; x < shaded.cols; ++x) {
      if (shaded.at<std::uint8_t>(row, x) && shaded.at<std::uint8_t>(row, x - 1)) {
        sum += std::abs(int(shaded.at<std::uint8_t>(row, x)) -
                        int(shaded.at<std::uint8_t>(row, x - 1)));
      }
    }
    return sum;
  };
  double smoothSum = 0.0, facetedSum = 0.0;
  for (int row = 40; row < 88; row += 4) {
    smoothSum += variation(va.shaded, row);
    facetedSum += variation(vb.shaded, row);
  }
  EXPECT_LT(smoothSum, facetedSum);
}

TEST(Renderer, OrientedSplatCoversItsDiscArea) {
  pointcloud::PointCloud cloud;
  cloud.positions = {{0, 0, 0}};
  cloud.normals = {Eigen::Vector3f(0, 0, 1)};
  SplatOptions options;
  options.radius = 0.25;
  Renderer renderer;
  EXPECT_EQ(renderer.addSplats(cloud, options), 0.25);
  const Camera camera = headOn(2.0, 256, 40.0);
  const RenderedView view = renderer.render(camera);
  const double r = camera.intrinsics.fx * 0.25 / 2.0;  // pixels
  EXPECT_NEAR(double(hits(view)), kPi * r * r, 2.0 * kPi * (r + 1.0));
  const cv::Point centre(128, 128);
  EXPECT_NEAR(view.depth.at<float>(centre), 2.0, kDepthRelative * 2.0);
  // A disc seen edge-on (normal across the view) shows (almost) nothing.
  cloud.normals = {Eigen::Vector3f(1, 0, 0)};
  Renderer edgeOn;
  edgeOn.addSplats(cloud, options);
  EXPECT_LT(hits(edgeOn.render(camera)), std::size_t(4.0 * r));
}

TEST(Renderer, SplatsWithoutNormalsFaceTheRayAndRadiusFollowsSpacing) {
  const auto grid = test::planeGrid(20, 20, 0.05);  // spacing 0.05 in z = 0
  Renderer renderer;
  const double radius = renderer.addSplats(grid);
  EXPECT_NEAR(radius, SplatOptions{}.spacingFactor * 0.05, 1e-9);
  EXPECT_NEAR(estimateSpacing(grid), 0.05, 1e-12);
  const RenderedView view = renderer.render(headOn(3.0, 64, 40.0));
  EXPECT_GT(hits(view), 0u);
}

TEST(Renderer, SameImagesOnOneThreadAndOnAll) {
  const auto mesh = test::uvSphere(1.0, 16, 32);
  Renderer one(RendererOptions{1}), all;
  one.addMesh(mesh);
  all.addMesh(mesh);
  const Camera camera = headOn(4.0, 80, 40.0);
  const RenderedView a = one.render(camera), b = all.render(camera);
  EXPECT_EQ(cv::countNonZero(a.shaded != b.shaded), 0);
  EXPECT_EQ(cv::countNonZero(a.depth != b.depth), 0);
}

TEST(Renderer, RenderingIntoAReusedViewEqualsAFreshOne) {
  // The buffers of a view of another size, then of another camera, are overwritten entirely:
  // misses included.
  Renderer renderer;
  renderer.addMesh(test::uvSphere(1.0, 16, 32));
  const Camera near = headOn(2.5, 96, 40.0), far = headOn(6.0, 96, 40.0);
  RenderedView reused;
  renderer.render(headOn(3.0, 40, 40.0), reused);
  renderer.render(near, reused);
  renderer.render(far, reused);
  const RenderedView fresh = renderer.render(far);
  EXPECT_EQ(cv::countNonZero(reused.shaded != fresh.shaded), 0);
  EXPECT_EQ(cv::countNonZero(reused.depth != fresh.depth), 0);
  EXPECT_EQ(cv::countNonZero(reused.mask != fresh.mask), 0);
  EXPECT_EQ(cv::countNonZero(reused.incidence != fresh.incidence), 0);
  EXPECT_EQ(cv::norm(reused.normals, fresh.normals, cv::NORM_INF), 0.0);
}

TEST(Renderer, ShadingNormalsKeepTheVertexNormalsToAFewTenThousandthsOfARadian) {
  // Vertex normals are stored compressed (octahedral, 2 x 16 bits): every hit of a square whose
  // vertices all carry one oblique normal shows that normal (turned towards the camera).
  const Eigen::Vector3f oblique = Eigen::Vector3f(0.31f, -0.52f, 0.79f).normalized();
  for (const float sign : {1.0f, -1.0f}) {
    pointcloud::TriangleMesh mesh = test::square(1.0);
    mesh.vertices.normals.assign(mesh.vertices.size(), sign * oblique);
    Renderer renderer;
    renderer.addMesh(mesh);
    const auto normals = hitNormals(renderer.render(headOn(2.0, 64, 40.0)));
    ASSERT_FALSE(normals.empty());
    for (std::size_t i = 0; i < normals.size(); ++i) {
      EXPECT_NEAR(normals[i].norm(), 1.0f, 1e-6f);
      // The camera looks down -z, so the normal turned towards it has z > 0.
      EXPECT_LT(std::acos(std::min(1.0f, normals[i].dot(oblique))), 3e-4f) << "hit " << i;
    }
  }
}

TEST(Renderer, VertexNormalsFromFacesFollowTheSurfaceAndSkipLooseVertices) {
  auto mesh = test::uvSphere(1.0, 16, 32);
  mesh.vertices.positions.push_back({5, 5, 5});  // in no face
  const auto normals = vertexNormalsFromFaces(mesh);
  ASSERT_EQ(normals.size(), mesh.vertices.size());
  for (std::size_t i = 0; i + 1 < normals.size(); ++i) {
    const Eigen::Vector3f radial = mesh.vertices.positions[i].normalized().cast<float>();
    EXPECT_NEAR(normals[i].norm(), 1.0f, 1e-5f);
    // Area weighting of a UV sphere's unequal faces: within a quarter of a band (pi / 16).
    EXPECT_GT(normals[i].dot(radial), std::cos(0.25f * float(kPi) / 16.0f)) << i;
  }
  EXPECT_EQ(normals.back(), Eigen::Vector3f::Zero());
}

TEST(Renderer, ACornerWithoutANormalShadesByItsFace) {
  pointcloud::TriangleMesh mesh = test::square(1.0);
  mesh.vertices.normals.assign(mesh.vertices.size(), Eigen::Vector3f::Zero());
  Renderer renderer;
  renderer.addMesh(mesh);
  const auto normals = hitNormals(renderer.render(headOn(2.0, 32, 40.0)));
  ASSERT_FALSE(normals.empty());
  for (const Eigen::Vector3f& n : normals) EXPECT_NEAR(n.z(), 1.0f, 1e-6f);
}

TEST(Renderer, EvaluationShadesMeshesWithoutNormalsByTheirFacesVertexNormals) {
  const auto faceted = [] {
    auto m = test::uvSphere(1.0, 12, 24);
    m.vertices.normals.clear();
    return m;
  }();
  auto withNormals = faceted;
  withNormals.vertices.normals = vertexNormalsFromFaces(faceted);
  const Camera camera = headOn(4.0, 64, 40.0);
  Renderer a, b, c;
  EXPECT_EQ(addForEvaluation(a, faceted), "vertex normals from faces");
  EXPECT_EQ(addForEvaluation(b, withNormals), "vertex normals");
  EXPECT_EQ(addForEvaluation(c, faceted, true), "face normals");
  const RenderedView va = a.render(camera), vb = b.render(camera), vc = c.render(camera);
  EXPECT_EQ(cv::countNonZero(va.shaded != vb.shaded), 0);
  EXPECT_GT(cv::countNonZero(va.shaded != vc.shaded), 0);
  Renderer d;
  pointcloud::TriangleMesh points;
  points.vertices = faceted.vertices;
  EXPECT_EQ(addForEvaluation(d, points), "splats");
}

TEST(Renderer, FarFromTheOriginKeepsDepthPrecision) {
  // Survey coordinates: 10^6 units from the origin; geometry is stored relative to its centre.
  const Eigen::Vector3d offset(1e6, -2e6, 5e5);
  Renderer renderer;
  renderer.addMesh(test::translated(test::square(1.0), offset));
  Camera camera = headOn(2.0, 64, 40.0);
  camera.position += offset;
  const RenderedView view = renderer.render(camera);
  ASSERT_GT(hits(view), 0u);
  EXPECT_NEAR(view.depth.at<float>(32, 32), 2.0, kDepthRelative * 2.0);
}

TEST(Renderer, EmptySceneAndBadInput) {
  Renderer renderer;
  const RenderedView view = renderer.render(headOn(2.0, 16, 40.0));
  EXPECT_EQ(hits(view), 0u);
  EXPECT_EQ(renderer.castPrimaryRays(headOn(2.0, 16, 40.0)), 0u);
  EXPECT_TRUE(renderer.bounds().empty());

  pointcloud::TriangleMesh noFaces;
  noFaces.vertices.positions = {{0, 0, 0}};
  EXPECT_THROW(renderer.addMesh(noFaces), InputError);
  auto bad = test::square(1.0);
  bad.faces.push_back({0, 1, 7});
  EXPECT_THROW(renderer.addMesh(bad), InputError);
  auto nan = test::square(1.0);
  nan.vertices.positions[2].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(renderer.addMesh(nan), InputError);
  EXPECT_THROW(renderer.addSplats(pointcloud::PointCloud{}), InputError);
}

TEST(Renderer, OnePointAndDuplicatesStillRender) {
  pointcloud::PointCloud one;
  one.positions = {{0, 0, 0}};
  Renderer a;
  const double r = a.addSplats(one);
  EXPECT_GT(r, 0.0);
  pointcloud::PointCloud twice;
  twice.positions = {{0, 0, 0}, {0, 0, 0}, {0.1, 0, 0}};
  Renderer b;
  EXPECT_NEAR(b.addSplats(twice), SplatOptions{}.spacingFactor * 0.1, 1e-12);
}

TEST(Renderer, CollinearFacesAreInvisibleNotAnError) {
  pointcloud::TriangleMesh mesh;
  mesh.vertices.positions = {{-1, 0, 0}, {0, 0, 0}, {1, 0, 0}};
  mesh.faces = {{0, 1, 2}};
  Renderer renderer;
  renderer.addMesh(mesh);
  EXPECT_EQ(hits(renderer.render(headOn(2.0, 32, 40.0))), 0u);
}

}  // namespace
}  // namespace pf::eval
