#include "apps/pointfan/cli.h"

#include "pointcloud/atomic_file.h"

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

std::atomic<bool> gInterrupted{false};
std::mutex gOutputsMutex;
std::vector<fs::path>* gOutputs = nullptr;  // the running Cli's outputs, for the watchdog

void onSigint(int) {
  gInterrupted.store(true);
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
  return gInterrupted.load();
}

std::ostream& Cli::out() const {
  return jsonPath == "-" ? std::cerr : std::cout;
}

ProgressCallback Cli::progress() const {
  const bool draw = !quiet && ::isatty(STDERR_FILENO);
  auto last = std::make_shared<std::string>();
  return [draw, last](const std::string& stage, double fraction) {
    if (gInterrupted.load()) return false;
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
  auto result = pointcloud::readFile(path, readOptions());
  if (dropInvalid) json["dropped"] = json.value("dropped", std::size_t{0}) + result.dropped;
  return result;
}

void Cli::declareOutput(const fs::path& path) {
  std::lock_guard<std::mutex> lock(gOutputsMutex);
  outputs_.push_back(path);
}

int Cli::run() {
  if (!action_) return kOk;
  {
    std::lock_guard<std::mutex> lock(gOutputsMutex);
    gOutputs = &outputs_;
  }
  int code = kOk;
  std::string error;
  try {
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
    removeTemporaries(outputs_);
    std::cerr << "pointfan: interrupted\n";
    return kInterrupted;
  } catch (const std::invalid_argument& e) {  // InputError and bad parameters
    error = e.what();
    code = kBadInput;
  } catch (const JobFailed& e) {
    error = e.what();
    code = kFailed;
  } catch (const std::bad_alloc&) {
    error = "out of memory";
    code = kFailed;
  } catch (const std::exception& e) {
    error = e.what();
    code = kFailed;
  }
  if (gInterrupted.load()) {
    removeTemporaries(outputs_);
    std::cerr << "pointfan: interrupted\n";
    return kInterrupted;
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
  action.sa_handler = onSigint;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  // Steps inside third-party libraries (CGAL, PCL) cannot be asked to stop: if the program has
  // not ended 0.8 s after Ctrl-C, the watchdog removes the temporary files and exits with 130.
  std::thread([] {
    while (!gInterrupted.load()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    {
      std::lock_guard<std::mutex> lock(gOutputsMutex);
      if (gOutputs) removeTemporaries(*gOutputs);
    }
    static const char message[] = "pointfan: interrupted\n";
    (void)!::write(STDERR_FILENO, message, sizeof message - 1);
    std::_Exit(kInterrupted);
  }).detach();
  (void)cli;
}

void requireInputFile(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string() + ": no such file");
  if (fs::is_directory(path, ec)) throw InputError(path.string() + ": is a directory, not a file");
  if (::access(path.c_str(), R_OK) != 0) throw InputError(path.string() + ": cannot be read");
}

void checkOutputPath(const fs::path& input, const fs::path& out) {
  std::error_code ec;
  const fs::path dir = out.parent_path().empty() ? "." : out.parent_path();
  if (!fs::is_directory(dir, ec))
    throw InputError(out.string() + ": folder " + dir.string() + " does not exist");
  if (fs::equivalent(input, out, ec))
    throw InputError(out.string() + ": is the input file; choose another output");
}

void requireInputAndOutput(const fs::path& input, const fs::path& out) {
  requireInputFile(input);
  checkOutputPath(input, out);
}

}  // namespace pf::cli
