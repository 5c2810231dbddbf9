// The program's frame: help, version, usage errors and their exit codes; the lean program
// without pointfan-modules; output paths checked before any work.

#include "apps/pointfan/module_commands.h"
#include "tests/cli/run_pointfan.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace pf::test {
namespace {

namespace fs = std::filesystem;

const fs::path kModules = fs::path(PF_POINTFAN).parent_path() / "pointfan-modules";

// Builds without a module beyond the core have no pointfan-modules and no command to hand it.
bool modulesBuilt() {
  return fs::exists(kModules);
}

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A small valid cloud.
fs::path writeCloud(const fs::path& path) {
  std::ofstream f(path, std::ios::binary);
  f << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n1 1 0.1\n";
  return path;
}

void expectOneLineError(const RunResult& r, const std::string& file, const std::string& fragment) {
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_EQ(r.err.rfind("pointfan: error: " + file + ":", 0), 0u) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "one line: " << r.err;
  EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
}

// A copy of the lean program alone in a folder: no pointfan-modules beside it.
struct LoneCopy {
  TempDir dir;
  fs::path program = dir / "pointfan";
  LoneCopy() { fs::copy_file(PF_POINTFAN, program); }
};

TEST(Cli, HelpListsCommandsAndExitsZero) {
  const auto r = runPointfan({"--help"});
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_NE(r.out.find("pointfan"), std::string::npos);
}

TEST(Cli, VersionExitsZero) {
  const auto r = runPointfan({"--version"});
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_NE(r.out.find("pointfan "), std::string::npos);
}

TEST(Cli, NoCommandIsAUsageError) {
  const auto r = runPointfan({});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_EQ(r.err.rfind("pointfan: error: ", 0), 0u) << r.err;
}

TEST(Cli, UnknownCommandIsAUsageError) {
  const auto r = runPointfan({"no-such-command"});
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_EQ(r.err.rfind("pointfan: error: ", 0), 0u) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "one line: " << r.err;
}

TEST(Cli, TheLeanHelpIsTheModulesProgramsHelp) {
  if (!modulesBuilt()) GTEST_SKIP() << "no pointfan-modules in this build";
  const auto lean = runPointfan({"--help"});
  const auto full = runProgram(kModules.string(), {"--help"});
  EXPECT_EQ(lean.exitCode, 0);
  EXPECT_EQ(full.exitCode, 0);
  EXPECT_EQ(lean.out, full.out);  // every command, the module ones with their lines
  for (const auto& c : cli::kModuleCommands) {
    SCOPED_TRACE(c.name);
    EXPECT_NE(lean.out.find(c.name), std::string::npos);
    EXPECT_NE(lean.out.find(c.description), std::string::npos);
  }
}

TEST(Cli, HelpVersionAndUsageNeedNoModulesProgram) {
  const LoneCopy copy;
  const auto help = runProgram(copy.program.string(), {"--help"});
  EXPECT_EQ(help.exitCode, 0) << help.err;
  EXPECT_EQ(help.out, runPointfan({"--help"}).out);
  EXPECT_NE(help.out.find("fans"), std::string::npos);
  if (modulesBuilt()) {
    EXPECT_NE(help.out.find(cli::moduleCommandDescription("merge")), std::string::npos);
  }
  const auto version = runProgram(copy.program.string(), {"--version"});
  EXPECT_EQ(version.exitCode, 0) << version.err;
  EXPECT_EQ(version.out.rfind("pointfan ", 0), 0u) << version.out;
  const auto bare = runProgram(copy.program.string(), {});
  EXPECT_EQ(bare.exitCode, 2);
  EXPECT_EQ(bare.err.rfind("pointfan: error: ", 0), 0u) << bare.err;
}

TEST(Cli, AModuleCommandWithoutTheModulesProgramExits127) {
  if (!modulesBuilt()) GTEST_SKIP() << "no module commands in this build";
  const LoneCopy copy;
  const auto r = runProgram(copy.program.string(), {"render", "in.ply", "--out", "images"});
  EXPECT_EQ(r.exitCode, 127) << r.err;
  const std::string modules = (copy.dir / "pointfan-modules").string();
  EXPECT_EQ(r.err.rfind("pointfan: error: " + modules + ": cannot run", 0), 0u) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "one line: " << r.err;
}

TEST(Cli, AModuleCommandsOwnHelpComesFromTheModulesProgram) {
  if (!modulesBuilt()) GTEST_SKIP() << "no module commands in this build";
  const auto r = runPointfan({"--threads", "1", "render", "--help"});
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("--views"), std::string::npos) << r.out;
}

TEST(Cli, JsonOntoTheInputIsRefusedAndTheInputKept) {
  const TempDir dir;
  const fs::path in = writeCloud(dir / "in.ply");
  const std::string before = readBytes(in);
  expectOneLineError(runPointfan({"info", in.string(), "--json", in.string()}), in.string(),
                     "is the input file");
  expectOneLineError(runPointfan({"fans", in.string(), "--out", (dir / "out.ply").string(),
                                  "--json", in.string()}),
                     in.string(), "is the input file");
  EXPECT_EQ(readBytes(in), before);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(Cli, OutputsInAMissingFolderAreRefusedBeforeAnyWork) {
  // The input is no point cloud at all: an error naming the output shows the check came first.
  const TempDir dir;
  const fs::path in = dir / "in.ply";
  std::ofstream(in) << "not a ply file\n";
  const std::string out = (dir / "missing" / "out.ply").string();
  expectOneLineError(runPointfan({"fans", in.string(), "--out", out}), out, "does not exist");
  const std::string json = (dir / "missing" / "figures.json").string();
  expectOneLineError(runPointfan({"info", in.string(), "--json", json}), json, "does not exist");
}

TEST(Cli, TwoOutputsOfOneNameAreRefused) {
  const TempDir dir;
  const fs::path in = writeCloud(dir / "in.ply");
  const std::string out = (dir / "out.ply").string();
  expectOneLineError(runPointfan({"fans", in.string(), "--out", out, "--json", out}), out,
                     "given both as");
  EXPECT_FALSE(fs::exists(out));
}

TEST(Cli, AMalformedEditJsonIsBadInputNamingTheFile) {
  const TempDir dir;
  const fs::path in = writeCloud(dir / "in.ply");
  const fs::path edit = dir / "edit.json";
  std::ofstream(edit) << "{\"transform\": [1, 0, 0,";
  expectOneLineError(runPointfan({"edit", in.string(), "--level", "0.5", "--edit", edit.string(),
                                  "--out", (dir / "out.ply").string()}),
                     edit.string(), "not valid JSON");
}

TEST(Cli, AScanListedInTheConfCannotBeTheOutput) {
  // An input found inside another input (the scans of a .conf) is checked when read.
  if (!modulesBuilt()) GTEST_SKIP() << "no merge in this build";
  const TempDir dir;
  const fs::path a = writeCloud(dir / "a.ply"), b = writeCloud(dir / "b.ply");
  std::ofstream(dir / "scans.conf") << "bmesh a.ply 0 0 0 0 0 0 1\nbmesh b.ply 0 0 0 0 0 0 1\n";
  const std::string before = readBytes(a);
  const auto r =
      runPointfan({"merge", "--conf", (dir / "scans.conf").string(), "--out", a.string()});
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("is the input file"), std::string::npos) << r.err;
  EXPECT_EQ(readBytes(a), before);
}

}  // namespace
}  // namespace pf::test
