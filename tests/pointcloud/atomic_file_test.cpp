// Tests of pointcloud/atomic_file.h: the destination is the complete new file or untouched.

#include "pointcloud/atomic_file.h"

#include "pointcloud/progress.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>
#include <sstream>

namespace pf::pointcloud {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> contents(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  return names;
}

TEST(AtomicFile, CommitRenamesTheWholeFileIntoPlace) {
  TempDir dir;
  {
    AtomicFile f(dir / "out.txt");
    f.write("hello ");
    EXPECT_FALSE(fs::exists(dir / "out.txt")) << "nothing at the destination before commit";
    ASSERT_EQ(contents(dir.path()).size(), 1u);
    EXPECT_EQ(contents(dir.path())[0].rfind(temporaryPrefix(dir / "out.txt"), 0), 0u);
    f.write(std::string(3 << 20, 'x'));  // more than the stream buffer
    f.commit();
  }
  EXPECT_EQ(readText(dir / "out.txt"), "hello " + std::string(3 << 20, 'x'));
  EXPECT_EQ(contents(dir.path()), std::vector<std::string>{"out.txt"});
}

TEST(AtomicFile, WithoutCommitTheOldFileIsUntouchedAndTheTemporaryRemoved) {
  TempDir dir;
  writeTextFileAtomically(dir / "keep.txt", "old");
  try {
    AtomicFile f(dir / "keep.txt");
    f.write("new and half-written");
    throw Cancelled();
  } catch (const Cancelled&) {
  }
  EXPECT_EQ(readText(dir / "keep.txt"), "old");
  EXPECT_EQ(contents(dir.path()), std::vector<std::string>{"keep.txt"});
}

TEST(AtomicFile, UnwritableDestinationsAreInputErrors) {
  TempDir dir;
  EXPECT_THROW(AtomicFile(dir / "no" / "such" / "f.txt"), InputError);
  fs::create_directory(dir / "folder");
  EXPECT_THROW(AtomicFile(dir / "folder"), InputError);
  writeTextFileAtomically(dir / "file", "x");
  EXPECT_THROW(AtomicFile(dir / "file" / "below"), InputError);  // a file used as a folder
  EXPECT_EQ(contents(dir.path()).size(), 2u);
}

TEST(AtomicFile, TemporaryPrefixNamesTheFileAndTheProcess) {
  EXPECT_EQ(temporaryPrefix("/a/b/out.ply"), ".out.ply." + std::to_string(::getpid()) + ".");
}

}  // namespace
}  // namespace pf::pointcloud
