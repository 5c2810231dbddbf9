// pointcloud/parallel.h: the parallel loop covers each index once, whatever the threads and
// grain; a background task runs, reports done and hands its exception to wait().

#include "pointcloud/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

namespace pf::pointcloud {
namespace {

TEST(ParallelFor, EveryIndexOnce) {
  for (std::size_t n : {0, 1, 255, 10000})
    for (int threads : {0, 1, 2})
      for (std::size_t grain : {1, 256, 4096}) {
        std::vector<std::atomic<int>> seen(n);
        parallelFor(
            n, threads, [&](std::size_t i) { seen[i].fetch_add(1); }, grain);
        for (std::size_t i = 0; i < n; ++i)
          ASSERT_EQ(seen[i].load(), 1) << "n " << n << " threads " << threads << " i " << i;
      }
}

TEST(ParallelFor, RangesTileTheIndicesAndRespectTheGrain) {
  std::vector<std::atomic<int>> seen(1000);
  std::atomic<std::size_t> shortRanges{0};
  parallelForRanges(1000, 2, 100, [&](std::size_t begin, std::size_t end) {
    if (end - begin < 50) shortRanges.fetch_add(1);  // tbb splits a range of > grain in halves
    for (std::size_t i = begin; i < end; ++i) seen[i].fetch_add(1);
  });
  for (auto& s : seen) ASSERT_EQ(s.load(), 1);
  EXPECT_EQ(shortRanges.load(), 0u);
}

TEST(ParallelFor, ThreadCount) {
  EXPECT_EQ(threadCount(3), 3);
  EXPECT_GE(threadCount(0), 1);
}

TEST(BackgroundTask, RunsInTheBackgroundOrAtOnce) {
  std::atomic<bool> ran{false};
  {
    BackgroundTask inline_([&] { ran = true; }, false);
    EXPECT_TRUE(ran.load());  // ran in the constructor
    EXPECT_TRUE(inline_.done());
  }
  ran = false;
  BackgroundTask task([&] { ran = true; }, true);
  task.wait();
  EXPECT_TRUE(ran.load());
  EXPECT_TRUE(task.done());
}

TEST(BackgroundTask, WaitRethrowsOnce) {
  BackgroundTask task([] { throw std::runtime_error("boom"); }, true);
  EXPECT_THROW(task.wait(), std::runtime_error);
  EXPECT_TRUE(task.done());
  EXPECT_NO_THROW(task.wait());
}

}  // namespace
}  // namespace pf::pointcloud
