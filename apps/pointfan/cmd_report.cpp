// `pointfan report DIR --out OUT`: the report page rebuilt from the --json files (and the
// pictures and PLY files beside them) of earlier runs of evaluate, table1, merge, reconstruct
// and fans in DIR, so that users can report on their own data without the demo. The demo
// builds its own page through the same code (apps/pointfan/report_page.h).

#include "apps/pointfan/cli.h"
#include "apps/pointfan/report_page.h"

#include <unistd.h>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

struct ReportArgs {
  std::string dir;
  std::string out;
  std::string reference;
  std::string sweep;
  std::string figures;
  std::string title;
  bool noViewer = false;
};

constexpr const char* kFooter =
    R"(How DIR is searched: every *.json file in DIR and its folders (4 levels; hidden
folders, OUT, viewer/ and folders with their own page - index.html, report.html or
sweep.json - are skipped) is read and recognised by its keys, not its name:
  evaluate     candidates.NAME.{psnr|chamfer,...} and views; the one with most candidates
               is shown. Its pictures and NAME-distances.ply are looked for beside it, in
               DIR/eval, then in any folder searched.
  reconstruct  method, vertices, faces    } the timing of the evaluated candidate NAME=FILE
  fans         triangles, boundary_points } whose JSON is named NAME.json or FILE's stem.json
  table1       machine, rows, sizes (table1.svg beside it)
  merge        scans, points_out, converged
  reduce       fan_distance_mean, weights (--measure): weights d=1 alone and all 1 make the
               paper's Figure 7 when DIR/figure7/images holds its pictures
  pipeline     pipeline (the demo's pipeline.json: its steps and registration errors)
The candidates' files are looked for where evaluate was told, else by name in DIR or beside
its JSON; the reference as recorded (evaluate's "reference", the demo's pipeline.json) or
--reference. A .json file that is not valid JSON is an error; a DIR with none of these
results is an error (exit 2).
OUT gets report.html, report.json (summary per method: seconds, speedup, psnr, ssim,
chamfer, fscore, coverage), plots/, viewer/ and, when OUT is not DIR, a copy of every picture
the page shows, so that OUT can be copied elsewhere. A new OUT appears whole or not at all.)";

// Writes the page into a new folder beside `out` and renames it onto `out` at the end, so that a
// failure leaves no half-written OUT.
ReportResult writeIntoNewFolder(const ReportInputs& inputs, const fs::path& out,
                                const ReportOptions& options, Cli& cli) {
  const fs::path parent = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  const fs::path stage =
      parent / ("." + out.filename().string() + "." + std::to_string(getpid()) + ".pftmp");
  std::error_code ec;
  fs::remove_all(stage, ec);
  if (!fs::create_directory(stage, ec))
    throw InputError(out.string() + ": cannot create the folder (" + ec.message() + ")");
  cli.declareOutput(stage);
  try {
    ReportResult result = writeReport(inputs, stage, options);
    fs::rename(stage, out);
    return result;
  } catch (...) {
    fs::remove_all(stage, ec);
    throw;
  }
}

}  // namespace

void add_report_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<ReportArgs>();
  auto* cmd = app.add_subcommand("report", std::string(moduleCommandDescription("report")));
  cmd->add_option("DIR", args->dir, "Folder holding the results (searched; never changed)")
      ->required();
  cmd->add_option("--out", args->out,
                  "Output folder: report.html, report.json and what the page shows (may be DIR)")
      ->required();
  cmd->add_option("--reference", args->reference,
                  "The reference mesh shown in the viewer (default: the one evaluate recorded)");
  cmd->add_option("--sweep", args->sweep,
                  "A robustness sweep's folder (pointfan sweep --out) to link and show "
                  "(default: DIR/sweep when there)");
  cmd->add_option("--figures", args->figures,
                  "A folder of the paper's figures (pointfan figures --out) to link (default: "
                  "DIR/figures when there)");
  cmd->add_option("--title", args->title, "The page's title");
  cmd->add_flag("--no-viewer", args->noViewer, "Leave out the interactive 3D viewer");
  cmd->footer(kFooter);
  cmd->callback([args, &cli] {
    cli.setAction([args, &cli] {
      const ReportArgs& a = *args;
      const fs::path dir = a.dir, out = a.out;
      std::error_code ec;
      if (fs::exists(out, ec) && !fs::is_directory(out, ec))
        throw InputError(a.out + ": exists and is not a folder");
      FindOptions find;
      find.skip = out;
      find.reference = a.reference;
      find.sweep = a.sweep;
      find.figures = a.figures;
      for (const auto& [option, folder, file] : {std::tuple{"--sweep", &a.sweep, "sweep.json"},
                                                 std::tuple{"--figures", &a.figures, "index.html"}})
        if (!folder->empty() && !fs::is_regular_file(fs::path(*folder) / file, ec))
          throw InputError(*folder + ": no " + file + " (" + option +
                           " wants the folder of that "
                           "command's --out)");
      // Every input is read and checked before OUT is touched.
      const ReportInputs inputs = findReportInputs(dir, find);
      ReportOptions options;
      if (!a.title.empty()) options.title = a.title;
      options.viewer = !a.noViewer;
      options.progress = cli.progress();
      const ReportResult result = fs::is_directory(out, ec)
                                      ? writeReport(inputs, out, options)
                                      : writeIntoNewFolder(inputs, out, options, cli);
      cli.json["report"] = (out / "report.html").string();
      cli.json["summary"] = result.json["summary"];
      cli.json["sources"] = result.json["sources"];
      cli.json["copied"] = result.copied;
      cli.out() << "report: " << result.json["summary"].size() << " methods in the summary, "
                << result.copied << " pictures copied; written to "
                << (out / "report.html").string() << "\n";
      return kOk;
    });
  });
}

}  // namespace pf::cli
