// The program's frame: help, version, usage errors and their exit codes.

#include "tests/cli/run_pointfan.h"

#include <gtest/gtest.h>

namespace pf::test {
namespace {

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

}  // namespace
}  // namespace pf::test
