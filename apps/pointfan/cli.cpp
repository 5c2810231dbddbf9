#include "apps/pointfan/cli.h"

#include "pointcloud/atomic_file.h"

#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <new>
#include <thread>

namespace pf::cli {

namespace fs = std::filesystem;

namespace {

// The first of SIGINT, SIGTERM, SIGHUP received (0 = none): each stops the command as Ctrl-C
// does, and the exit code is 128 + this signal.
std::atomic<int> gSignal{0};
std::mutex gOutputsMutex;
std::vector<fs::path>* gOutputs = nullptr;  // the running Cli's outputs, for the watchdog

constexpr int kStopSignals[] = {SIGINT, SIGTERM, SIGHUP};
static_assert(decltype(gSignal)::is_always_lock_free, "set from a signal handler");

void onStopSignal(int signal) {
  int none = 0;
  gSignal.compare_exchange_strong(none, signal);
}

// "pointfan: interrupted" for Ctrl-C, naming the signal otherwise (a scheduler's SIGTERM).
std::string interruptMessage(int signal) {
  if (signal == SIGTERM) return "pointfan: interrupted (SIGTERM)\n";
  if (signal == SIGHUP) return "pointfan: interrupted (SIGHUP)\n";
  return "pointfan: interrupted\n";
}

// Options whose value is a path the command writes, by command ("*" = every command) and the
// option's CLI11 name (`out` for --out, `OUT` for a positional). Where a command has its own
// entry it comes first. A folder output is made by the command (with its parents).
struct OutputOption {
  const char* command;
  const char* option;
  bool folder;
};
constexpr OutputOption kOutputOptions[] = {
    {"scan", "out", true},          {"render", "out", true},   {"evaluate", "out", true},
    {"table1", "out", true},        {"demo", "out", true},     {"sweep", "out", true},
    {"report", "out", true},        {"convert", "OUT", false}, {"merge", "out-conf", false},
    {"reduce", "hierarchy", false}, {"figures", "out", true},  {"*", "out", false},
};

const OutputOption* outputOption(const std::string& command, const std::string& option) {
  for (const auto& o : kOutputOptions)
    if ((command == o.command || std::string(o.command) == "*") && option == o.option) return &o;
  return nullptr;
}

// Where a path will be, for comparing outputs that may not exist yet.
fs::path normalised(const fs::path& path) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(fs::absolute(path, ec), ec);
  return ec ? fs::absolute(path).lexically_normal() : p;
}

// The checks AtomicFile makes when it opens (pointcloud/atomic_file.cpp), made before the work
// so that the error comes at once.
void checkOutputFile(const fs::path& out) {
  const std::string name = out.string();
  if (out.filename().empty()) throw InputError(name + ": not a file name");
  std::error_code ec;
  if (fs::is_directory(out, ec)) throw InputError(name + ": is a directory");
  if (fs::exists(fs::symlink_status(out, ec)) && !fs::is_regular_file(out, ec))
    throw InputError(name +
                     ": exists and is not a regular file (a device, FIFO or socket); "
                     "choose a file name");
  const fs::path dir = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  if (!fs::is_directory(dir, ec))
    throw InputError(name + ": folder " + dir.string() + " does not exist");
}

// A folder the command makes with its parents: refused when it, or the nearest part of it that
// exists, is not a folder.
void checkOutputFolder(const fs::path& out) {
  std::error_code ec;
  fs::path p = fs::absolute(out, ec);
  if (ec) return;
  while (!p.empty() && !fs::exists(p, ec)) {
    if (p == p.parent_path()) return;
    p = p.parent_path();
  }
  if (!p.empty() && !fs::is_directory(p, ec)) {
    if (p == fs::absolute(out)) throw InputError(out.string() + ": is a file, not a folder");
    throw InputError(out.string() + ": cannot create the folder (" + p.string() +
                     " is a file, not a folder)");
  }
}

void removeTemporaries(const std::vector<fs::path>& outputs) {
  for (const auto& out : outputs) {
    fs::path dir = out.parent_path().empty() ? fs::path(".") : out.parent_path();
    const std::string prefix = pointcloud::temporaryPrefix(out);
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (name.rfind(prefix, 0) == 0) fs::remove(it->path(), ec);
    }
    // A command that writes a folder (scan, render, demo) writes its files inside it.
    if (fs::is_directory(out, ec)) {
      for (fs::recursive_directory_iterator it(out, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        if (name.size() > 6 && name.compare(name.size() - 6, 6, ".pftmp") == 0)
          fs::remove(it->path(), ec);
      }
    }
  }
}

}  // namespace

