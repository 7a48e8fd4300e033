#pragma once
// A latest-value slot between one producer thread and one consumer thread (docs/architecture.md "The
// real-time loop": camera thread -> latest-frame slot -> render thread): a triple buffer. The
// producer fills back() and publishes it; the consumer takes the newest published value, and
// a value published over one not yet taken is a drop, counted. No lock, no allocation after
// construction: the three values are copies of the prototype (a frame buffer sized once), and
// publish() and take() swap indices with one atomic exchange each.
#include <array>
#include <atomic>
#include <cstdint>

namespace lapnav::core {

template <class T>
class LatestSlot {
 public:
  explicit LatestSlot(const T& prototype) : slots_{prototype, prototype, prototype} {}

  // Producer: the value being filled; publish() hands it over and gives a fresh back().
  T& back() { return slots_[back_]; }
  void publish() {
    const std::uint8_t old = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    if (old & kFresh) overwritten_.fetch_add(1, std::memory_order_relaxed);
    back_ = old & kIndex;
  }

  // Consumer: the newest value published since the last take(), or nullptr. The pointer stays
  // valid (and unchanged) until the next take().
  const T* take() {
    if (!(middle_.load(std::memory_order_acquire) & kFresh)) return nullptr;
    front_ = middle_.exchange(front_, std::memory_order_acq_rel) & kIndex;
    return &slots_[front_];
  }

  // Consumer: whether take() would give a value.
  bool fresh() const { return (middle_.load(std::memory_order_acquire) & kFresh) != 0; }

  // Values the consumer never saw because a newer one replaced them.
  std::uint64_t overwritten() const { return overwritten_.load(std::memory_order_relaxed); }

 private:
  static constexpr std::uint8_t kIndex = 3, kFresh = 4;
  std::array<T, 3> slots_;
  std::uint8_t back_ = 0, front_ = 2;  // owned by the producer and the consumer
  std::atomic<std::uint8_t> middle_{1};
  std::atomic<std::uint64_t> overwritten_{0};
};

}  // namespace lapnav::core
