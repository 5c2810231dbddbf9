// runChild (apps/pointfan/subprocess.h) against a helper program that does one thing a child
// may do (tests/cli/child_helper.cpp): how a run that exited 0 without valid figures, one that
// printed alarming text but succeeded, one that really ran out of address space and one that
// cannot be waited for are reported; that a child dies with its killed parent; and where the
// running program's file is found when /proc/self/exe cannot be read.

#include "apps/pointfan/subprocess.h"
#include "apps/pointfan/exit_status.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

namespace pf::test {
namespace {

namespace fs = std::filesystem;
using cli::ChildLimits;
using cli::ChildResult;
using cli::runChild;
using Clock = std::chrono::steady_clock;

const fs::path kHelper = PF_CHILD_HELPER;
// Generous for a loaded machine: a helper run takes milliseconds.
constexpr double kChildSeconds = 60;
// The helper's own start-up maps far below this (a few tens of MiB), so its allocations are
// what exhausts it.
constexpr std::size_t kAddressSpaceBytes = std::size_t(512) << 20;
// How long a killed child may take to be reported gone.
constexpr auto kMaxDeathDelay = std::chrono::seconds(10);

ChildResult runHelper(const std::vector<std::string>& args, const TempDir& dir,
                      ChildLimits limits = {}) {
  limits.seconds = kChildSeconds;
  return runChild(args, limits, dir / "child.json", kHelper);
}

TEST(Subprocess, ASuccessfulChildIsOkWithItsFigures) {
  TempDir dir;
  const ChildResult r = runHelper({"ok"}, dir);
  EXPECT_TRUE(r.ok()) << r.describe();
  EXPECT_EQ(r.json.at("points"), 1);
  EXPECT_EQ(r.describe(), "ok");
}

TEST(Subprocess, ExitZeroWithABadJsonIsAFailureWithTheReason) {
  TempDir dir;
  const ChildResult r = runHelper({"bad-json"}, dir);
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_EQ(r.status, ChildResult::Status::Failed);
  EXPECT_NE(r.reason.find("unreadable"), std::string::npos) << r.reason;
  EXPECT_NE(r.describe().find((dir / "child.json").string()), std::string::npos) << r.describe();
  EXPECT_TRUE(r.json.is_object() && r.json.empty());
}

TEST(Subprocess, ExitZeroWithoutJsonIsAFailureWithTheReason) {
  TempDir dir;
  const ChildResult r = runHelper({"no-json"}, dir);
  EXPECT_EQ(r.status, ChildResult::Status::Failed);
  EXPECT_NE(r.describe().find("wrote no JSON"), std::string::npos) << r.describe();
}

// AddressSanitizer reserves terabytes of address space for its shadow memory at start-up, so a
// child under an RLIMIT_AS limit cannot start at all in a sanitizer build (of this test and so
// of its helper): the two tests of the limit run in the Release build.
#if defined(__SANITIZE_ADDRESS__)
#define PF_SKIP_UNDER_ADDRESS_SANITIZER() \
  GTEST_SKIP() << "an address-space limit cannot hold AddressSanitizer's shadow memory"
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PF_SKIP_UNDER_ADDRESS_SANITIZER() \
  GTEST_SKIP() << "an address-space limit cannot hold AddressSanitizer's shadow memory"
#endif
#endif
#ifndef PF_SKIP_UNDER_ADDRESS_SANITIZER
#define PF_SKIP_UNDER_ADDRESS_SANITIZER() (void)0
#endif

TEST(Subprocess, OutOfMemoryTextOnStderrOfASuccessIsNoEvidence) {
  PF_SKIP_UNDER_ADDRESS_SANITIZER();
  TempDir dir;
  ChildLimits limits;
  limits.addressSpaceBytes = kAddressSpaceBytes;
  const ChildResult r = runHelper({"noisy-ok"}, dir, limits);
  EXPECT_TRUE(r.ok()) << r.describe();
  EXPECT_NE(r.stderrTail.find("out of memory"), std::string::npos) << r.stderrTail;
}

TEST(Subprocess, AChildThatRunsOutOfAddressSpaceIsOutOfMemory) {
  PF_SKIP_UNDER_ADDRESS_SANITIZER();
  TempDir dir;
  ChildLimits limits;
  limits.addressSpaceBytes = kAddressSpaceBytes;
  const ChildResult r = runHelper({"oom"}, dir, limits);
  EXPECT_EQ(r.status, ChildResult::Status::OutOfMemory) << r.describe() << ": " << r.stderrTail;
  EXPECT_EQ(r.exitCode, cli::kFailed);
  EXPECT_EQ(r.describe(), "out of memory");
}

TEST(Subprocess, AChildThatCannotBeWaitedForIsAFailureNotAHang) {
  // With SIGCHLD ignored the kernel reaps the child itself and wait4 fails with ECHILD: the
  // run must end with the reason (it used to poll for ever).
  TempDir dir;
  struct sigaction ignore {
  }, saved{};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  ASSERT_EQ(sigaction(SIGCHLD, &ignore, &saved), 0);
  const auto start = Clock::now();
  const ChildResult r = runHelper({"ok"}, dir);
  sigaction(SIGCHLD, &saved, nullptr);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), kChildSeconds);
  EXPECT_EQ(r.status, ChildResult::Status::Failed);
  EXPECT_NE(r.reason.find("cannot wait"), std::string::npos) << r.describe();
}

