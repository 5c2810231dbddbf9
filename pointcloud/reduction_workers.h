#pragma once
// The deletion loop's bookkeeping of the reduction (pointcloud/reduction.cpp, Linsen 2001,
// Section 5.1): the reverse rings, and the second thread that refills candidate lists ahead of
// need and shares the loop's jobs. Internal to the reduction; kept apart so that reduction.cpp
// stays readable.

#include "pointcloud/large_arrays.h"
#include "pointcloud/mutable_knn.h"
#include "pointcloud/neighbourhood.h"

#include <Eigen/Core>

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <thread>
#include <vector>

namespace pf::pointcloud::reduction_detail {

// The reverse rings: for each point q, the points whose ring holds q. Up to `perPoint` of them
// live in one flat array (in the reduction's Morton order, so the lists one deletion touches lie
// near each other in memory; as one std::vector each, their headers and blocks were a cache
// miss apiece, the largest share of the loop's own time in perf), longer lists in an overflow
// vector of their point. Removal moves the last entry into the gap, as before, so every list
// keeps the order it had.
/// The reverse rings of the reduction: for each point q, the points whose ring holds q.
class ReverseRings {
 public:
  void reset(std::size_t n, std::size_t perPoint) {
    cap_ = std::max<std::size_t>(perPoint, 1);
    data_.resize(n * cap_);  // not zeroed: entries beyond count_ are never read
    count_.assign(n, 0);
    spill_.assign(n, kNone);
    overflow_.clear();
  }
  IndexRange of(std::uint32_t q) const {
    if (spill_[q] != kNone) {
      const auto& v = overflow_[spill_[q]];
      return {v.data(), v.data() + v.size()};
    }
    const std::uint32_t* first = data_.data() + std::size_t(q) * cap_;
    return {first, first + count_[q]};
  }
  void push(std::uint32_t q, std::uint32_t a) {
    if (spill_[q] != kNone) {
      overflow_[spill_[q]].push_back(a);
      return;
    }
    std::uint32_t* first = data_.data() + std::size_t(q) * cap_;
    if (count_[q] < cap_) {
      first[count_[q]++] = a;
      return;
    }
    spill_[q] = std::uint32_t(overflow_.size());
    overflow_.emplace_back(first, first + count_[q]);
    overflow_.back().push_back(a);
  }
  // Removes the first `a` of q's list (the last entry takes its place).
  void erase(std::uint32_t q, std::uint32_t a) {
    if (spill_[q] != kNone) {
      auto& v = overflow_[spill_[q]];
      const auto it = std::find(v.begin(), v.end(), a);
      if (it != v.end()) {
        *it = v.back();
        v.pop_back();
      }
      return;
    }
    std::uint32_t* first = data_.data() + std::size_t(q) * cap_;
    for (std::uint32_t j = 0; j < count_[q]; ++j)
      if (first[j] == a) {
        first[j] = first[--count_[q]];
        return;
      }
  }
  // Asks the cache for q's list: its length and first entries.
  void prefetch(std::uint32_t q) const {
    __builtin_prefetch(&spill_[q]);
    __builtin_prefetch(&count_[q]);
    __builtin_prefetch(data_.data() + std::size_t(q) * cap_);
  }
  void clear(std::uint32_t q) {
    if (spill_[q] != kNone)
      overflow_[spill_[q]].clear();
    else
      count_[q] = 0;
  }