bool Cli::interrupted() {
  return gSignal.load() != 0;
}

int Cli::interruptSignal() {
  return gSignal.load();
}

std::ostream& Cli::out() const {
  return jsonPath == "-" ? std::cerr : std::cout;
}

ProgressCallback Cli::progress() const {
  const bool draw = !quiet && ::isatty(STDERR_FILENO);
  auto last = std::make_shared<std::string>();
  return [draw, last](const std::string& stage, double fraction) {
    if (gSignal.load() != 0) return false;
    if (draw) {
      const int width = 30;
      const int filled = static_cast<int>(fraction * width + 0.5);
      std::fprintf(stderr, "\r\033[K%-24.24s [%-*.*s] %3d%%", stage.c_str(), width, filled,
                   "##############################", static_cast<int>(fraction * 100 + 0.5));
      if (fraction >= 1.0) std::fputc('\n', stderr);
      std::fflush(stderr);
    }
    return true;
  };
}

pointcloud::ReadOptions Cli::readOptions() const {
  pointcloud::ReadOptions options;
  options.dropInvalid = dropInvalid;
  options.progress = progress();
  return options;
}

pointcloud::ReadResult Cli::read(const fs::path& path) {
  requireInputFile(path);
  for (const auto& out : namedOutputs_)
    if (!out.folder) checkOutputPath(path, out.path);
  auto result = pointcloud::readFile(path, readOptions());
  if (dropInvalid) json["dropped"] = json.value("dropped", std::size_t{0}) + result.dropped;
  return result;
}

void Cli::declareOutput(const fs::path& path) {
  std::lock_guard<std::mutex> lock(gOutputsMutex);
  outputs_.push_back(path);
}

void Cli::recordPaths(const CLI::App& app) {
  namedOutputs_.clear();
  namedInputs_.clear();
  if (!jsonPath.empty() && jsonPath != "-") namedOutputs_.push_back({"--json", jsonPath, false});
  for (const CLI::App* command : app.get_subcommands()) {
    for (const CLI::Option* option : command->get_options()) {
      const std::string name = option->get_single_name();
      const OutputOption* output = outputOption(command->get_name(), name);
      for (const std::string& value : option->results()) {
        if (value.empty()) continue;
        if (output) {
          const std::string label = option->get_positional() ? name : "--" + name;
          namedOutputs_.push_back({label, value, output->folder});
          continue;
        }
        // Any other value naming an existing file is taken for an input (also the FILE of
        // NAME=FILE, as `evaluate --candidate` takes): an output must not replace it.
        std::error_code ec;
        if (fs::is_regular_file(value, ec)) namedInputs_.emplace_back(value);
        const auto eq = value.find('=');
        if (eq != std::string::npos && fs::is_regular_file(value.substr(eq + 1), ec))
          namedInputs_.emplace_back(value.substr(eq + 1));
      }
    }
  }
}

void Cli::checkPaths() const {
  for (std::size_t i = 0; i < namedOutputs_.size(); ++i) {
    const OutputPath& out = namedOutputs_[i];
    if (out.folder) {
      checkOutputFolder(out.path);
    } else {
      checkOutputFile(out.path);
      for (const auto& input : namedInputs_) checkOutputPath(input, out.path);
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (normalised(namedOutputs_[j].path) == normalised(out.path))
        throw InputError(out.path.string() + ": given both as " + namedOutputs_[j].option +
                         " and as " + out.option + "; choose two names");
    }
  }
}

