// Every bad input of the corpus (tests/data/bad/) through every `pointfan` command that reads
// it: exit code 2, exactly one stderr line `pointfan: error: FILE: ...` naming the file and
// saying what is wrong, nothing left in the output folder (neither the output nor a temporary
// file) and the input untouched. Also outputs that cannot be written (a missing folder, a
// folder in the way) and a disk that fills up mid-write. Commands of modules left out of this
// build (merge, reconstruct, render, evaluate, ...) are run only where `pointfan --help` lists
// them.

#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/resource.h>
#include <sys/stat.h>

#include <algorithm>
#include <csignal>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

namespace pf::test {
namespace {

namespace fs = std::filesystem;

const fs::path kCorpus = fs::path(PF_SOURCE_DIR) / "tests" / "data" / "bad";
/// Stands in a command's arguments for the corpus file where it is not the first input.
const std::string kEditSlot = "@BAD_EDIT@";

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Every entry below `dir`, recursively (a command that made a sub-folder left something too).
std::vector<std::string> folderContents(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    names.push_back(fs::relative(e.path(), dir).string());
  std::sort(names.begin(), names.end());
  return names;
}

/// Checks the one-line error naming `file` and containing `fragment`. The file is followed by
/// ':' (": what" for most readers, ":LINE: what" for the .conf reader).
void expectOneLineError(const RunResult& r, const std::string& file, const std::string& fragment,
                        int exitCode = 2) {
  EXPECT_EQ(r.exitCode, exitCode) << r.err;
  const std::string prefix = "pointfan: error: " + file + ":";
  EXPECT_EQ(r.err.rfind(prefix, 0), 0u) << "stderr: " << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "exactly one line: " << r.err;
  EXPECT_NE(r.err.find(fragment), std::string::npos) << "stderr: " << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

/// What a corpus file stands for, and so which commands read it.
enum class Kind {
  Cloud,      ///< a point cloud or mesh (.ply, .off, .xyz, .pcd, or not one of them)
  Hierarchy,  ///< a .pfh multiresolution hierarchy
  Conf,       ///< a Stanford .conf file
  Edit,       ///< an edit JSON of `pointfan edit`
};

struct Bad {
  const char* file;
  const char* fragment;  // part of the message that says what is wrong
  Kind kind = Kind::Cloud;
  /// The file the message names when it is not the corpus file itself (relative to the corpus:
  /// a .conf naming a scan that does not exist).
  const char* named = nullptr;
};

const Bad kCases[] = {
    {"empty.ply", "empty file"},
    {"not_ply.ply", "not a PLY file"},
    {"folder.ply", "is a directory"},
    {"truncated_header.ply", "truncated in header"},
    {"truncated_body.ply", "header declares 2 vertices but the file holds at most 1"},
    {"truncated_big_endian.ply", "header declares 3 vertices but the file holds at most 2"},
    {"truncated_ascii.ply", "truncated in vertex 1"},
    {"count_too_large.ply", "header declares 1000000 vertices but the file holds at most"},
    {"face_count_too_large.ply", "header declares 50 faces but the file holds at most"},
    {"huge_count.ply", "header declares 1000000000000000 vertices but the file holds at most 2"},
    {"huge_face_count.ply", "header declares 1000000000000000 faces but the file holds at most 0"},
    {"nan.ply", "vertex 1: coordinate is not finite (nan)"},
    {"inf_binary.ply", "vertex 1: coordinate is not finite (inf)"},
    {"face_index.ply", "face 0: vertex index 99 out of range (2 vertices)"},
    {"face_two_vertices.ply", "face 0: has 2 vertices"},
    {"mixed_line_endings.ply", "mixes CRLF and LF line endings"},
    {"wrong_type.ply", "unknown property type 'flaot'"},
    {"list_coordinate.ply", "vertex property x is a list"},
    {"float_list_count.ply", "is not an integer type"},
    {"unknown_format.abc", "unknown format '.abc' (supported: .ply .off .xyz .pcd)"},
    {"count_too_large.off", "header declares 1000 vertices but the file holds at most"},
    {"face_count_wraps.off",
     "header declares 3883139815726120959 faces but the file holds at most"},
    {"negative_count.off", "line 2: expected the counts"},
    {"negative_face_count.off", "line 2: expected the counts"},
    {"face_index.off", "face 0: vertex index 5 out of range (3 vertices)"},
    {"nan.off", "vertex 1: coordinate is not finite (nan)"},
    {"mixed_columns.xyz", "line 2: 6 columns, but earlier lines have 3"},
    {"not_a_number.xyz", "line 2: 'five' is not a number"},
    {"nan.xyz", "vertex 1: coordinate is not finite (nan)"},
    {"truncated.pcd", "header declares 2 points but the file holds at most 1"},
    {"huge_count.pcd", "header declares 1000000000000000 points"},
    {"corrupt_compressed.pcd", "the compressed block is corrupt"},
    {"fields_size_mismatch.pcd", "SIZE"},
    {"wrong_size.pcd", "SIZE"},
    {"bad_magic.pfh", "not a .pfh file", Kind::Hierarchy},
    {"truncated.pfh", "truncated in the coarse level", Kind::Hierarchy},
    {"damaged_header.pfh", "header checksum mismatch", Kind::Hierarchy},
    // Found by fuzz_pfh: a header announcing 4e9 points for 3 coarse + 1 record made the reader
    // allocate and clear 4 GB before anything else.
    {"count_mismatch.pfh", "damaged header (counts 4000000000 = 3 + 1", Kind::Hierarchy},
    {"malformed.conf", "2: bmesh tz is not a finite number: 'zero'", Kind::Conf},
    {"zero_quaternion.conf", "1: bmesh scan.ply: zero quaternion", Kind::Conf},
    {"missing_scan.conf", "no such file", Kind::Conf, "no_such_scan.ply"},
    {"short_transform.json", "transform", Kind::Edit},
};

/// The commands of this build, from `pointfan --help` (CLI11 lists them under "SUBCOMMANDS:").
const std::set<std::string>& builtCommands() {
  static const std::set<std::string> commands = [] {
    const RunResult r = runPointfan({"--help"});
    std::set<std::string> names;
    std::istringstream lines(r.out);
    std::string line;
    bool inList = false;
    while (std::getline(lines, line)) {
      std::string upper = line;
      for (char& c : upper) c = char(std::toupper(static_cast<unsigned char>(c)));
      if (upper.rfind("SUBCOMMANDS:", 0) == 0) {
        inList = true;
        continue;
      }
      if (!inList) continue;
      std::istringstream words(line);
      std::string name;
      if (line.rfind("  ", 0) == 0 && (words >> name)) names.insert(name);
    }
    return names;
  }();
  return commands;
}

bool built(const std::string& command) {
  return builtCommands().count(command) > 0;
}

/// Small good inputs the commands combine with the bad one (a second scan, a reference, ...).
struct GoodInputs {
  TempDir dir;
  fs::path cloud = dir / "good.ply";      // an 8 x 8 grid, ascii PLY
  fs::path edit = dir / "edit.json";      // the identity transform
  fs::path hierarchy = dir / "good.pfh";  // of `cloud`, by pointfan reduce --hierarchy
  fs::path mesh = dir / "mesh.ply";       // the grid triangulated: a reference for evaluate
  GoodInputs() {
    {
      std::ofstream f(mesh);
      f << "ply\nformat ascii 1.0\nelement vertex 64\nproperty float x\nproperty float y\n"
           "property float z\nelement face 98\nproperty list uchar int vertex_indices\n"
           "end_header\n";
      for (int i = 0; i < 64; ++i) f << i % 8 << ' ' << i / 8 << " 0\n";
      for (int y = 0; y < 7; ++y)
        for (int x = 0; x < 7; ++x) {
          const int a = 8 * y + x;
          f << "3 " << a << ' ' << a + 1 << ' ' << a + 9 << "\n3 " << a << ' ' << a + 9 << ' '
            << a + 8 << "\n";
        }
    }
    {
      std::ofstream f(cloud);
      f << "ply\nformat ascii 1.0\nelement vertex 64\nproperty float x\nproperty float y\n"
           "property float z\nend_header\n";
      for (int i = 0; i < 64; ++i) f << i % 8 << ' ' << i / 8 << ' ' << 0.01 * (i % 5) << "\n";
    }
    std::ofstream(edit) << R"({"transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]})"
                        << "\n";
    const RunResult r =
        runPointfan({"reduce", cloud.string(), "--out", (dir / "coarse.ply").string(), "--keep",
                     "0.5", "--hierarchy", hierarchy.string()});
    EXPECT_EQ(r.exitCode, 0) << r.err;
  }
};

