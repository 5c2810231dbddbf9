// pointfan edit: Section 6.1 of Linsen (2001) — reduce to a level, edit the coarse cloud with
// the edits of JSON files, reinsert the details in their local frames.

#include "apps/pointfan/cli.h"

#include "pointcloud/editing.h"
#include "pointcloud/hierarchy.h"

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace pf::cli {

namespace {

struct EditArgs {
  std::string input;
  std::string out;
  double level = -1;  // unset
  std::vector<std::string> edits;
  std::string weights = "d=1,p=1,c=1,u=1,colour=1";
  int k = 8;
  bool ascii = false;
};

int runEdit(const EditArgs& a, Cli& cli) {
  requireInputFile(a.input);
  checkOutputPath(a.input, a.out);
  const bool hierarchy = std::filesystem::path(a.input).extension() == ".pfh";
  if (!hierarchy && a.level < 0)
    throw InputError("edit: give --level FRACTION, the fraction of the points to edit at");
  if (a.level >= 0 && !(a.level > 0 && a.level <= 1))
    throw InputError("--level " + std::to_string(a.level) + ": must be in (0, 1]");
  if (a.k < 1 || a.k > 255) throw InputError("--k " + std::to_string(a.k) + ": must be 1 to 255");
  std::vector<pointcloud::Edit> edits;
  for (const auto& file : a.edits) edits.push_back(pointcloud::readEdit(file));
  cli.declareOutput(a.out);

  pointcloud::EditResult r;
  std::size_t pointsIn = 0;
  if (hierarchy) {
    const auto read = cli.timed("read", [&] { return pointcloud::readHierarchy(a.input); });
    if (read.recordsMissing > 0)
      throw InputError(a.input + ": " + read.warning + "; " + std::to_string(read.recordsMissing) +
                       " records missing");
    pointsIn = read.hierarchy.totalPoints;
    r = pointcloud::editHierarchy(read.hierarchy, a.level < 0 ? 0.0 : a.level, edits, cli.threads);
  } else {
    const pointcloud::PointCloud cloud =
        cli.timed("read", [&] { return cli.read(a.input); }).mesh.vertices;
    pointsIn = cloud.size();
    pointcloud::EditOptions o;
    o.reduction.weights = pointcloud::parseInformationWeights(a.weights);
    o.reduction.k = a.k;
    o.threads = cli.threads;
    o.progress = cli.progress();
    r = pointcloud::editPointCloud(cloud, a.level, edits, o);
  }
  cli.time("reduction", r.secondsReduction);
  cli.time("edit", r.secondsEdit);
  cli.time("reinsertion", r.secondsReinsertion);
  pointcloud::WriteOptions w;
  w.ascii = a.ascii;
  w.progress = cli.progress();
  w.comments = {"pointfan edit level=" + std::to_string(a.level)};
  cli.timed("write", [&] {
    pointcloud::writeFile(a.out, pointcloud::TriangleMesh{r.cloud, {}}, w);
  });
  cli.json["points_in"] = pointsIn;
  cli.json["points_out"] = r.cloud.size();
  cli.json["level_points"] = r.levelPoints;
  cli.json["moved_points"] = r.movedPoints;
  cli.json["edits"] = a.edits.size();
  cli.out() << a.out << ": " << r.cloud.size() << " points; " << r.movedPoints << " of "
            << r.levelPoints << " points of the edited level moved\n";
  return kOk;
}

}  // namespace

void add_edit_command(CLI::App& app, Cli& cli) {
  auto a = std::make_shared<EditArgs>();
  CLI::App* cmd = app.add_subcommand(
      "edit",
      "Multiresolution editing (Linsen 2001, Section 6.1): reduce the cloud to --level, move "
      "that level by the edits (JSON files, see CLI.md), reinsert the deleted points with their "
      "detail vectors in local frames");
  cmd->add_option("input", a->input,
                  "Point cloud (.ply, .off, .xyz, .pcd) or hierarchy (.pfh, edited at its coarse "
                  "level unless --level is given)")
      ->required();
  cmd->add_option("--level", a->level,
                  "Fraction of the points of the level that is edited, in (0, 1], e.g. 0.03");
  cmd->add_option("--edit", a->edits,
                  "Edit file (JSON: transform | rotation | handles, region, falloff); several "
                  "are applied in order")
      ->required();
  cmd->add_option("--out", a->out, "Edited cloud (.ply, .off, .xyz)")->required();
  cmd->add_option("--weights", a->weights, "Weights of the information content of the reduction")
      ->capture_default_str();
  cmd->add_option("--k", a->k, "Neighbours per point of the reduction")->capture_default_str();
  cmd->add_flag("--ascii", a->ascii, "Write ascii PLY instead of binary");
  cmd->callback([a, &cli] { cli.setAction([a, &cli] { return runEdit(*a, cli); }); });
}

}  // namespace pf::cli