 private:
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::size_t cap_ = 1;
  UninitializedVector<std::uint32_t> data_;  // cap_ per point
  std::vector<std::uint32_t> count_;         // entries of data_ used
  std::vector<std::uint32_t> spill_;         // index into overflow_, or kNone
  std::vector<std::vector<std::uint32_t>> overflow_;
};

// Candidate lists refilled ahead of need, on a second thread. A point's cached list is asked
// for again (request) when only a few of its members are left, and the answer (the point's
// nearest present points, from MutableKnn::nearestConcurrently: the loop's own kd-tree, whose
// rebuilds it shares) is put in place by the loop (drain) when it beats what the point has by
// then. Why: the loop's own refills, when a list runs out, were a fifth of its time at 10^6
// points (some 5 us each, 200,000 of them).
//
// The answer is exact whenever it arrives: it lists the nearest points of a set S between the
// points present when the search ended and those present when it began (a point deleted
// meanwhile may or may not be in it). Points are only deleted, so every point present later is
// in S, and the present members of the answer, in its order, are the nearest present points
// then, as with any cached list (Reducer::computeRing). Nothing else is shared: positions are
// not written during the loop, the deleted flags are written and read atomically, and the two
// queues hand over their entries with release and acquire.
/// Candidate lists refilled ahead of need and jobs shared, on a second thread (see above).
class RefillAhead {
 public:
  RefillAhead(const std::vector<Eigen::Vector3d>& positions, const std::vector<char>& deleted,
              const MutableKnn& knn, std::size_t listSize)
      : positions_(positions),
        deleted_(deleted),
        knn_(knn),
        listSize_(listSize),
        answers_(kQueue * (listSize + 2)) {
    thread_ = std::thread([this] { serve(); });
  }
  ~RefillAhead() {
    stop_.store(true, std::memory_order_release);
    thread_.join();
  }
  RefillAhead(const RefillAhead&) = delete;
  RefillAhead& operator=(const RefillAhead&) = delete;