/// One command run on a bad input: its name and its arguments for input `in`, writing into the
/// folder `out`.
struct Command {
  const char* name;
  Kind kind;
  std::function<std::vector<std::string>(const std::string& in, const fs::path& out,
                                         const GoodInputs& good)>
      args;
};

std::vector<Command> commands() {
  using Args = std::vector<std::string>;
  auto file = [](const fs::path& out) { return (out / "out.ply").string(); };
  return {
      {"info", Kind::Cloud,
       [](auto& in, auto&, auto&) {
         return Args{"info", in};
       }},
      {"convert", Kind::Cloud,
       [=](auto& in, auto& out, auto&) {
         return Args{"convert", in, file(out)};
       }},
      {"fans", Kind::Cloud,
       [=](auto& in, auto& out, auto&) {
         return Args{"fans", in, "--out", file(out)};
       }},
      {"normals", Kind::Cloud,
       [=](auto& in, auto& out, auto&) {
         return Args{"normals", in, "--out", file(out)};
       }},
      {"smooth", Kind::Cloud,
       [=](auto& in, auto& out, auto&) {
         return Args{"smooth", in, "--out", file(out)};
       }},
      {"reduce", Kind::Cloud,
       [=](auto& in, auto& out, auto&) {
         return Args{"reduce", in,    "--out",       file(out),
                     "--keep", "0.5", "--hierarchy", (out / "h.pfh").string()};
       }},
      {"refine", Kind::Cloud,
       [=](auto& in, auto& out, auto&) {
         return Args{"refine", in, "--factor", "2", "--out", file(out)};
       }},
      {"sample", Kind::Cloud,
       [=](auto& in, auto& out, auto&) {
         return Args{"sample", in, "--points", "10", "--out", file(out)};
       }},
      {"merge", Kind::Cloud,
       [=](auto& in, auto& out, auto& good) {
         return Args{"merge", in, good.cloud.string(), "--out", file(out)};
       }},
      {"reconstruct", Kind::Cloud,
       [=](auto& in, auto& out, auto&) {
         return Args{"reconstruct", in, "--method", "cgal-poisson", "--out", file(out)};
       }},
      {"render", Kind::Cloud,
       [](auto& in, auto& out, auto&) {
         return Args{"render", in, "--out", (out / "render").string()};
       }},
      {"evaluate", Kind::Cloud,
       [](auto& in, auto& out, auto& good) {
         return Args{"evaluate",  "--reference", good.mesh.string(),     "--candidate",
                     "bad=" + in, "--out",       (out / "eval").string()};
       }},
      {"edit", Kind::Cloud,
       [=](auto& in, auto& out, auto& good) {
         return Args{"edit",  in,       "--level", "0.5", "--edit", good.edit.string(),
                     "--out", file(out)};
       }},
      {"csg", Kind::Cloud,
       [=](auto& in, auto& out, auto& good) {
         return Args{"csg", in, good.cloud.string(), "--op", "union", "--out", file(out)};
       }},
      {"refine", Kind::Hierarchy,
       [=](auto& in, auto& out, auto&) {
         return Args{"refine", in, "--out", file(out)};
       }},
      {"edit", Kind::Hierarchy,
       [=](auto& in, auto& out, auto& good) {
         return Args{"edit",  in,       "--level", "0.5", "--edit", good.edit.string(),
                     "--out", file(out)};
       }},
      {"filter", Kind::Hierarchy,
       [=](auto& in, auto& out, auto&) {
         return Args{"filter", in, "--out", file(out), "--low-pass", "0.5"};
       }},
      {"merge", Kind::Conf,
       [=](auto& in, auto& out, auto&) {
         return Args{"merge", "--conf", in, "--out", file(out)};
       }},
      {"edit", Kind::Edit,
       [=](auto&, auto& out, auto& good) {
         return Args{"edit",   good.cloud.string(), "--level", "0.5",
                     "--edit", kEditSlot,           "--out",   file(out)};
       }},
  };
}

