// pointfan convert: any supported format to any writable one, attributes kept (pointcloud/io.h).

#include "apps/pointfan/cli.h"

#include <algorithm>
#include <cctype>
#include <memory>
#include <ostream>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

struct ConvertArgs {
  std::string in;
  std::string out;
  bool ascii = false;
};

// Refuses an output that cannot be written before the (possibly long) read: the same checks
// the writer makes, so that the error comes at once and the input is never at risk.
void checkOutput(const fs::path& in, const fs::path& out) {
  const std::string name = out.string();
  std::string ext = out.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  if (ext != ".ply" && ext != ".off" && ext != ".xyz")
    throw InputError(name + ": cannot write format '" + out.extension().string() +
                     "' (supported: .ply .off .xyz)");
  std::error_code ec;
  if (fs::is_directory(out, ec)) throw InputError(name + ": is a directory");
  const fs::path dir = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  if (!fs::is_directory(dir, ec))
    throw InputError(name + ": folder " + dir.string() + " does not exist");
  if (fs::exists(out, ec) && fs::equivalent(in, out, ec))
    throw InputError(name + ": is the input file (inputs are never overwritten)");
}

}  // namespace

void add_convert_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<ConvertArgs>();
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Convert between formats (.ply .off .xyz .pcd in; .ply .off .xyz out), "
      "keeping normals, colours, scalars, faces and range grids where the output "
      "format has room for them");
  cmd->add_option("IN", args->in, "Input file (.ply, .off, .xyz, .pcd)")->required();
  cmd->add_option("OUT", args->out, "Output file (.ply, .off, .xyz)")->required();
  cmd->add_flag("--ascii", args->ascii, "Write PLY as ascii instead of binary little endian");
  cmd->callback([args, &cli] {
    cli.setAction([args, &cli] {
      requireInputFile(args->in);
      checkOutput(args->in, args->out);
      cli.declareOutput(args->out);
      const pointcloud::ReadResult r = cli.timed("read", [&] { return cli.read(args->in); });
      pointcloud::WriteOptions options;
      options.ascii = args->ascii;
      options.comments = r.comments;
      options.progress = cli.progress();
      cli.timed("write", [&] { pointcloud::writeFile(args->out, r.mesh, options); });
      auto& j = cli.json;
      j["in"] = args->in;
      j["out"] = args->out;
      j["format"] = r.format;
      j["points"] = r.mesh.vertices.size();
      j["faces"] = r.mesh.faces.size();
      cli.out() << args->in << " (" << r.format << ") -> " << args->out << ": "
                << r.mesh.vertices.size() << " points, " << r.mesh.faces.size() << " faces\n";
      return kOk;
    });
  });
}

}  // namespace pf::cli
