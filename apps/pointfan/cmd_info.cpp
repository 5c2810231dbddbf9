// pointfan info: what a point-cloud or mesh file holds (pointcloud/io.h).

#include "apps/pointfan/cli.h"

#include <iomanip>
#include <memory>
#include <ostream>

namespace pf::cli {

namespace {

struct InfoArgs {
  std::string file;
};

}  // namespace

void add_info_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<InfoArgs>();
  CLI::App* cmd = app.add_subcommand(
      "info", "What a file holds: points, faces, attributes, range grid, bounding box");
  cmd->add_option("FILE", args->file, "Input file (.ply, .off, .xyz, .pcd)")->required();
  cmd->callback([args, &cli] {
    cli.setAction([args, &cli] {
      const pointcloud::ReadResult r = cli.timed("read", [&] { return cli.read(args->file); });
      const pointcloud::PointCloud& c = r.mesh.vertices;
      auto& j = cli.json;
      j["file"] = args->file;
      j["format"] = r.format;
      j["points"] = c.size();
      j["faces"] = r.mesh.faces.size();
      j["has_normals"] = c.hasNormals();
      j["has_colors"] = c.hasColors();
      nlohmann::json scalars = nlohmann::json::array();
      for (const auto& s : c.scalars) scalars.push_back(s.name);
      j["scalars"] = scalars;
      j["comments"] = r.comments.size();
      if (c.rangeGrid) j["range_grid"] = {{"rows", c.rangeGrid->rows}, {"cols", c.rangeGrid->cols}};
      const pointcloud::BoundingBox box = pointcloud::boundingBox(c.positions);
      if (!box.empty()) {  // an empty cloud has no box: the keys are left out
        j["bbox_min"] = toJson(box.min);
        j["bbox_max"] = toJson(box.max);
      }

      std::ostream& out = cli.out();
      out << args->file << ": " << r.format << "\n"
          << "  points      " << c.size() << "\n"
          << "  faces       " << r.mesh.faces.size() << "\n"
          << "  normals     " << (c.hasNormals() ? "yes" : "no") << "\n"
          << "  colours     " << (c.hasColors() ? "yes" : "no") << "\n";
      if (!c.scalars.empty()) {
        out << "  scalars    ";
        for (const auto& s : c.scalars) out << " " << s.name << " (" << s.plyType << ")";
        out << "\n";
      }
      if (c.rangeGrid) {
        std::size_t seen = 0;
        for (auto p : c.rangeGrid->pixelToPoint) seen += p >= 0;
        out << "  range grid  " << c.rangeGrid->cols << " x " << c.rangeGrid->rows << " (" << seen
            << " pixels hold a point)\n";
      }
      if (!r.comments.empty()) out << "  comments    " << r.comments.size() << "\n";
      if (!box.empty()) {
        out << std::setprecision(9) << "  bbox        [" << box.min.x() << ", " << box.min.y()
            << ", " << box.min.z() << "] .. [" << box.max.x() << ", " << box.max.y() << ", "
            << box.max.z() << "]\n";
      }
      if (cli.dropInvalid) out << "  dropped     " << r.dropped << " non-finite vertices\n";
      return kOk;
    });
  });
}

}  // namespace pf::cli