int Cli::run() {
  if (!action_) return kOk;
  {
    std::lock_guard<std::mutex> lock(gOutputsMutex);
    gOutputs = &outputs_;
  }
  int code = kOk;
  std::string error;
  bool cancelled = false;
  try {
    checkPaths();
    // The JSON is an output too: after an interrupt its temporary file goes with the others.
    if (!jsonPath.empty() && jsonPath != "-") declareOutput(jsonPath);
    code = action_();
    json["seconds"]["total"] = total_.seconds();
    if (!jsonPath.empty()) {
      const std::string text = json.dump(2) + "\n";
      if (jsonPath == "-") {
        std::cout << text << std::flush;
      } else {
        pointcloud::writeTextFileAtomically(jsonPath, text);
      }
    }
  } catch (const Cancelled&) {
    cancelled = true;
  } catch (...) {
    const Failure failure = failureOf(std::current_exception());
    error = failure.message;
    code = failure.code;
  }
  const int signal = gSignal.load();
  if (signal != 0 || cancelled) {
    removeTemporaries(outputs_);
    std::cerr << interruptMessage(signal);
    return signal != 0 ? interruptedExitCode(signal) : kInterrupted;
  }
  if (!error.empty()) {
    removeTemporaries(outputs_);
    std::cerr << "pointfan: error: " << error << "\n";
  }
  return code;
}

void addGlobalOptions(CLI::App& app, Cli& cli) {
  app.add_option("--json", cli.jsonPath,
                 "Write the command's figures as one JSON object to PATH (- = stdout)")
      ->type_name("PATH");
  app.add_option("--threads", cli.threads, "Worker threads (default: all cores)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", cli.seed, "Seed of every random choice (default 1: runs repeat)");
  app.add_flag("--quiet", cli.quiet, "No progress bars");
  app.add_flag("--drop-invalid", cli.dropInvalid,
               "Drop vertices with non-finite coordinates instead of refusing the file");
}

void installInterruptHandling(Cli& cli) {
  struct sigaction action {};
  action.sa_handler = onStopSignal;
  sigemptyset(&action.sa_mask);
  for (int signal : kStopSignals) sigaction(signal, &action, nullptr);
  // Steps inside third-party libraries (CGAL, PCL) cannot be asked to stop: if the program has
  // not ended 0.8 s after the signal, the watchdog removes the temporary files and exits with
  // 128 + the signal.
  std::thread([] {
    while (gSignal.load() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const int signal = gSignal.load();
    const std::string message = interruptMessage(signal);
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    {
      std::lock_guard<std::mutex> lock(gOutputsMutex);
      if (gOutputs) removeTemporaries(*gOutputs);
    }
    (void)!::write(STDERR_FILENO, message.data(), message.size());
    std::_Exit(interruptedExitCode(signal));
  }).detach();
  (void)cli;
}

std::size_t peakResidentBytes() {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  return std::size_t(usage.ru_maxrss) * 1024;  // Linux reports kilobytes
}

void requireInputFile(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string() + ": no such file");
  if (fs::is_directory(path, ec)) throw InputError(path.string() + ": is a directory, not a file");
  if (::access(path.c_str(), R_OK) != 0) throw InputError(path.string() + ": cannot be read");
}

void checkOutputPath(const fs::path& input, const fs::path& out) {
  checkOutputFile(out);
  std::error_code ec;
  if (!input.empty() && fs::equivalent(input, out, ec))
    throw InputError(out.string() + ": is the input file; choose another output");
}

void requireInputAndOutput(const fs::path& input, const fs::path& out) {
  requireInputFile(input);
  checkOutputPath(input, out);
}

}  // namespace pf::cli
