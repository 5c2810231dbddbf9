#pragma once
// The core's thread helpers: a parallel loop over indices and a task on a thread of its own.
// TBB stays in parallel.cpp.

#include <atomic>
#include <cstddef>
#include <exception>
#include <functional>
#include <thread>
#include <utility>

namespace pf::pointcloud {

/// The threads a loop of parallelFor gets: `threads` when positive, else those of the
/// enclosing task arena (all cores unless the caller runs inside a smaller arena).
int threadCount(int threads);

/// body(begin, end) for consecutive ranges of at least `grain` (except the last) covering
/// [0, n), in parallel on threadCount(threads) threads (0 = the enclosing task arena's).
void parallelForRanges(std::size_t n, int threads, std::size_t grain,
                       const std::function<void(std::size_t, std::size_t)>& body);

/// body(i) for every i in [0, n), in parallel (parallelForRanges); `grain` = indices per task
/// at least (256 suits bodies of a microsecond; cheap bodies want more).
template <typename F>
void parallelFor(std::size_t n, int threads, F&& body, std::size_t grain = 256) {
  parallelForRanges(n, threads, grain, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i != end; ++i) body(i);
  });
}

/// Runs `task` on a thread of its own when `inBackground` (and a thread can be had), else at
/// once in the constructor; done() says whether it has finished, wait() (or the destructor)
/// joins it, and wait() rethrows what it threw.
class BackgroundTask {
 public:
  BackgroundTask(std::function<void()> task, bool inBackground);
  ~BackgroundTask();
  BackgroundTask(const BackgroundTask&) = delete;
  BackgroundTask& operator=(const BackgroundTask&) = delete;
  /// Whether the task has finished (or thrown).
  bool done() const { return done_.load(std::memory_order_acquire); }
  /// Waits for the task; rethrows its exception, once.
  void wait();

 private:
  void run();
  std::function<void()> task_;
  std::thread thread_;
  std::exception_ptr error_;
  std::atomic<bool> done_{false};
};

}  // namespace pf::pointcloud