TEST(BadInput, HelpListsTheCoreCommands) {
  // The commands without a module beyond the core are in every build.
  for (const char* c :
       {"info", "convert", "fans", "normals", "smooth", "reduce", "refine", "sample"})
    EXPECT_TRUE(built(c)) << c << " missing from pointfan --help";
}

TEST(BadInput, CorpusIsSmallAndComplete) {
  std::set<std::string> listed;
  for (const auto& c : kCases) listed.insert(c.file);
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(kCorpus)) {
    const std::string name = e.path().filename().string();
    if (name == "README.md") continue;
    ++files;
    EXPECT_TRUE(listed.count(name)) << name << ": every corpus file has a case below";
    if (e.is_regular_file()) {
      EXPECT_LT(fs::file_size(e.path()), 1024u) << e.path() << ": the corpus is hand-made and tiny";
    }
  }
  EXPECT_EQ(files, std::size(kCases));
}

TEST(BadInput, EveryCommandRefusesEveryCorpusFile) {
  const GoodInputs good;
  const std::string goodBefore = readBytes(good.cloud);
  std::size_t runs = 0;
  for (const Bad& c : kCases) {
    const fs::path in = kCorpus / c.file;
    const std::string named = c.named ? (kCorpus / c.named).string() : in.string();
    const std::string before = fs::is_regular_file(in) ? readBytes(in) : "";
    for (const Command& command : commands()) {
      if (command.kind != c.kind || !built(command.name)) continue;
      SCOPED_TRACE(std::string(c.file) + " through " + command.name);
      TempDir out;
      std::vector<std::string> args = command.args(in.string(), out.path(), good);
      for (auto& a : args)
        if (a == kEditSlot) a = in.string();
      expectOneLineError(runPointfan(args), named, c.fragment);
      EXPECT_TRUE(folderContents(out.path()).empty()) << "left behind in the output folder";
      if (fs::is_regular_file(in)) {
        EXPECT_EQ(readBytes(in), before) << "the input was touched";
      }
      ++runs;
    }
  }
  EXPECT_EQ(readBytes(good.cloud), goodBefore);
  EXPECT_GE(runs, std::size(kCases)) << "every file went through at least one command";
}