  /// Asks for point i's list; false when the queue is full.
  bool request(std::uint32_t i) {
    const std::uint32_t tail = requestTail_.load(std::memory_order_relaxed);
    if (tail - requestHead_.load(std::memory_order_acquire) == kQueue) return false;
    requests_[tail % kQueue] = i;
    requestTail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  /// Runs body(j) for every j in [0, n) on this thread and the server's, returning when all are
  /// done; body must be safe to run at once for distinct j. Items are claimed one at a time
  /// from one atomic word (job, count, next), so a server busy with a refill simply leaves
  /// them all to this thread. Small jobs run here alone (two items are not worth a hand-over).
  template <typename F>
  void split(std::uint32_t n, F& body) {
    split(n, body, [] {});
  }
  /// split(), with poll() run on this thread before each item it takes and while it waits for
  /// the server's: work of this thread's own that may overlap the items.
  template <typename F, typename G>
  void split(std::uint32_t n, F& body, G&& poll) {
    if (n < kMinSplit || n > kClaimMask) {
      for (std::uint32_t j = 0; j < n; ++j) poll(), body(j);
      return;
    }
    job_ = [](void* f, std::uint32_t j) { (*static_cast<F*>(f))(j); };
    jobBody_ = &body;
    jobDone_.store(0, std::memory_order_relaxed);
    jobId_ = (jobId_ + 1) & kJobMask;
    claim_.store((std::uint64_t(jobId_) << 40) | (std::uint64_t(n) << 20),
                 std::memory_order_release);
    std::uint32_t mine = 0, j = 0;
    while (poll(), claimItem(j)) body(j), ++mine;
    // The server may have been descheduled inside an item (a loaded machine): yield then.
    for (std::uint32_t spins = 1; jobDone_.load(std::memory_order_acquire) + mine < n; ++spins) {
      poll();
      if (spins % 256 == 0) std::this_thread::yield();
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
    }
  }
  /// install(point, ids, count) for every answer that has arrived.
  template <typename F>
  void drain(F&& install) {
    const std::uint32_t tail = answerTail_.load(std::memory_order_acquire);
    std::uint32_t head = answerHead_.load(std::memory_order_relaxed);
    for (; head != tail; ++head) {
      const std::uint32_t* slot = answers_.data() + std::size_t(head % kQueue) * (listSize_ + 2);
      install(slot[0], slot + 2, slot[1]);
    }
    answerHead_.store(head, std::memory_order_release);
  }

 private:
  static constexpr std::uint32_t kQueue = 4096;
  static constexpr std::uint32_t kMinSplit = 4;
  static constexpr std::uint64_t kClaimMask = (1u << 20) - 1;  // items per job, next item
  static constexpr std::uint32_t kJobMask = (1u << 24) - 1;

  // Claims the next item of the current job (the word holds job id, count and next item, so a
  // claim can never take an item of a job that has ended, whose items are all claimed).
  bool claimItem(std::uint32_t& j) {
    std::uint64_t v = claim_.load(std::memory_order_acquire);
    for (;;) {
      const std::uint64_t n = (v >> 20) & kClaimMask, next = v & kClaimMask;
      if (next >= n) return false;
      if (claim_.compare_exchange_weak(v, v + 1, std::memory_order_acq_rel,
                                       std::memory_order_acquire)) {
        j = std::uint32_t(next);
        return true;
      }
    }
  }

  void serve() {
    std::vector<std::uint32_t> found;
    std::uint32_t idle = 0;
    for (;;) {
      // Shared work first: the loop waits for it.
      std::uint32_t item = 0;
      if (claimItem(item)) {
        job_(jobBody_, item);
        jobDone_.fetch_add(1, std::memory_order_release);
        idle = 0;
        continue;
      }
      const std::uint32_t head = requestHead_.load(std::memory_order_relaxed);
      if (head == requestTail_.load(std::memory_order_acquire)) {
        if (stop_.load(std::memory_order_acquire)) return;
        if (++idle % 64 == 0) std::this_thread::yield();
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#endif
        continue;
      }
      const std::uint32_t i = requests_[head % kQueue];
      requestHead_.store(head + 1, std::memory_order_release);
      knn_.nearestConcurrently(positions_[i], listSize_, i, deleted_.data(), found);
      // Wait for room (the loop drains at every deletion).
      const std::uint32_t tail = answerTail_.load(std::memory_order_relaxed);
      while (tail - answerHead_.load(std::memory_order_acquire) == kQueue) {
        if (stop_.load(std::memory_order_acquire)) return;
        std::this_thread::yield();
      }
      std::uint32_t* slot = answers_.data() + std::size_t(tail % kQueue) * (listSize_ + 2);
      slot[0] = i;
      slot[1] = std::uint32_t(found.size());
      std::copy(found.begin(), found.end(), slot + 2);
      answerTail_.store(tail + 1, std::memory_order_release);
    }
  }

  const std::vector<Eigen::Vector3d>& positions_;
  const std::vector<char>& deleted_;
  const MutableKnn& knn_;
  const std::size_t listSize_;
  std::uint32_t requests_[kQueue];
  std::vector<std::uint32_t> answers_;  // kQueue slots of (point, count, listSize ids)
  alignas(64) std::atomic<std::uint32_t> requestHead_{0};
  alignas(64) std::atomic<std::uint32_t> requestTail_{0};
  alignas(64) std::atomic<std::uint32_t> answerHead_{0};
  alignas(64) std::atomic<std::uint32_t> answerTail_{0};
  alignas(64) std::atomic<bool> stop_{false};
  // The shared job: written before claim_ is stored, read by the server after a claim.
  void (*job_)(void*, std::uint32_t) = nullptr;
  void* jobBody_ = nullptr;
  std::uint32_t jobId_ = 0;
  alignas(64) std::atomic<std::uint64_t> claim_{0};
  alignas(64) std::atomic<std::uint32_t> jobDone_{0};
  std::thread thread_;
};

/// One deletion of a batch of the reduction's loop (reduction.cpp, Reducer::run), computed from
/// the state at the batch's start: what committing it writes, and whether that may be done.
/// The batches pay only where the second thread runs beside the loop: on a loaded machine
/// (load 3-5 of other processes on 2 cores) it computed 3 % of the members, the main thread
/// the rest, and 10^6 points took as long as one at a time (medians 24.4 s against 24.1 s).
struct Speculation {
  std::uint32_t del = 0;
  std::vector<std::uint32_t> affected;  // the points whose ring holds del
  std::vector<std::uint32_t> update;    // the deletable points whose M is recomputed
  std::vector<std::uint32_t> rings;     // ringCap_ slots per affected point: its new ring
  std::vector<std::uint32_t> ringLens;
  std::vector<Eigen::Vector3d> normals;
  std::vector<char> closed;
  std::vector<std::uint32_t> lists;  // candidatesPerPoint_ slots per affected point
  std::vector<std::uint32_t> listLens;
  std::vector<double> keys;  // the new M of `update`
  std::vector<float> gamma;  // del's detail record
  Eigen::Vector3d detail = Eigen::Vector3d::Zero();
  bool valid = false;  // equal to what the one-at-a-time order computes
  bool last = false;   // no later member of the batch is known to be
};

}  // namespace pf::pointcloud::reduction_detail
