// Ctrl-C during `pointfan convert` of a large file: exit code 130 within a second and no output
// file (nor temporary file) left behind.

#include "pointcloud/io.h"
#include "tests/support/test_data.h"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <fcntl.h>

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
// The program must stop within this long after SIGINT (CLI.md: "within a second").
constexpr double kMaxStopSeconds = 1.0;
// Time the program is given to start writing its output (loaded machine, large libraries).
constexpr auto kMaxWaitForWriting = std::chrono::seconds(60);
// Time given to the program, once writing, to get well into the work before the signal.
constexpr auto kDelayBeforeSignal = std::chrono::milliseconds(200);

pid_t start(const std::vector<std::string>& args) {
  std::vector<std::string> all{PF_POINTFAN, "--quiet"};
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

TEST(Interrupt, SigintDuringConvertExits130QuicklyAndLeavesNothing) {
  TempDir in;
  pointcloud::PointCloud cloud;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  cloud.positions.resize(kPoints);
  cloud.normals.resize(kPoints);
  for (std::size_t i = 0; i < kPoints; ++i) {
    cloud.positions[i] = Eigen::Vector3d(u(rng), u(rng), u(rng));
    cloud.normals[i] = Eigen::Vector3f(u(rng), u(rng), u(rng));
  }
  pointcloud::writePly(in / "big.ply", cloud);
  TempDir out;
  const pid_t pid = start({"convert", (in / "big.ply").string(), (out / "big.ply").string(), "--ascii"});
  ASSERT_GT(pid, 0);
  // The signal goes once the program is writing (its temporary output exists): the start-up of
  // a program linking PCL, VTK and Open3D can take longer than any fixed delay on a loaded machine.
  int status = 0;
  const auto started = Clock::now();
  auto writing = [&] {
    for (const auto& e : fs::directory_iterator(out.path()))
      if (e.path().extension() == ".pftmp") return true;
    return false;
  };
  while (!writing() && Clock::now() - started < kMaxWaitForWriting) {
    ASSERT_EQ(waitpid(pid, &status, WNOHANG), 0) << "finished before the signal: use more points";
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(kDelayBeforeSignal);
  ASSERT_EQ(waitpid(pid, &status, WNOHANG), 0) << "finished before the signal: use more points";
  const auto sent = Clock::now();
  ASSERT_EQ(kill(pid, SIGINT), 0);
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  const double stopSeconds = std::chrono::duration<double>(Clock::now() - sent).count();
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_LT(stopSeconds, kMaxStopSeconds);
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(out.path())) left.push_back(e.path().filename());
  EXPECT_TRUE(left.empty()) << "left behind: " << (left.empty() ? "" : left.front());
}

}  // namespace
}  // namespace pf::test
