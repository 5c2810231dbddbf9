#pragma once
// A 4-ary min-heap of point indices with their keys, each point in it at most once, whose key
// can be changed where it stands: Prim's loop of the normal orientation (keys only decrease)
// and the reduction's queue of least information content (keys move both ways).
//
// Why by hand: std::priority_queue has no key change, and lazy re-insertion left ~20 stale
// entries per deleted point in the reduction (18 % of its time). The keys live in the entries
// (no indirection per comparison), and four children per node halve the levels: Prim's loop
// at 10^6 points took 0.38 s with a binary heap reading keys through the points.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace pf::pointcloud {

/// An entry of IndexedHeap: a point and its key.
template <typename Key>
struct HeapEntry {
  Key key;
  std::uint32_t point;
};

/// Points 0..n-1 keyed by Key, least first by `Before`, a strict total order on entries (break
/// key ties by the point or a rank of it), so that the order of pops does not depend on the
/// history of insertions and key changes.
template <typename Key, typename Before>
class IndexedHeap {
 public:
  explicit IndexedHeap(std::size_t n, Before before = Before())
      : position_(n, kNone), before_(before) {}

  bool empty() const { return heap_.empty(); }
  std::uint32_t top() const { return heap_.front().point; }

  /// Inserts `point` with `key`, or moves it to `key` if it is in.
  void set(std::uint32_t point, Key key) {
    if (position_[point] == kNone) {
      position_[point] = std::uint32_t(heap_.size());
      heap_.push_back({key, point});
      up(position_[point]);
      return;
    }
    HeapEntry<Key>& e = heap_[position_[point]];
    const HeapEntry<Key> old = e;
    e.key = key;
    if (before_(e, old))
      up(position_[point]);
    else
      down(position_[point]);
  }

  /// Asks the cache for `point`'s entry (and its parent's, which an increase of its key does
  /// not need but a decrease does), ahead of a set() that would otherwise wait for it.
  void prefetch(std::uint32_t point) const {
    const std::uint32_t at = position_[point];
    if (at == kNone) return;
    __builtin_prefetch(&heap_[at]);
    if (at > 0) __builtin_prefetch(&heap_[(at - 1) / kArity]);
  }
  /// Removes the least entry and returns its point.
  std::uint32_t pop() {
    const std::uint32_t top = heap_.front().point;
    position_[top] = kNone;
    const HeapEntry<Key> last = heap_.back();
    heap_.pop_back();
    if (!heap_.empty()) {
      heap_[0] = last;
      position_[last.point] = 0;
      down(0);
    }
    return top;
  }

  /// Replaces the contents by `entries` (each point at most once), in O(n).
  void assign(std::vector<HeapEntry<Key>> entries) {
    for (const auto& e : heap_) position_[e.point] = kNone;
    heap_ = std::move(entries);
    for (std::size_t s = 0; s < heap_.size(); ++s) position_[heap_[s].point] = std::uint32_t(s);
    for (std::size_t s = heap_.size(); s-- > 0;) down(std::uint32_t(s));
  }

 private:
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  static constexpr std::size_t kArity = 4;

  void up(std::uint32_t at) {
    const HeapEntry<Key> e = heap_[at];
    while (at > 0) {
      const std::uint32_t parent = std::uint32_t((at - 1) / kArity);
      if (!before_(e, heap_[parent])) break;
      heap_[at] = heap_[parent];
      position_[heap_[at].point] = at;
      at = parent;
    }
    heap_[at] = e;
    position_[e.point] = at;
  }
  void down(std::uint32_t at) {
    const HeapEntry<Key> e = heap_[at];
    const std::size_t size = heap_.size();
    for (;;) {
      const std::size_t first = kArity * std::size_t(at) + 1;
      if (first >= size) break;
      std::size_t best = first;
      const std::size_t last = std::min(first + kArity, size);
      for (std::size_t c = first + 1; c < last; ++c)
        if (before_(heap_[c], heap_[best])) best = c;
      if (!before_(heap_[best], e)) break;
      heap_[at] = heap_[best];
      position_[heap_[at].point] = at;
      at = std::uint32_t(best);
    }
    heap_[at] = e;
    position_[e.point] = at;
  }

  std::vector<HeapEntry<Key>> heap_;
  std::vector<std::uint32_t> position_;
  Before before_;
};

}  // namespace pf::pointcloud