TEST(BadInput, DropInvalidAcceptsNonFiniteVerticesAndCountsThem) {
  for (const char* file : {"nan.ply", "inf_binary.ply", "nan.off", "nan.xyz"}) {
    SCOPED_TRACE(file);
    TempDir out;
    const auto r = runPointfan({"convert", "--drop-invalid", "--json", "-",
                                (kCorpus / file).string(), (out / "ok.ply").string()});
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j.at("dropped").get<int>(), 1);
    EXPECT_EQ(j.at("points").get<int>(), file == std::string("nan.off") ? 2 : 1);
    EXPECT_TRUE(fs::exists(out / "ok.ply"));
    const auto info =
        runPointfan({"info", "--drop-invalid", "--json", "-", (kCorpus / file).string()});
    ASSERT_EQ(info.exitCode, 0) << info.err;
    EXPECT_EQ(nlohmann::json::parse(info.out).at("dropped").get<int>(), 1);
  }
}

TEST(BadInput, MissingFileAndDirectoryAsInput) {
  TempDir dir;
  const std::string missing = (dir / "missing.ply").string();
  expectOneLineError(runPointfan({"info", missing}), missing, "no such file");
  expectOneLineError(runPointfan({"convert", missing, (dir / "o.ply").string()}), missing,
                     "no such file");
  expectOneLineError(
      runPointfan({"refine", (dir / "missing.pfh").string(), "--out", (dir / "o.ply").string()}),
      (dir / "missing.pfh").string(), "no such file");
  fs::create_directory(dir / "folder.ply");
  const std::string folder = (dir / "folder.ply").string();
  expectOneLineError(runPointfan({"info", folder}), folder, "is a directory");
  expectOneLineError(runPointfan({"convert", folder, (dir / "o.ply").string()}), folder,
                     "is a directory");
  fs::create_directory(dir / "folder.pfh");
  const std::string pfh = (dir / "folder.pfh").string();
  expectOneLineError(runPointfan({"refine", pfh, "--out", (dir / "o.ply").string()}), pfh,
                     "is a directory");
  EXPECT_EQ(folderContents(dir.path()), (std::vector<std::string>{"folder.pfh", "folder.ply"}))
      << "nothing written beside the inputs";
}

