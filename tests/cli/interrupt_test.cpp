// SIGINT (Ctrl-C), SIGTERM (timeout, schedulers, kill) and SIGHUP (a closed terminal) during
// `pointfan convert` of a large file: exit code 128 + the signal (130, 143, 129) within a
// second and no output file (nor temporary file) left behind. And the watchdog, for a step that
// never reports progress (a third-party library's): the same within a second, its temporary
// files removed.

#include "pointcloud/io.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <random>
#include <thread>

namespace pf::test {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Enough points that converting them to ascii PLY takes several seconds on this machine, so
// that the signal arrives while the work is running.
constexpr std::size_t kPoints = 4'000'000;
// The program must stop within this long after the signal (CLI.md: "within a second").
constexpr double kMaxStopSeconds = 1.0;
// The watchdog waits 0.8 s for the step to stop by itself, then ends the program: a little
// more than a second on a loaded machine.
constexpr double kMaxWatchdogSeconds = 1.5;
// Time the program is given to start writing its output (loaded machine, large libraries).
constexpr auto kMaxWaitForWriting = std::chrono::seconds(60);
// Time given to the program, once writing, to get well into the work before the signal.
constexpr auto kDelayBeforeSignal = std::chrono::milliseconds(200);

pid_t start(const std::string& program, const std::vector<std::string>& args) {
  std::vector<std::string> all{program, "--quiet"};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    const int devnull = open("/dev/null", O_RDWR);
    dup2(devnull, STDIN_FILENO);
    dup2(devnull, STDOUT_FILENO);
    dup2(devnull, STDERR_FILENO);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

// Whether `dir` holds a temporary output file.
bool writing(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".pftmp") return true;
  return false;
}

std::vector<std::string> contents(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename());
  return names;
}

// Starts `args`, sends `signal` once it writes into `out` (its temporary output exists: the
// start-up of a program linking PCL, VTK and Open3D can take longer than any fixed delay on a
// loaded machine), and returns the exit code and the seconds it took to stop.
std::pair<int, double> interruptWhileWriting(const std::string& program,
                                             const std::vector<std::string>& args,
                                             const fs::path& out, int signal) {
  const pid_t pid = start(program, args);
  EXPECT_GT(pid, 0);
  int status = 0;
  const auto started = Clock::now();
  while (!writing(out) && Clock::now() - started < kMaxWaitForWriting) {
    EXPECT_EQ(waitpid(pid, &status, WNOHANG), 0) << "finished before the signal: use more points";
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(kDelayBeforeSignal);
  EXPECT_EQ(waitpid(pid, &status, WNOHANG), 0) << "finished before the signal: use more points";
  const auto sent = Clock::now();
  EXPECT_EQ(kill(pid, signal), 0);
  EXPECT_EQ(waitpid(pid, &status, 0), pid);
  const double stopSeconds = std::chrono::duration<double>(Clock::now() - sent).count();
  EXPECT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, stopSeconds};
}

struct StopSignal {
  int signal;
  int exitCode;
  const char* name;
};

// One large input for every test of this process that needs it (made on first use).
const fs::path& bigInput() {
  static TempDir dir;
  static const fs::path path = [] {
    pointcloud::PointCloud cloud;
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    cloud.positions.resize(kPoints);
    cloud.normals.resize(kPoints);
    for (std::size_t i = 0; i < kPoints; ++i) {
      cloud.positions[i] = Eigen::Vector3d(u(rng), u(rng), u(rng));
      cloud.normals[i] = Eigen::Vector3f(u(rng), u(rng), u(rng));
    }
    pointcloud::writePly(dir / "big.ply", cloud);
    return dir / "big.ply";
  }();
  return path;
}

class Interrupt : public ::testing::TestWithParam<StopSignal> {};

TEST_P(Interrupt, DuringConvertExitsQuicklyWith128PlusTheSignalAndLeavesNothing) {
  TempDir out;
  const auto [code, seconds] =
      interruptWhileWriting(PF_POINTFAN,
                            {"convert", bigInput().string(), (out / "big.ply").string(), "--ascii",
                             "--json", (out / "figures.json").string()},
                            out.path(), GetParam().signal);
  EXPECT_EQ(code, GetParam().exitCode);
  EXPECT_LT(seconds, kMaxStopSeconds);
  const auto left = contents(out.path());
  EXPECT_TRUE(left.empty()) << "left behind: " << (left.empty() ? "" : left.front());
}

TEST_P(Interrupt, TheWatchdogEndsAStepThatNeverStopsAndRemovesItsTemporaries) {
  TempDir out;
  const auto [code, seconds] = interruptWhileWriting(
      PF_CHILD_HELPER, {"watchdog", (out / "out.ply").string()}, out.path(), GetParam().signal);
  EXPECT_EQ(code, GetParam().exitCode);
  EXPECT_LT(seconds, kMaxWatchdogSeconds);
  const auto left = contents(out.path());
  EXPECT_TRUE(left.empty()) << "left behind: " << (left.empty() ? "" : left.front());
}

INSTANTIATE_TEST_SUITE_P(Signals, Interrupt,
                         ::testing::Values(StopSignal{SIGINT, 130, "Sigint"},
                                           StopSignal{SIGTERM, 143, "Sigterm"},
                                           StopSignal{SIGHUP, 129, "Sighup"}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace pf::test
