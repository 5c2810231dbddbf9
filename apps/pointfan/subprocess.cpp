#include "apps/pointfan/subprocess.h"

#include "apps/pointfan/cli.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

namespace pf::cli {

namespace fs = std::filesystem;

std::string ChildResult::describe() const {
  std::string text;
  switch (status) {
    case Status::Ok:
      text = "ok";
      break;
    case Status::Failed:
      text = "failed (exit " + std::to_string(exitCode) + ")";
      break;
    case Status::BadInput:
      text = "refused the input";
      break;
    case Status::Crashed:
      text = "crashed (signal " + std::to_string(signal) + ")";
      break;
    case Status::TimedOut:
      text = "timed out";
      break;
    case Status::OutOfMemory:
      text = "out of memory";
      break;
    case Status::Interrupted:
      text = "interrupted";
      break;
  }
  return reason.empty() ? text : text + ": " + reason;
}

namespace {

std::string gArgv0;     // argv[0] of the running program (rememberProgramName)
fs::path gStartFolder;  // the current folder when the program started

std::string lastLines(const std::string& text, int lines) {
  std::size_t pos = text.size();
  while (lines-- > 0 && pos > 0) {
    pos = text.rfind('\n', pos - 1);
    if (pos == std::string::npos) return text;
  }
  return text.substr(pos == 0 ? 0 : pos + 1);
}

bool isExecutableFile(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec) && ::access(path.c_str(), X_OK) == 0;
}

// Whether `text` has the line `line` (the line a run of ours prints for std::bad_alloc).
bool hasLine(const std::string& text, const std::string& line) {
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);)
    if (l == line) return true;
  return false;
}

}  // namespace

fs::path findProgramFile(const fs::path& procSelfExe, const std::string& argv0, const char* pathEnv,
                         const fs::path& startFolder) {
  std::error_code ec;
  const fs::path self = fs::read_symlink(procSelfExe, ec);
  if (!ec && self.is_absolute()) return self;
  if (argv0.empty()) return {};
  const fs::path name(argv0);
  if (name.is_absolute()) return isExecutableFile(name) ? name : fs::path();
  if (argv0.find('/') != std::string::npos) {
    if (startFolder.empty()) return {};
    const fs::path p = (startFolder / name).lexically_normal();
    return isExecutableFile(p) ? p : fs::path();
  }
  // A bare name: the shell found it on PATH (an empty entry, which means the current folder,
  // is skipped: the folder may have changed since).
  if (!pathEnv) return {};
  std::istringstream folders(pathEnv);
  for (std::string folder; std::getline(folders, folder, ':');) {
    if (folder.empty() || !fs::path(folder).is_absolute()) continue;
    const fs::path p = fs::path(folder) / name;
    if (isExecutableFile(p)) return p;
  }
  return {};
}

void rememberProgramName(const char* argv0) {
  gArgv0 = argv0 ? argv0 : "";
  std::error_code ec;
  gStartFolder = fs::current_path(ec);
}

fs::path programFile() {
  return findProgramFile("/proc/self/exe", gArgv0, std::getenv("PATH"), gStartFolder);
}

fs::path childProgram() {
  const fs::path self = programFile();
  if (self.empty()) return {};
  const fs::path lean = self.parent_path() / "pointfan";
  return isExecutableFile(lean) ? lean : self;
}

