#pragma once
// A benchmark's --threads: TBB capped for the program's run (0 = every core), and the cap in
// force, which the JSON reports.

#include <oneapi/tbb/global_control.h>

#include <memory>

namespace pf::bench {

/// Caps TBB's parallelism at `threads` while it lives; 0 leaves TBB's default (every core).
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads) {
    if (threads > 0)
      limit_ = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                     threads);
  }
  /// The threads TBB may use now.
  static int active() {
    return int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
  }

 private:
  std::unique_ptr<tbb::global_control> limit_;
};

}  // namespace pf::bench
