// The paper's algorithms as Python functions: keyword options with the C++ defaults, results as
// dicts (the `pointfan` package turns them into attribute objects), the GIL released during the
// C++ work.

#include "common.h"

#include "pointcloud/fan_distance.h"
#include "pointcloud/fans.h"
#include "pointcloud/hierarchy.h"
#include "pointcloud/information.h"
#include "pointcloud/knn.h"
#include "pointcloud/normals.h"
#include "pointcloud/query_distances.h"
#include "pointcloud/reduction.h"
#include "pointcloud/refinement.h"
#include "pointcloud/sampling.h"
#include "pointcloud/smoothing.h"

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <chrono>
#include <sstream>

namespace pf::python {

namespace {

using namespace pointcloud;

Orientation parseOrientation(const std::string& name) {
  if (name == "mst") return Orientation::MinimalSpanningTree;
  if (name == "scanner") return Orientation::TowardsScanner;
  if (name == "none") return Orientation::None;
  throw InputError("orientation: '" + name + "' is not one of mst, scanner, none");
}

SmoothingOperator parseOperator(const std::string& name) {
  if (name == "linsen") return SmoothingOperator::Linsen;
  if (name == "taubin") return SmoothingOperator::Taubin;
  if (name == "laplace") return SmoothingOperator::Laplace;
  if (name == "geometric") return SmoothingOperator::Geometric;
  throw InputError("operator: '" + name + "' is not one of linsen, taubin, laplace, geometric");
}

BoundaryPolicy parseBoundary(const std::string& name) {
  if (name == "smooth") return BoundaryPolicy::Smooth;
  if (name == "fixed") return BoundaryPolicy::Fixed;
  throw InputError("boundary: '" + name + "' is not one of smooth, fixed");
}

/// "d=1,p=0.5" or {"d": 1, "p": 0.5} or None (the defaults) as InformationWeights.
InformationWeights weightsFromPython(const py::object& weights) {
  if (weights.is_none()) return {};
  if (py::isinstance<py::str>(weights)) return parseInformationWeights(weights.cast<std::string>());
  if (py::isinstance<py::dict>(weights)) {
    std::ostringstream text;
    text.precision(17);
    bool first = true;
    for (auto item : weights.cast<py::dict>()) {
      text << (first ? "" : ",") << item.first.cast<std::string>() << "="
           << item.second.cast<double>();
      first = false;
    }
    return parseInformationWeights(text.str());
  }
  throw InputError("weights: expected a string like 'd=1,p=1' or a dict");
}

py::dict secondsDict(std::initializer_list<std::pair<const char*, double>> steps) {
  py::dict d;
  for (const auto& [name, s] : steps) d[name] = s;
  return d;
}

const PointCloud& cloudArgument(const py::object& object, PointCloud& storage) {
  if (py::isinstance<PointCloud>(object)) return object.cast<const PointCloud&>();
  storage.positions = rowsFromNumpy<double>(object, "points");
  return storage;
}

}  // namespace

double defaultMaxAngleDeg() {
  return NeighbourhoodOptions{}.maxAngle * 180.0 / M_PI;
}

NeighbourhoodOptions neighbourhoodOptions(int k, int candidates, double maxAngleDeg, int threads,
                                          ProgressCallback progress) {
  NeighbourhoodOptions o;
  o.k = k;
  o.candidates = candidates;
  o.maxAngle = maxAngleDeg * M_PI / 180.0;
  validate(o);
  o.threads = threads;
  o.progress = std::move(progress);
  return o;
}

void registerAlgorithms(py::module_& m) {
  // The defaults and limits of the core, for the `pointfan` package's keywords and its tiled
  // driver (one source: pointcloud/smoothing.h and neighbourhood.h).
  m.attr("TAUBIN_LAMBDA") = kTaubinLambda;
  m.attr("TAUBIN_MU") = kTaubinMu;
  m.attr("DEFAULT_ITERATIONS") = SmoothingOptions{}.iterations;
  m.attr("DEFAULT_K") = NeighbourhoodOptions{}.k;
  m.attr("DEFAULT_MAX_ANGLE_DEG") = defaultMaxAngleDeg();
  m.attr("MIN_K") = kMinNeighbours;
  m.attr("MAX_K") = kMaxNeighbours;
  m.attr("MAX_CANDIDATES") = kMaxCandidates;

  // The core's checks on their own, for callers that check before they start work elsewhere
  // (pointfan.distributed, before it starts a cluster).
  m.def(
      "check_neighbourhood_options",
      [](int k, int candidates, double maxAngleDeg) {
        neighbourhoodOptions(k, candidates, maxAngleDeg, 0);
      },
      py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(),
      "Raises InputError with the command line's words for neighbourhood options the core "
      "refuses (pointcloud::validate).");
  m.def(
      "check_smoothing_options",
      [](int iterations, double lambda, double mu, int k, int candidates, double maxAngleDeg) {
        SmoothingOptions options;
        options.neighbourhood = neighbourhoodOptions(k, candidates, maxAngleDeg, 0);
        options.iterations = iterations;
        options.lambda = lambda;
        options.mu = mu;
        validate(options);
      },
      py::arg("iterations") = SmoothingOptions{}.iterations, py::arg("lambda_") = kTaubinLambda,
      py::arg("mu") = kTaubinMu, py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(),
      "Raises InputError with the command line's words for smoothing options the core refuses.");
  m.def(
      "check_reduction_options",
      [](double keep, int k, double maxAngleDeg) {
        ReductionOptions options;
        options.keepFraction = keep;
        options.k = k;
        options.maxAngle = maxAngleDeg * M_PI / 180.0;
        validate(options);
      },
      py::arg("keep") = ReductionOptions{}.keepFraction, py::arg("k") = ReductionOptions{}.k,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(),
      "Raises InputError with the command line's words for reduction options the core refuses.");

  m.def(
      "normals",
      [](const PointCloud& cloud, int k, int candidates, double maxAngleDeg,
         const std::string& orientation, int threads, py::object progress) {
        NormalOptions options;
        options.neighbourhood =
            neighbourhoodOptions(k, candidates, maxAngleDeg, threads, makeProgress(progress));
        options.orientation = parseOrientation(orientation);
        NormalResult r;
        {
          py::gil_scoped_release release;
          r = computeOrientedNormals(cloud, options);
        }
        py::dict out;
        const auto n = static_cast<py::ssize_t>(r.normals.size());
        out["normals"] = moveRowsToNumpy<float>(std::move(r.normals));
        out["boundary"] = moveToNumpy<std::uint8_t>(std::move(r.neighbourhoods.boundary), {n});
        const auto ringCount = static_cast<py::ssize_t>(r.neighbourhoods.indices.size());
        out["ring_offsets"] =
            moveToNumpy<std::uint64_t>(std::move(r.neighbourhoods.offsets), {n + 1});
        out["ring_indices"] =
            moveToNumpy<std::uint32_t>(std::move(r.neighbourhoods.indices), {ringCount});
        out["components"] = r.components;
        out["seconds"] = secondsDict({{"neighbourhoods", r.secondsNeighbourhoods},
                                      {"normals", r.secondsNormals},
                                      {"orientation", r.secondsOrientation}});
        return out;
      },
      py::arg("cloud"), py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("orientation") = "mst",
      py::arg("threads") = 0, py::arg("progress") = py::none(),
      "Neighbourhoods (Section 3, angle criterion) and oriented normals (MST of Hoppe et al., "
      "towards the scanner, or none). candidates 0 = 3k.");

  m.def(
      "fans",
      [](const PointCloud& cloud, int k, int candidates, double maxAngleDeg,
         const std::string& orientation, const std::string& triangles, int threads,
         py::object progress) {
        FanOptions options;
        options.normals.neighbourhood =
            neighbourhoodOptions(k, candidates, maxAngleDeg, threads, makeProgress(progress));
        options.normals.orientation = parseOrientation(orientation);
        options.triangles = fanTriangleSetOf(triangles);
        FanResult r;
        {
          py::gil_scoped_release release;
          r = computeFans(cloud, options);
        }
        py::dict out;
        out["triangles"] = r.mesh.faces.size();
        out["mesh"] = std::move(r.mesh);
        out["triangles_before_dedup"] = r.trianglesBeforeDedup;
        out["triangles_before_cover"] = r.trianglesBeforeCover;
        out["triangle_set"] = fanTriangleSetName(options.triangles);
        out["boundary_points"] = r.boundaryPoints;
        out["components"] = r.components;
        out["seconds"] = secondsDict({{"neighbourhoods", r.secondsNeighbourhoods},
                                      {"normals", r.secondsNormals},
                                      {"orientation", r.secondsOrientation},
                                      {"fans", r.secondsFans},
                                      {"selection", r.secondsCover}});
        return out;
      },
      py::arg("cloud"), py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("orientation") = "mst",
      py::arg("triangles") = "select", py::arg("threads") = 0, py::arg("progress") = py::none(),
      "Neighbourhoods, oriented normals and deduplicated triangle fans (Section 3): a Mesh whose "
      "vertices are the points with their normals; triangles = select (near a triangulation, "
      "the default), cover or all (the paper's fans), as `pointfan fans --triangles`.");

  m.def(
      "smooth",
      [](const PointCloud& cloud, const std::string& op, int iterations, double lambda, double mu,
         int k, int candidates, double maxAngleDeg, int rebuildEvery, py::object mask,
         const std::string& boundary, bool updateNormals, int threads, py::object progress) {
        SmoothingOptions options;
        options.neighbourhood =
            neighbourhoodOptions(k, candidates, maxAngleDeg, threads, makeProgress(py::none()));
        options.op = parseOperator(op);
        options.iterations = iterations;
        options.lambda = lambda;
        options.mu = mu;
        options.rebuildEvery = rebuildEvery;
        validate(options);  // the CLI's order: the options, then the mask and the points
        options.mask = maskFromPython(mask, cloud.size(), "mask");
        options.boundary = parseBoundary(boundary);
        options.updateNormals = updateNormals;
        options.threads = threads;
        options.progress = makeProgress(progress);
        SmoothingResult r;
        {
          py::gil_scoped_release release;
          r = smoothPointCloud(cloud, options);
        }
        py::dict out;
        out["cloud"] = std::move(r.cloud);
        out["iterations"] = r.iterations;
        out["mean_displacement"] = r.meanDisplacement;
        out["max_displacement"] = r.maxDisplacement;
        out["smoothed_points"] = r.smoothedPoints;
        out["fallbacks"] = r.fallbacks;
        out["neighbourhood_builds"] = r.neighbourhoodBuilds;
        out["seconds"] = secondsDict(
            {{"neighbourhoods", r.secondsNeighbourhoods}, {"smoothing", r.secondsSmoothing}});
        return out;
      },
      py::arg("cloud"), py::arg("operator") = "linsen",
      py::arg("iterations") = SmoothingOptions{}.iterations, py::arg("lambda_") = kTaubinLambda,
      py::arg("mu") = kTaubinMu, py::arg("k") = NeighbourhoodOptions{}.k, py::arg("candidates") = 0,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("rebuild_every") = 0,
      py::arg("mask") = py::none(), py::arg("boundary") = "smooth",
      py::arg("update_normals") = true, py::arg("threads") = 0, py::arg("progress") = py::none(),
      "Section 4 smoothing: operator linsen (the paper's geometric operator with lambda|mu), "
      "taubin or laplace; Jacobi steps, bit-identical for any thread count.");

  py::class_<MultiresolutionHierarchy>(m, "Hierarchy",
                                       "The multiresolution representation of Section 5.2: a "
                                       "coarse level plus detail records in deletion order.")
      .def_readonly("total_points", &MultiresolutionHierarchy::totalPoints)
      .def_property_readonly(
          "coarse", [](MultiresolutionHierarchy& h) -> PointCloud& { return h.coarse; },
          py::return_value_policy::reference_internal)
      .def_property_readonly("records", &MultiresolutionHierarchy::records)
      .def_property_readonly("coarse_ids",
                             [](const MultiresolutionHierarchy& h) {
                               auto ids = h.coarseIds;
                               const auto n = static_cast<py::ssize_t>(ids.size());
                               return moveToNumpy<std::uint32_t>(std::move(ids), {n});
                             })
      .def_property_readonly("record_ids",
                             [](const MultiresolutionHierarchy& h) {
                               auto ids = h.recordIds;
                               const auto n = static_cast<py::ssize_t>(ids.size());
                               return moveToNumpy<std::uint32_t>(std::move(ids), {n});
                             })
      .def("level_points", &levelPoints, py::arg("fraction"),
           "points of the level holding `fraction` of the original points")
      .def(
          "reinsert",
          [](const MultiresolutionHierarchy& h, std::size_t points, py::object coarsePositions) {
            std::vector<Eigen::Vector3d> edited;
            const bool haveEdit = !coarsePositions.is_none();
            if (haveEdit) edited = rowsFromNumpy<double>(coarsePositions, "coarse_positions");
            LevelCloud level;
            {
              py::gil_scoped_release release;
              level = reinsert(h, points, haveEdit ? &edited : nullptr);
            }
            const auto n = static_cast<py::ssize_t>(level.ids.size());
            return py::make_tuple(std::move(level.cloud),
                                  moveToNumpy<std::uint32_t>(std::move(level.ids), {n}));
          },
          py::arg("points"), py::arg("coarse_positions") = py::none(),
          "Reinserts the last-deleted records until `points` are present: (Cloud, original ids). "
          "With coarse_positions (an edited coarse level) the details follow its motion.")
      .def("__repr__", [](const MultiresolutionHierarchy& h) {
        return "<pointfan.Hierarchy " + std::to_string(h.totalPoints) + " points, " +
               std::to_string(h.coarse.size()) + " coarse>";
      });

  m.def(
      "reduce",
      [](const PointCloud& cloud, double keep, std::size_t points, py::object weights, int k,
         double maxAngleDeg, py::object mask, bool recordDetails, int threads, py::object progress,
         const std::string& rings) {
        ReductionOptions options;
        options.weights = weightsFromPython(weights);
        options.k = k;
        options.rings = parseReductionRings(rings);     // "rings = knn: must be angle or nearest"
        options.maxAngle = maxAngleDeg * M_PI / 180.0;  // checked by the core, as for the rings
        options.targetPoints = points;
        options.keepFraction = keep;
        options.mask = maskFromPython(mask, cloud.size(), "mask");
        options.recordDetails = recordDetails;
        options.threads = threads;
        options.progress = makeProgress(progress);
        ReductionResult r;
        {
          py::gil_scoped_release release;
          r = reducePointCloud(cloud, options);
        }
        py::dict out;
        out["points_in"] = cloud.size();
        out["points_out"] = r.cloud.size();
        out["cloud"] = std::move(r.cloud);
        const auto kept = static_cast<py::ssize_t>(r.keptIds.size());
        out["kept_ids"] = moveToNumpy<std::uint32_t>(std::move(r.keptIds), {kept});
        const auto deleted = static_cast<py::ssize_t>(r.deletionOrder.size());
        out["deletion_order"] = moveToNumpy<std::uint32_t>(std::move(r.deletionOrder), {deleted});
        if (recordDetails)
          out["hierarchy"] = std::move(r.hierarchy);
        else
          out["hierarchy"] = py::none();
        out["rings"] = ringsName(options.rings);
        out["ring_updates"] = r.ringUpdates;
        out["information_updates"] = r.informationUpdates;
        out["stale_entries"] = r.staleEntries;
        out["tree_rebuilds"] = r.treeRebuilds;
        out["batched_deletions"] = r.batchedDeletions;
        out["seconds"] = secondsDict(
            {{"neighbourhoods", r.secondsNeighbourhoods}, {"reduction", r.secondsReduction}});
        return out;
      },
      py::arg("cloud"), py::arg("keep") = 0.5, py::arg("points") = 0,
      py::arg("weights") = py::none(), py::arg("k") = ReductionOptions{}.k,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(), py::arg("mask") = py::none(),
      py::arg("record_details") = true, py::arg("threads") = 0, py::arg("progress") = py::none(),
      py::arg("rings") = ringsName(ReductionOptions{}.rings),
      "Section 5.1-5.2 reduction: deletes the point of least information content first until "
      "`points` (or the fraction `keep`) remain; records the hierarchy when record_details. "
      "rings: 'angle' (Section 3's angle criterion over the 3k nearest) or 'nearest' (the k "
      "nearest), as `pointfan reduce --rings`.");

  m.def(
      "refine",
      [](const PointCloud& cloud, double factor, py::object weights, int k, double maxAngleDeg,
         const std::string& rings, py::object progress) {
        RefinementOptions options;
        options.factor = factor;
        options.weights = weightsFromPython(weights);
        options.k = k;
        options.maxAngle = maxAngleDeg * M_PI / 180.0;
        options.rings = parseReductionRings(rings);  // "rings = knn: must be angle or nearest"
        options.progress = makeProgress(progress);
        RefinementResult r;
        const auto start = std::chrono::steady_clock::now();
        {
          py::gil_scoped_release release;
          r = refinePointCloud(cloud, options);
        }
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        py::dict out;
        out["points_in"] = cloud.size();
        out["points_out"] = r.cloud.size();
        out["cloud"] = std::move(r.cloud);
        out["inserted"] = r.inserted;
        out["retired"] = r.retired;
        out["rings"] = ringsName(options.rings);
        out["ring_updates"] = r.ringUpdates;
        out["information_updates"] = r.informationUpdates;
        out["seconds"] = secondsDict({{"refinement", seconds}});
        return out;
      },
      py::arg("cloud"), py::arg("factor") = RefinementOptions{}.factor,
      py::arg("weights") = py::none(), py::arg("k") = RefinementOptions{}.k,
      py::arg("max_angle_deg") = defaultMaxAngleDeg(),
      py::arg("rings") = ringsName(RefinementOptions{}.rings), py::arg("progress") = py::none(),
      "Section 5.3 refinement without details: inserts points where the information content is "
      "highest until factor times the points are present (the input points first, unchanged). "
      "rings: 'angle' (Section 3's angle criterion over the 3k nearest) or 'nearest' (the k "
      "nearest), as `pointfan refine --rings`.");

  m.def("parse_weights", [](const std::string& text) {
    const InformationWeights w = parseInformationWeights(text);
    py::dict d;
    d["d"] = w.d;
    d["p"] = w.p;
    d["c"] = w.c;
    d["u"] = w.u;
    d["colour"] = w.colour;
    return d;
  });

  m.def(
      "write_hierarchy",
      [](const std::filesystem::path& path, const MultiresolutionHierarchy& h) {
        py::gil_scoped_release release;
        writeHierarchy(path, h);
      },
      py::arg("path"), py::arg("hierarchy"), "Writes a .pfh file (atomically).");
  m.def(
      "read_hierarchy",
      [](const std::filesystem::path& path, std::size_t maxRecords) {
        HierarchyReadResult r;
        {
          py::gil_scoped_release release;
          r = readHierarchy(path, maxRecords);
        }
        py::dict info;
        info["records_in_header"] = r.recordsInHeader;
        info["records_missing"] = r.recordsMissing;
        info["warning"] = r.warning;
        return py::make_tuple(std::move(r.hierarchy), info);
      },
      py::arg("path"), py::arg("max_records") = SIZE_MAX,
      "Reads a .pfh file: (Hierarchy, dict with records_in_header, records_missing, warning).");

  m.def(
      "sample",
      [](const TriangleMesh& mesh, std::size_t n, std::uint64_t seed) {
        py::gil_scoped_release release;
        return sampleSurface(mesh, n, seed);
      },
      py::arg("mesh"), py::arg("n"), py::arg("seed") = 1,
      "n points uniformly by area on the mesh, with face (or interpolated) normals; repeatable.");

  m.def(
      "distance_to_fans",
      [](py::object points, const PointCloud& cloud, int k, int searchPoints, int threads) {
        PointCloud storage;
        const PointCloud& query = cloudArgument(points, storage);
        FanDistance d;
        {
          py::gil_scoped_release release;
          d = distanceToFans(query.positions, cloud, k, searchPoints, threads);
        }
        py::dict out;
        out["mean"] = d.mean;
        out["p95"] = d.p95;
        out["max"] = d.max;
        return out;
      },
      py::arg("points"), py::arg("cloud"), py::arg("k") = 8, py::arg("search_points") = 8,
      py::arg("threads") = 0,
      "Distance (mean, p95, max; model units) from points (Cloud or (n, 3) array) to the "
      "triangle fans of `cloud` (the reduction error of Figure 7).");

  m.def(
      "knn",
      [](py::object points, int k, int threads) {
        PointCloud storage;
        const PointCloud& cloud = cloudArgument(points, storage);
        KnnGraph g;
        {
          py::gil_scoped_release release;
          KnnIndex index(cloud.positions, threads);
          KnnOptions options;
          options.threads = threads;
          options.progress = makeProgress(py::none());
          g = index.allNearest(k, options);
        }
        const auto n = static_cast<py::ssize_t>(g.size());
        const auto kk = static_cast<py::ssize_t>(g.k);
        return py::make_tuple(moveToNumpy<std::uint32_t>(std::move(g.indices), {n, kk}),
                              moveToNumpy<double>(std::move(g.squaredDistances), {n, kk}));
      },
      py::arg("points"), py::arg("k"), py::arg("threads") = 0,
      "k nearest neighbours of every point: (indices (n, k) uint32, squared distances (n, k)); "
      "nearest first, ties by index, never the point itself.");

  m.def(
      "nearest_distances",
      [](py::object points, py::object queries, int k, int threads) {
        const auto q = rowsFromNumpy<double>(queries, "queries");
        std::vector<double> out;
        // A PointCloud's positions, or an array's rows without a copy (a chunk of the tiled
        // driver's scan: 48 MB of fresh pages).
        auto answer = [&](const Eigen::Vector3d* rows, std::size_t n) {
          py::gil_scoped_release release;
          out = queryNeighbourDistances(rows, n, q, k, threads);
        };
        if (py::isinstance<PointCloud>(points)) {
          const auto& cloud = points.cast<const PointCloud&>();
          answer(cloud.positions.data(), cloud.size());
        } else {
          const RowsView<double> rows(points, "points");
          answer(rows.data(), rows.size());
        }
        return moveToNumpy<double>(std::move(out), {py::ssize_t(q.size()), py::ssize_t(k)});
      },
      py::arg("points"), py::arg("queries"), py::arg("k"), py::arg("threads") = 0,
      "Distances (q, k) from each query position to its k nearest points (inf where there are "
      "fewer points); a query equal to a point finds it at distance 0.");
}

}  // namespace pf::python
