#pragma once
// A bounded queue from one producer thread to one consumer thread (docs/architecture.md "The real-time
// loop": the render thread's frame records -> the frame log's writer). Preallocated and
// lock-free, and the producer never waits: a push into a full queue is refused, for the producer
// to count as lost. Acquire/release on the two indices hands each value over whole.
#include <atomic>
#include <cstddef>
#include <vector>

namespace lapnav::core {

template <class T>
class SpscQueue {
 public:
  explicit SpscQueue(std::size_t capacity) : slots_(capacity + 1) {}  // one slot tells full from empty

  bool push(const T& value) {  // producer only
    const std::size_t head = head_.load(std::memory_order_relaxed);
    const std::size_t next = (head + 1) % slots_.size();
    if (next == tail_.load(std::memory_order_acquire)) return false;
    slots_[head] = value;
    head_.store(next, std::memory_order_release);
    return true;
  }

  bool pop(T& value) {  // consumer only
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    value = slots_[tail];
    tail_.store((tail + 1) % slots_.size(), std::memory_order_release);
    return true;
  }

 private:
  std::vector<T> slots_;
  alignas(64) std::atomic<std::size_t> head_{0};  // the next slot the producer fills
  alignas(64) std::atomic<std::size_t> tail_{0};  // the next slot the consumer takes
};

}  // namespace lapnav::core
