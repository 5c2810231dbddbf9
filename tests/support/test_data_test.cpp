// Where the test suite looks for its data (tests/support/test_data.h).

#include "tests/support/test_data.h"

#include <cstdlib>
#include <fstream>

namespace pf::test {
namespace {

// Sets an environment variable for the lifetime of the object, restoring the old value after.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old_) {
      ::setenv(name_, old_->c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(SharedData, TheEnvironmentVariableNamesTheFolderOfTheScans) {
  TempDir dir;
  std::filesystem::create_directories(dir / "stanford-bunny/data");
  std::ofstream(dir / "stanford-bunny/data/bun000.ply") << "ply\n";
  ScopedEnv env("PF_SHARED_DATA_DIR", dir.path().string());
  const auto found = sharedData("stanford-bunny/data/bun000.ply");
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(*found, dir / "stanford-bunny/data/bun000.ply");
}

TEST(SharedData, AFileMissingEverywhereIsNotFound) {
  TempDir dir;
  ScopedEnv env("PF_SHARED_DATA_DIR", dir.path().string());
  EXPECT_FALSE(sharedData("no-such-set/no-such-file.ply").has_value());
}

}  // namespace
}  // namespace pf::test