ChildResult runChild(const std::vector<std::string>& args, const ChildLimits& limits,
                     const fs::path& jsonPath, const fs::path& program) {
  ChildResult result;
  const fs::path exe = program.empty() ? childProgram() : program;
  if (exe.empty())
    throw std::runtime_error("cannot start a child process: the running program's file is unknown");
  std::vector<std::string> all{exe.string()};
  all.insert(all.end(), args.begin(), args.end());
  all.insert(all.end(), {"--quiet", "--json", jsonPath.string()});
  result.args.assign(args.begin(), args.end());
  std::error_code ec;
  fs::remove(jsonPath, ec);
  const fs::path errPath = jsonPath.string() + ".stderr";

  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("cannot start a child process");
  if (pid == 0) {
    // Only async-signal-safe calls from here to execv (the parent may run threads).
    setpgid(0, 0);
    // Killed when the parent is: a table1 or demo killed by SIGKILL leaves no child running
    // without a time limit. The parent may have died before prctl: then nothing would come.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) _exit(kFailed);
    signal(SIGINT, SIG_IGN);  // the parent decides; it kills the group on Ctrl-C
    const int devnull = open("/dev/null", O_RDWR);
    const int err = open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(devnull, STDIN_FILENO);
    dup2(devnull, STDOUT_FILENO);
    if (err >= 0) dup2(err, STDERR_FILENO);
    if (limits.addressSpaceBytes > 0) {
      rlimit rl{limits.addressSpaceBytes, limits.addressSpaceBytes};
      setrlimit(RLIMIT_AS, &rl);
    }
    execv(argv[0], argv.data());
    _exit(kCannotRun);
  }
  setpgid(pid, pid);
  int status = 0;
  rusage usage{};
  bool timedOut = false, interrupted = false;
  int waitError = 0;
  for (;;) {
    const pid_t done = wait4(pid, &status, WNOHANG, &usage);
    if (done == pid) break;
    if (done < 0) {
      if (errno == EINTR) continue;  // a signal arrived (ours are handled): look again
      // ECHILD (someone else reaped it, SIGCHLD ignored) or worse: it cannot be waited for.
      waitError = errno;
      kill(-pid, SIGKILL);
      break;
    }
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
  std::string stderrText;
  {
    std::ifstream err(errPath);
    std::stringstream text;
    text << err.rdbuf();
    stderrText = text.str();
    result.stderrTail = lastLines(stderrText, 3);
  }
  fs::remove(errPath, ec);
  if (interrupted) throw Cancelled();
  result.json = nlohmann::json::object();
  if (waitError != 0) {
    result.status = ChildResult::Status::Failed;
    result.reason =
        std::string("cannot wait for the child process (") + std::strerror(waitError) + ")";
    return result;
  }
  if (WIFEXITED(status)) {
    result.exitCode = WEXITSTATUS(status);
    result.status = result.exitCode == kOk         ? ChildResult::Status::Ok
                    : result.exitCode == kBadInput ? ChildResult::Status::BadInput
                                                   : ChildResult::Status::Failed;
    // Out of memory only on the evidence of our own path for std::bad_alloc (Cli::run): exit 1
    // with its line. Text on stderr of a run that succeeded proves nothing.
    if (result.exitCode == kFailed &&
        hasLine(stderrText, std::string("pointfan: error: ") + kOutOfMemoryMessage))
      result.status = ChildResult::Status::OutOfMemory;
  } else if (WIFSIGNALED(status)) {
    result.signal = WTERMSIG(status);
    result.status = ChildResult::Status::Crashed;
    // std::bad_alloc thrown where it cannot be caught (a noexcept function, a thread of a
    // library) ends in std::terminate, which names it before abort().
    if (limits.addressSpaceBytes > 0 && result.signal == SIGABRT &&
        stderrText.find("terminate called after throwing an instance of 'std::bad_alloc'") !=
            std::string::npos)
      result.status = ChildResult::Status::OutOfMemory;
  }
  if (timedOut) result.status = ChildResult::Status::TimedOut;

  // The figures: a run that exited 0 must have written one JSON object; after a failure the
  // file is read when it is there and valid, for what it tells.
  const bool required = result.status == ChildResult::Status::Ok;
  if (!fs::exists(jsonPath, ec)) {
    if (required) {
      result.status = ChildResult::Status::Failed;
      result.reason = "exited 0 but wrote no JSON (" + jsonPath.string() + ")";
    }
    return result;
  }
  try {
    std::ifstream in(jsonPath);
    nlohmann::json j = nlohmann::json::parse(in);
    if (!j.is_object())
      throw std::runtime_error("not a JSON object but " + std::string(j.type_name()));
    result.json = std::move(j);
  } catch (const std::exception& e) {
    if (required) {
      result.status = ChildResult::Status::Failed;
      result.reason = "exited 0 but its JSON " + jsonPath.string() + " is unreadable: " + e.what();
    }
  }
  return result;
}

}  // namespace pf::cli