/// The arguments of every built command that writes a file, reading the good cloud and writing
/// `out`.
std::vector<std::pair<std::string, std::vector<std::string>>> writers(const GoodInputs& good,
                                                                      const std::string& out) {
  const std::string in = good.cloud.string();
  std::vector<std::pair<std::string, std::vector<std::string>>> all = {
      {"convert", {"convert", in, out}},
      {"fans", {"fans", in, "--out", out}},
      {"normals", {"normals", in, "--out", out}},
      {"smooth", {"smooth", in, "--out", out}},
      {"reduce", {"reduce", in, "--out", out, "--keep", "0.5"}},
      {"refine", {"refine", in, "--factor", "1.5", "--out", out}},
      {"refine", {"refine", good.hierarchy.string(), "--level", "1", "--out", out}},
      {"edit", {"edit", in, "--level", "0.5", "--edit", good.edit.string(), "--out", out}},
      {"filter", {"filter", good.hierarchy.string(), "--low-pass", "0.5", "--out", out}},
  };
  std::vector<std::pair<std::string, std::vector<std::string>>> present;
  for (auto& w : all)
    if (built(w.first)) present.push_back(std::move(w));
  return present;
}

TEST(BadInput, UnwritableOutputsLeaveTheInputUntouched) {
  TempDir dir;
  const fs::path in = dir / "in.ply";
  {
    std::ofstream f(in, std::ios::binary);
    f << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n1 2 3\n";
  }
  const std::string before = readBytes(in);
  // Tests run as root: permission bits would not stop a write, so use paths that cannot be made.
  const std::string noFolder = (dir / "no" / "such" / "out.ply").string();
  expectOneLineError(runPointfan({"convert", in.string(), noFolder}), noFolder, "does not exist");
  fs::create_directory(dir / "isfolder.ply");
  const std::string isFolder = (dir / "isfolder.ply").string();
  expectOneLineError(runPointfan({"convert", in.string(), isFolder}), isFolder, "is a directory");
  const std::string underFile = (in / "out.ply").string();  // a file used as a folder
  expectOneLineError(runPointfan({"convert", in.string(), underFile}), underFile, "does not exist");
  const std::string pcd = (dir / "out.pcd").string();
  expectOneLineError(runPointfan({"convert", in.string(), pcd}), pcd, "cannot write format '.pcd'");
  expectOneLineError(runPointfan({"convert", in.string(), in.string()}), in.string(),
                     "is the input file");
  EXPECT_EQ(readBytes(in), before);
  EXPECT_EQ(folderContents(dir.path()).size(), 2u);  // in.ply and isfolder.ply only
  EXPECT_TRUE(fs::is_empty(dir / "isfolder.ply"));
}

TEST(BadInput, EveryWriterRefusesAnUnwritableOutput) {
  const GoodInputs good;
  const std::string before = readBytes(good.cloud);
  TempDir dir;
  fs::create_directory(dir / "isfolder.ply");
  const std::string noFolder = (dir / "no" / "such" / "out.ply").string();
  const std::string isFolder = (dir / "isfolder.ply").string();
  for (const auto& [name, args] : writers(good, noFolder)) {
    SCOPED_TRACE(name);
    expectOneLineError(runPointfan(args), noFolder, "does not exist");
  }
  for (const auto& [name, args] : writers(good, isFolder)) {
    SCOPED_TRACE(name);
    expectOneLineError(runPointfan(args), isFolder, "is a directory");
  }
  EXPECT_EQ(readBytes(good.cloud), before);
  EXPECT_EQ(folderContents(dir.path()), std::vector<std::string>{"isfolder.ply"});
}

