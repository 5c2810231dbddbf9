// `pointfan figures --out DIR`: the figures of Linsen (2001) regenerated on today's data, as
// DIR/index.html (each figure beside the paper's caption and the numbers behind it), the images
// beside it and DIR/figures.json. The figures are made by the library calls directly, one
// function each (apps/pointfan/paper_figures.h).

#include "apps/pointfan/cli.h"
#include "apps/pointfan/paper_figures.h"
#include "apps/pointfan/report.h"

#include "pointcloud/atomic_file.h"

#include <cstdlib>
#include <memory>

namespace pf::cli {

namespace {

namespace fs = std::filesystem;
using figures::Figure;
using figures::FigureInputs;

struct FiguresArgs {
  std::string out;
  std::string data;      // the default data (its meshes/ folder); empty = defaultDataDir()
  std::string stanford;  // the Stanford bunny scans' folder; empty = the shared data's
  bool noStanford = false;
  bool quick = false;
  std::vector<std::string> only;
};

struct FigureMaker {
  const char* id;
  Figure (*make)(const FigureInputs&);
};
constexpr FigureMaker kFigures[] = {
    {"1", figures::figure1},   {"2", figures::figure2},   {"3", figures::figure3},
    {"5", figures::figure5},   {"7", figures::figure7},   {"8", figures::figure8},
    {"11", figures::figure11}, {"12", figures::figure12}, {"13", figures::figure13},
    {"14", figures::figure14}, {"15", figures::figure15},
};

// The Stanford bunny's scans folder (bun.conf, bun000.ply, bun045.ply): --stanford, else
// $PF_SHARED_DATA_DIR/stanford-bunny/data, else the build's shared data; empty when absent.
fs::path stanfordFolder(const FiguresArgs& a) {
  auto complete = [](const fs::path& dir) {
    return fs::is_regular_file(dir / "bun.conf") && fs::is_regular_file(dir / "bun000.ply") &&
           fs::is_regular_file(dir / "bun045.ply");
  };
  if (a.noStanford) return {};
  if (!a.stanford.empty()) {
    if (!complete(a.stanford))
      throw InputError(a.stanford +
                       ": not the Stanford bunny's scans (bun.conf, bun000.ply and "
                       "bun045.ply)");
    return a.stanford;
  }
  std::vector<fs::path> dirs;
  if (const char* env = std::getenv("PF_SHARED_DATA_DIR"); env && *env) dirs.emplace_back(env);
#ifdef PF_SHARED_DATA_DIR
  dirs.emplace_back(PF_SHARED_DATA_DIR);
#endif
  for (const auto& d : dirs)
    if (complete(d / "stanford-bunny/data"))
      return (fs::absolute(d) / "stanford-bunny/data").lexically_normal();
  return {};
}

// Whether `inner` is `outer` or lies inside it.
bool within(const fs::path& inner, const fs::path& outer) {
  std::error_code ec;
  const fs::path a = fs::weakly_canonical(fs::absolute(inner), ec);
  const fs::path b = fs::weakly_canonical(fs::absolute(outer), ec);
  auto i = a.begin();
  for (auto j = b.begin(); j != b.end(); ++j, ++i) {
    if (j->empty()) continue;
    if (i == a.end() || *i != *j) return false;
  }
  return true;
}

int runFigures(const FiguresArgs& a, Cli& cli) {
  FigureInputs in;
  in.meshes = fs::path(a.data.empty() ? defaultDataDir() : a.data) / "meshes";
  if (!fs::is_regular_file(in.meshes / "bunny00.off"))
    throw InputError((in.meshes / "bunny00.off").string() +
                     ": no such file (the default data: run scripts/setup, or give --data)");
  in.stanford = stanfordFolder(a);
  for (const auto& input : {in.meshes, in.stanford})
    if (!input.empty() && within(a.out, input))
      throw InputError(a.out + ": is inside the input folder " + input.string() +
                       "; choose another folder");
  for (const auto& id : a.only) {
    bool known = false;
    for (const auto& f : kFigures) known = known || id == f.id;
    if (!known) throw InputError("--only " + id + ": no such figure (1, 2, 3, 5, 7, 8, 11-15)");
  }
  in.out = a.out;
  in.quick = a.quick;
  in.threads = cli.threads;
  in.seed = cli.seed;
  std::error_code ec;
  fs::create_directories(in.out, ec);
  if (!fs::is_directory(in.out)) throw InputError(a.out + ": cannot create the folder");
  cli.declareOutput(in.out);

  std::vector<Figure> made;
  std::size_t failed = 0;
  for (std::size_t i = 0; i < std::size(kFigures); ++i) {
    const auto& maker = kFigures[i];
    if (!a.only.empty() && std::find(a.only.begin(), a.only.end(), maker.id) == a.only.end())
      continue;
    reportProgress(cli.progress(), "figure " + std::string(maker.id),
                   double(i) / double(std::size(kFigures)));
    const auto start = std::chrono::steady_clock::now();
    Figure f;
    try {
      f = maker.make(in);
    } catch (const Cancelled&) {
      throw;
    } catch (const std::exception& e) {
      // One figure that cannot be made leaves the others; the page says why, the exit code is 1.
      f = Figure{};
      f.id = maker.id;
      f.error = e.what();
      ++failed;
    }
    f.seconds = figures::secondsSince(start);
    cli.out() << "figure " << f.id << ": "
              << (f.error.empty() ? std::to_string(f.panels.size()) + " images" : f.error) << " ("
              << f.seconds << " s)\n";
    made.push_back(std::move(f));
  }
  reportProgress(cli.progress(), "figures", 1.0);
  const std::string dataNote =
      "Data: CGAL's demo meshes in " + in.meshes.string() +
      (in.stanford.empty() ? "; the Stanford scans were not found, so Figure 15 merges two "
                             "virtual scans."
                           : "; the Stanford bunny scans in " + in.stanford.string() + ".") +
      (a.quick ? " Quick mode: fewer points and smaller images." : "");
  const nlohmann::json j = figuresJson(made);
  pointcloud::writeTextFileAtomically(in.out / "figures.json", j.dump(2) + "\n");
  pointcloud::writeTextFileAtomically(in.out / "index.html", figuresPageHtml(made, dataNote));
  cli.json["figures"] = j;
  cli.json["quick"] = a.quick;
  cli.json["stanford"] = !in.stanford.empty();
  cli.json["page"] = (in.out / "index.html").string();
  cli.out() << "figures: " << made.size() - failed << " of " << made.size() << " made; page "
            << (in.out / "index.html").string() << "\n";
  return failed == 0 ? kOk : kFailed;
}

}  // namespace

void add_figures_command(CLI::App& app, Cli& cli) {
  auto args = std::make_shared<FiguresArgs>();
  auto* cmd = app.add_subcommand("figures", std::string(moduleCommandDescription("figures")));
  cmd->add_option("--out", args->out, "Output folder (created): index.html, figures.json, images")
      ->required();
  cmd->add_option("--data", args->data,
                  "The default data's folder, holding meshes/ (default: the set-up's, or "
                  "$PF_DATA_DIR)");
  cmd->add_option("--stanford", args->stanford,
                  "The Stanford bunny's scans (bun.conf, bun000.ply, bun045.ply) for Figure 15 "
                  "(default: $PF_SHARED_DATA_DIR/stanford-bunny/data or the build's shared data)");
  cmd->add_flag("--no-stanford", args->noStanford,
                "Figure 15 from two virtual scans even where the Stanford scans are");
  cmd->add_flag("--quick", args->quick, "A quarter of the points and 200-pixel images");
  cmd->add_option("--only", args->only, "Only these figures (e.g. 1,7,15)")->delimiter(',');
  cmd->callback([args, &cli] { cli.setAction([args, &cli] { return runFigures(*args, cli); }); });
}

}  // namespace pf::cli
