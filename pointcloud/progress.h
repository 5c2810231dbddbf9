#pragma once
// Progress reporting and cancellation, passed into every long-running algorithm.

#include <algorithm>
#include <functional>
#include <stdexcept>
#include <string>

namespace pf {

/// Called by long-running work with the name of the current stage and the fraction of it
/// done, in [0, 1]. Returning false asks the work to stop: it then throws `Cancelled`
/// promptly (within well under a second of work) and leaves its outputs untouched.
/// An empty callback is allowed and never stops the work. It may be called from any thread,
/// but never from two at once.
using ProgressCallback = std::function<bool(const std::string& stage, double fraction)>;

/// Thrown when a ProgressCallback asked the work to stop.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

/// Bad input (a file, a parameter, a geometry the algorithm cannot take). The message names
/// the file or parameter, the element and the value; the CLI prints it and exits with 2.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Reports `fraction` of `stage` to `progress` and throws Cancelled if it asks to stop.
inline void reportProgress(const ProgressCallback& progress, const std::string& stage,
                           double fraction) {
  if (progress && !progress(stage, fraction)) throw Cancelled();
}

}  // namespace pf

#include <atomic>
#include <cstddef>
#include <mutex>

namespace pf {

/// Counts work done by many threads and forwards it to a ProgressCallback from one thread at
/// a time, at most about 200 times per stage. `add` throws Cancelled in the calling thread
/// once the callback asked to stop (TBB then cancels the other tasks and rethrows it).
class ProgressCounter {
 public:
  ProgressCounter(const ProgressCallback& progress, std::string stage, std::size_t total)
      : progress_(progress), stage_(std::move(stage)), total_(total ? total : 1),
        step_(total_ / 200 + 1) {
    reportProgress(progress_, stage_, 0.0);
  }

  /// Records `n` more units done.
  void add(std::size_t n) {
    if (!progress_) return;
    const std::size_t before = done_.fetch_add(n, std::memory_order_relaxed);
    if (stop_.load(std::memory_order_relaxed)) throw Cancelled();
    if ((before + n) / step_ == before / step_) return;
    std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
    if (!lock.owns_lock()) return;
    const double fraction = std::min(1.0, double(before + n) / double(total_));
    if (!progress_(stage_, fraction)) {
      stop_.store(true);
      throw Cancelled();
    }
  }

  /// Reports the stage as complete.
  void finish() { reportProgress(progress_, stage_, 1.0); }

 private:
  const ProgressCallback& progress_;
  std::string stage_;
  std::size_t total_;
  std::size_t step_;
  std::atomic<std::size_t> done_{0};
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
};

}  // namespace pf
