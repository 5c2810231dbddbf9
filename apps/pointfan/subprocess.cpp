#include "apps/pointfan/subprocess.h"

#include "apps/pointfan/cli.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

namespace pf::cli {

namespace fs = std::filesystem;

std::string ChildResult::describe() const {
  switch (status) {
    case Status::Ok:
      return "ok";
    case Status::Failed:
      return "failed (exit " + std::to_string(exitCode) + ")";
    case Status::BadInput:
      return "refused the input";
    case Status::Crashed:
      return "crashed (signal " + std::to_string(signal) + ")";
    case Status::TimedOut:
      return "timed out";
    case Status::OutOfMemory:
      return "out of memory";
    case Status::Interrupted:
      return "interrupted";
  }
  return "unknown";
}

namespace {

std::string lastLines(const std::string& text, int lines) {
  std::size_t pos = text.size();
  while (lines-- > 0 && pos > 0) {
    pos = text.rfind('\n', pos - 1);
    if (pos == std::string::npos) return text;
  }
  return text.substr(pos == 0 ? 0 : pos + 1);
}

// The program children run: `pointfan` beside the running one (it starts fast and hands
// module commands to pointfan-modules itself), else the running program.
std::string childProgram() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  const fs::path lean = self.parent_path() / "pointfan";
  if (!ec && fs::is_regular_file(lean, ec)) return lean.string();
  return "/proc/self/exe";
}

}  // namespace

ChildResult runChild(const std::vector<std::string>& args, const ChildLimits& limits,
                     const fs::path& jsonPath) {
  ChildResult result;
  std::vector<std::string> all{childProgram()};
  all.insert(all.end(), args.begin(), args.end());
  all.insert(all.end(), {"--quiet", "--json", jsonPath.string()});
  result.args.assign(args.begin(), args.end());
  std::error_code ec;
  fs::remove(jsonPath, ec);
  const fs::path errPath = jsonPath.string() + ".stderr";

  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("cannot start a child process");
  if (pid == 0) {
    setpgid(0, 0);
    signal(SIGINT, SIG_IGN);  // the parent decides; it kills the group on Ctrl-C
    const int devnull = open("/dev/null", O_RDWR);
    const int err = open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(devnull, STDIN_FILENO);
    dup2(devnull, STDOUT_FILENO);
    if (err >= 0) dup2(err, STDERR_FILENO);
    if (limits.memoryBytes > 0) {
      rlimit rl{limits.memoryBytes, limits.memoryBytes};
      setrlimit(RLIMIT_AS, &rl);
    }
    execv(argv[0], argv.data());
    _exit(127);
  }
  setpgid(pid, pid);
  int status = 0;
  rusage usage{};
  bool timedOut = false, interrupted = false;
  for (;;) {
    const pid_t done = wait4(pid, &status, WNOHANG, &usage);
    if (done == pid) break;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!timedOut && !interrupted && (elapsed > limits.seconds || Cli::interrupted())) {
      (Cli::interrupted() ? interrupted : timedOut) = true;
      kill(-pid, SIGKILL);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  result.wallSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.peakRssBytes = static_cast<std::size_t>(usage.ru_maxrss) * 1024;
  {
    std::ifstream err(errPath);
    std::stringstream text;
    text << err.rdbuf();
    result.stderrTail = lastLines(text.str(), 3);
  }
  fs::remove(errPath, ec);
  if (interrupted) throw Cancelled();
  if (WIFEXITED(status)) {
    result.exitCode = WEXITSTATUS(status);
    result.status = result.exitCode == 0   ? ChildResult::Status::Ok
                    : result.exitCode == 2 ? ChildResult::Status::BadInput
                                           : ChildResult::Status::Failed;
    if (result.stderrTail.find("out of memory") != std::string::npos ||
        result.stderrTail.find("bad_alloc") != std::string::npos)
      result.status = ChildResult::Status::OutOfMemory;
  } else if (WIFSIGNALED(status)) {
    result.signal = WTERMSIG(status);
    result.status = ChildResult::Status::Crashed;
  }
  if (timedOut) result.status = ChildResult::Status::TimedOut;
  if (result.status == ChildResult::Status::Crashed && limits.memoryBytes > 0 &&
      (result.signal == SIGABRT || result.signal == SIGSEGV) &&
      result.stderrTail.find("bad_alloc") != std::string::npos)
    result.status = ChildResult::Status::OutOfMemory;
  if (fs::exists(jsonPath)) {
    try {
      std::ifstream in(jsonPath);
      result.json = nlohmann::json::parse(in);
    } catch (const std::exception&) {
      result.json = nlohmann::json::object();
    }
  } else {
    result.json = nlohmann::json::object();
  }
  return result;
}

}  // namespace pf::cli