TEST(BadInput, AnOutputThatIsNotARegularFileIsNotReplaced) {
  // `pointfan convert in.ply /dev/full` run as root must not replace the device with a regular
  // file (the temporary file is renamed onto the destination); a FIFO in a temporary folder
  // stands for the device here, harmlessly. Exit 2 and one line naming it.
  const GoodInputs good;
  TempDir dir;
  const fs::path fifo = dir / "fifo.ply";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  for (const auto& [name, args] : writers(good, fifo.string())) {
    SCOPED_TRACE(name);
    const RunResult r = runPointfan(args);
    EXPECT_EQ(r.exitCode, 2) << r.err;
    EXPECT_EQ(r.err.rfind("pointfan: error: " + fifo.string() + ":", 0), 0u) << r.err;
    EXPECT_TRUE(fs::is_fifo(fifo)) << "the FIFO was replaced by a regular file";
    if (!fs::is_fifo(fifo)) {  // put it back for the next writer
      fs::remove(fifo);
      ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
    }
  }
  EXPECT_EQ(folderContents(dir.path()), std::vector<std::string>{"fifo.ply"});
}

/// Limits the size of files this process and its children may write (RLIMIT_FSIZE, soft limit
/// only, so it can be lifted again) and ignores SIGXFSZ, so that a write beyond the limit fails
/// with EFBIG as on a full disk instead of killing the writer. Pipes are not affected.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &saved_);
    rlimit limited = saved_;
    limited.rlim_cur = bytes;
    previousHandler_ = std::signal(SIGXFSZ, SIG_IGN);
    setrlimit(RLIMIT_FSIZE, &limited);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &saved_);
    std::signal(SIGXFSZ, previousHandler_);
  }

 private:
  rlimit saved_{};
  void (*previousHandler_)(int) = SIG_DFL;
};

TEST(BadInput, ADiskThatFillsUpMidWriteLeavesNoPartialFile) {
  // A 40 x 40 grid written as binary PLY is 19 KB and more (with normals), as are the levels of
  // its hierarchy: a 4 KB limit stops every writer in the middle of its output.
  TempDir inputs;
  const fs::path in = inputs / "grid.ply";
  {
    std::ofstream f(in);
    f << "ply\nformat ascii 1.0\nelement vertex 1600\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n";
    for (int i = 0; i < 1600; ++i) f << i % 40 << ' ' << i / 40 << ' ' << 0.01 * (i % 7) << "\n";
  }
  const std::string before = readBytes(in);
  GoodInputs good;
  good.cloud = in;
  good.hierarchy = inputs / "grid.pfh";
  const RunResult reduced =
      runPointfan({"reduce", in.string(), "--out", (inputs / "coarse.ply").string(), "--keep",
                   "0.5", "--hierarchy", good.hierarchy.string()});
  ASSERT_EQ(reduced.exitCode, 0) << reduced.err;
  for (std::size_t i = 0; i < writers(good, "").size(); ++i) {
    TempDir out;
    const std::string target = (out / "out.ply").string();
    const auto [name, args] = writers(good, target)[i];
    SCOPED_TRACE(name);
    RunResult r;
    {
      const FileSizeLimit limit(4096);
      r = runPointfan(args);
    }
    EXPECT_TRUE(r.exitCode == 1 || r.exitCode == 2) << r.exitCode << ": " << r.err;
    EXPECT_EQ(r.err.rfind("pointfan: error: " + target + ":", 0), 0u) << r.err;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "exactly one line: " << r.err;
    EXPECT_NE(r.err.find("write failed"), std::string::npos) << r.err;
    EXPECT_TRUE(folderContents(out.path()).empty()) << "a partial output was left behind";
  }
  EXPECT_EQ(readBytes(in), before);
}

}  // namespace
}  // namespace pf::test
