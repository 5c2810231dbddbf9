#include "pointcloud/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <system_error>

namespace pf::pointcloud {

int threadCount(int threads) {
  return threads > 0 ? threads : tbb::this_task_arena::max_concurrency();
}

void parallelForRanges(std::size_t n, int threads, std::size_t grain,
                       const std::function<void(std::size_t, std::size_t)>& body) {
  auto run = [&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, std::max<std::size_t>(grain, 1)),
                      [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); });
  };
  // threads = 0 stays in the caller's arena, so that a caller that limits its arena (the
  // Python module, a Dask worker) limits this loop too.
  if (threads > 0) {
    tbb::task_arena arena(threads);
    arena.execute(run);
  } else {
    run();
  }
}

BackgroundTask::BackgroundTask(std::function<void()> task, bool inBackground)
    : task_(std::move(task)) {
  if (inBackground) {
    try {
      thread_ = std::thread([this] { run(); });
      return;
    } catch (const std::system_error&) {
      // no thread: run it here
    }
  }
  run();
}

BackgroundTask::~BackgroundTask() {
  if (thread_.joinable()) thread_.join();
}

void BackgroundTask::wait() {
  if (thread_.joinable()) thread_.join();
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

void BackgroundTask::run() {
  try {
    task_();
  } catch (...) {
    error_ = std::current_exception();
  }
  done_.store(true, std::memory_order_release);
}

}  // namespace pf::pointcloud
