#pragma once
// `pointfan figures`: the figures of Linsen (2001) regenerated on today's data with the library
// calls (no child processes). One small function per figure (paper_figures_section3.cpp: Figures
// 1, 2, 3, 5; paper_figures_section5.cpp: 7, 8, 11; paper_figures_section6.cpp: 12, 13, 14, 15),
// the images they share (paper_figures_images.cpp) and the page (paper_figures_page.cpp).

#include "eval/camera.h"
#include "pointcloud/point_cloud.h"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace pf::eval {
class Renderer;
}

namespace pf::cli::figures {

/// What every figure is made from and where it goes.
struct FigureInputs {
  std::filesystem::path out;       ///< the output folder (exists)
  std::filesystem::path meshes;    ///< CGAL's demo meshes (bunny00.off, ...)
  std::filesystem::path stanford;  ///< the Stanford bunny scans' folder; empty when absent
  bool quick = false;              ///< fewer points and smaller images (tests)
  int threads = 0;                 ///< 0 = all cores
  std::uint64_t seed = 1;          ///< samplings and noise
  int imageSize() const { return quick ? 200 : 400; }  ///< pixels, square images
  /// Points sampled from a demo mesh for a figure that asks `full` points (a quarter in quick
  /// mode).
  std::size_t points(std::size_t full) const { return quick ? full / 4 : full; }
};

/// One picture of a figure: a file in the output folder and what it shows.
struct Panel {
  std::string id;     ///< "2a", "7b", ... (the page's element id is "figure-" + id)
  std::string file;   ///< relative to the output folder
  std::string label;  ///< "(a) the points", ...
};

/// One number behind a figure, as the page shows it and figures.json holds it.
struct Number {
  std::string key;    ///< JSON key, unique within the figure
  std::string label;  ///< what it is, for the page
  double value = 0;
  std::string unit;  ///< "s", "points", "model units", "" ...
};

/// One regenerated figure.
struct Figure {
  std::string id;       ///< "1", "2", ..., "15"
  std::string caption;  ///< the paper's caption, quoted (repaired as READING.md says)
  std::string shows;    ///< what this regeneration shows and from which data
  std::vector<Panel> panels;
  std::vector<Number> numbers;
  double seconds = 0;  ///< wall time of the figure's function
  std::string error;   ///< empty unless the figure could not be made (then no panels)

  void number(std::string key, std::string label, double value, std::string unit = "") {
    numbers.push_back({std::move(key), std::move(label), value, std::move(unit)});
  }
};

// The figures, each from `in` (one function per figure of the paper).
Figure figure1(const FigureInputs& in);   ///< k-nearest ring against the angle-criterion ring
Figure figure2(const FigureInputs& in);   ///< points, splats, fans
Figure figure3(const FigureInputs& in);   ///< Laplace against the paper's operator on a mesh
Figure figure5(const FigureInputs& in);   ///< smoothing a distorted object
Figure figure7(const FigureInputs& in);   ///< reduction by M_d against the full M
Figure figure8(const FigureInputs& in);   ///< reduction with and without M_colour
Figure figure11(const FigureInputs& in);  ///< refinement to 1000 %
Figure figure12(const FigureInputs& in);  ///< multiresolution editing of the bunny
Figure figure13(const FigureInputs& in);  ///< low-pass, stop-band and enhancement of a terrain
Figure figure14(const FigureInputs& in);  ///< union of two closed clouds
Figure figure15(const FigureInputs& in);  ///< two overlapping scans merged

// Shared pieces (paper_figures_images.cpp).

/// The demo mesh `name` (e.g. "bunny00.off") of in.meshes; InputError when it is missing.
pointcloud::TriangleMesh demoMesh(const FigureInputs& in, const std::string& name);

/// A square camera of `size` pixels looking at the centre of `box` from the direction given by
/// azimuth (degrees about `up`, 0 = from +z when up is +y, from -y when up is +z) and elevation
/// (degrees above the plane normal to `up`), at the distance where the box's bounding sphere
/// fills the view.
eval::Camera figureCamera(const pointcloud::BoundingBox& box, int size, double azimuthDeg,
                          double elevationDeg,
                          const Eigen::Vector3d& up = Eigen::Vector3d::UnitY());

/// The renderer's shaded grey image of what `add` put into it, seen by `camera`, on white
/// (the renderer's background is black).
cv::Mat shadedImage(const std::function<void(eval::Renderer&)>& add, const eval::Camera& camera,
                    int threads);

/// shadedImage of a mesh (fans) with its vertex normals (face normals when it has none).
cv::Mat meshImage(const pointcloud::TriangleMesh& mesh, const eval::Camera& camera, int threads);

/// Points drawn as filled discs of `radiusPixels`, far to near (painter's order), in their
/// colours (`colors`, RGB in [0, 1], one per point) without shading, on white: the flat
/// shading of Figure 8 and the scan colours of Figure 15. BGR CV_8UC3.
cv::Mat colourPointsImage(const std::vector<Eigen::Vector3d>& positions,
                          const std::vector<Eigen::Vector3f>& colors, const eval::Camera& camera,
                          int radiusPixels);

/// Writes `image` as the PNG `name` in the output folder and returns `name`.
std::string writeImage(const FigureInputs& in, const std::string& name, const cv::Mat& image);

/// Writes `svg` as the file `name` in the output folder and returns `name`.
std::string writeSvg(const FigureInputs& in, const std::string& name, const std::string& svg);

/// The deduplicated fans (Section 3, k neighbours, angle limit pi/2) of `cloud`, oriented.
pointcloud::TriangleMesh fansOf(const pointcloud::PointCloud& cloud, int threads, int k = 8);

/// Root mean square of the distances from `points` to the faces of `mesh`, model units.
double rmsDistanceToMesh(const std::vector<Eigen::Vector3d>& points,
                         const pointcloud::TriangleMesh& mesh, int threads);

/// Seconds since `start` (std::chrono::steady_clock).
double secondsSince(std::chrono::steady_clock::time_point start);

// The page (paper_figures_page.cpp).

/// The HTML page of the figures: each with its images, the paper's caption, what was made and
/// the numbers (each number cell carries data-figure, data-key and data-value, the value as in
/// figures.json), and a script that records in <body> how many images loaded
/// (data-images, data-images-failed) and how many script errors occurred (data-errors).
std::string figuresPageHtml(const std::vector<Figure>& figures, const std::string& dataNote);

/// figures.json: per figure its caption, panels (file, label), numbers and seconds.
nlohmann::json figuresJson(const std::vector<Figure>& figures);

}  // namespace pf::cli::figures