// The process `pid` is gone, or a zombie that nobody reaped yet (it ran no more either way).
bool gone(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  if (!stat) return true;
  std::string line;
  std::getline(stat, line);
  const auto close = line.rfind(')');
  return close != std::string::npos && close + 2 < line.size() && line[close + 2] == 'Z';
}

TEST(Subprocess, AChildDiesWithItsKilledParent) {
  TempDir dir;
  const fs::path pidFile = dir / "child.pid";
  // This test process becomes the reaper of orphans below it, so that the grandchild's end can
  // be waited for and its cause seen.
  ASSERT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  const pid_t parent = fork();
  ASSERT_GE(parent, 0);
  if (parent == 0) {
    runChild({"sleep", pidFile.string()}, ChildLimits{}, dir / "child.json", kHelper);
    _exit(0);
  }
  const auto start = Clock::now();
  while (!fs::exists(pidFile) && Clock::now() - start < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(fs::exists(pidFile)) << "the child did not start";
  pid_t child = 0;
  std::ifstream(pidFile) >> child;
  ASSERT_GT(child, 0);
  ASSERT_EQ(kill(parent, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(parent, &status, 0), parent);
  // Reparented to this process: reap it, with a deadline (without the parent-death signal it
  // would sleep its full minute).
  const auto killed = Clock::now();
  pid_t reaped = 0;
  while ((reaped = waitpid(child, &status, WNOHANG)) == 0 && Clock::now() - killed < kMaxDeathDelay)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  prctl(PR_SET_CHILD_SUBREAPER, 0);
  if (reaped == 0) {
    kill(child, SIGKILL);
    waitpid(child, &status, 0);
    FAIL() << "the child outlived its killed parent";
  }
  if (reaped == child) {
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  } else {
    EXPECT_TRUE(gone(child));  // reaped by someone else: it is at least not running
  }
}

// A file the test can run.
void makeExecutable(const fs::path& path) {
  std::ofstream(path) << "#!/bin/sh\n";
  ::chmod(path.c_str(), 0755);
}

TEST(ProgramFile, TheProcLinkComesFirst) {
  TempDir dir;
  const fs::path link = dir / "exe";
  fs::create_symlink(kHelper, link);
  EXPECT_EQ(cli::findProgramFile(link, "/elsewhere/pointfan", "/usr/bin", "/"), kHelper);
}

TEST(ProgramFile, WithoutTheProcLinkArgv0IsResolvedAsTheShellDid) {
  TempDir dir;
  const fs::path noLink = dir / "no-such-link";
  fs::create_directories(dir / "bin");
  const fs::path program = dir / "bin" / "pointfan";
  makeExecutable(program);
  // Absolute as it is.
  EXPECT_EQ(cli::findProgramFile(noLink, program.string(), nullptr, "/"), program);
  // Relative with a slash: from the folder the program started in, not the current one.
  EXPECT_EQ(cli::findProgramFile(noLink, "bin/pointfan", nullptr, dir.path()), program);
  EXPECT_EQ(cli::findProgramFile(noLink, "./bin/pointfan", nullptr, dir.path()), program);
  // A bare name: the first folder of PATH holding it.
  const std::string path = "/no/such/folder::relative/bin:" + (dir / "bin").string();
  EXPECT_EQ(cli::findProgramFile(noLink, "pointfan", path.c_str(), "/"), program);
  // Not on PATH: nothing, even with a file of that name in the current and the start folder.
  makeExecutable(dir / "pointfan");
  EXPECT_TRUE(cli::findProgramFile(noLink, "pointfan", "/no/such/folder", dir.path()).empty());
  EXPECT_TRUE(cli::findProgramFile(noLink, "pointfan", nullptr, dir.path()).empty());
  EXPECT_TRUE(cli::findProgramFile(noLink, "", "/usr/bin", dir.path()).empty());
}

}  // namespace
}  // namespace pf::test
