// The bounded lock-free single-producer single-consumer ring of the pipeline's stages and of the
// recorder (the shape of rigtorp's SPSCQueue). Standard library only.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>

namespace planepose {

// Its slots are constructed once and reused in place, so that items that own buffers (vectors)
// keep their capacity and a warmed-up ring allocates nothing; they are never moved, so a slot
// may hold what cannot move (an atomic). Capacity is rounded up to a power of two (at least 2).
//
// Each index counts items since the start (it never wraps in practice): item i lives in slot
// i & mask. The producer publishes item i by storing head = i + 1 (release) after filling the
// slot; the consumer frees it by storing tail = i + 1 (release) after it is done with the slot.
template <class T>
class SpscRing {
 public:
  explicit SpscRing(size_t capacity) {
    size_t n = 2;
    while (n < capacity) n *= 2;
    slots_ = std::make_unique<T[]>(n);
    mask_ = n - 1;
  }
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  // Producer: the slot to fill next, or nullptr when the ring is full; publish() hands it over.
  T* claim() {
    const size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ > mask_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ > mask_) return nullptr;
    }
    return &slots_[head & mask_];
  }
  void publish() {
    head_.store(head_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }
  bool try_push(T&& v) {
    T* s = claim();
    if (!s) return false;
    *s = std::move(v);
    publish();
    return true;
  }

  // Consumer: the oldest item or nullptr; release() frees its slot (the object stays alive).
  T* front() {
    const size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return nullptr;
    }
    return &slots_[tail & mask_];
  }
  void release() {
    tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  // A third thread that looks at published items in order (the recorder's pairing decisions).
  // head() (acquire) synchronises with publish(): every item i < head() is published, and what
  // the producer wrote into its slot before publish() is visible to the caller. It does not
  // keep the slot: once the consumer releases item i the producer may refill its slot, so the
  // caller reads at(i) only while its own protocol holds the consumer off item i (the recorder's
  // writer waits for the decision the third thread is still to write); whatever the third thread
  // writes into a slot that the others read must be atomic.
  size_t head() const { return head_.load(std::memory_order_acquire); }
  T* at(size_t i) { return &slots_[i & mask_]; }

  // Items in the ring now (exact for either side's own view; approximate for a third thread).
  size_t size() const {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  size_t capacity() const { return mask_ + 1; }

 private:
  static constexpr size_t kLine = 64;
  std::unique_ptr<T[]> slots_;
  size_t mask_ = 0;
  alignas(kLine) std::atomic<size_t> head_{0};  // written by the producer
  alignas(kLine) size_t tail_cache_ = 0;        // producer's copy of tail_
  alignas(kLine) std::atomic<size_t> tail_{0};  // written by the consumer
  alignas(kLine) size_t head_cache_ = 0;        // consumer's copy of head_
};

}  // namespace planepose
