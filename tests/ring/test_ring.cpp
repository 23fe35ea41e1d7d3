// SpscRing (include/planepose/ring.hpp): capacity rounding, full and empty, wrap-around with slots
// reused in place, slots that cannot move, a two-thread stress of millions of items checked for
// order and loss, and the third thread's look at published items (the recorder's pairing).
#include "planepose/ring.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace planepose {
namespace {

TEST(Ring, CapacityIsRoundedUpToAPowerOfTwo) {
  EXPECT_EQ(SpscRing<int>(0).capacity(), 2u);
  EXPECT_EQ(SpscRing<int>(1).capacity(), 2u);
  EXPECT_EQ(SpscRing<int>(2).capacity(), 2u);
  EXPECT_EQ(SpscRing<int>(3).capacity(), 4u);
  EXPECT_EQ(SpscRing<int>(32).capacity(), 32u);
  EXPECT_EQ(SpscRing<int>(33).capacity(), 64u);
  EXPECT_EQ(SpscRing<int>(1000).capacity(), 1024u);
}

TEST(Ring, FullAndEmpty) {
  SpscRing<int> ring(4);
  EXPECT_EQ(ring.front(), nullptr);
  EXPECT_EQ(ring.size(), 0u);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.try_push(int{i})) << i;
  EXPECT_EQ(ring.size(), 4u);
  EXPECT_EQ(ring.claim(), nullptr);
  EXPECT_FALSE(ring.try_push(9));
  ASSERT_NE(ring.front(), nullptr);
  EXPECT_EQ(*ring.front(), 0);
  ring.release();
  EXPECT_NE(ring.claim(), nullptr);  // one slot free again
  for (int i = 1; i < 4; ++i) {
    ASSERT_NE(ring.front(), nullptr);
    EXPECT_EQ(*ring.front(), i);
    ring.release();
  }
  EXPECT_EQ(ring.front(), nullptr);
  EXPECT_EQ(ring.size(), 0u);
}

// Many times round: the order holds across the wrap, and each slot is the same object every
// time (reused in place: a buffer it owns keeps its capacity, nothing is allocated).
TEST(Ring, WrapAroundReusesTheSlotsInPlace) {
  SpscRing<std::vector<int>> ring(4);
  std::vector<const int*> buffers(ring.capacity());
  for (size_t i = 0; i < ring.capacity(); ++i) {
    ring.at(i)->reserve(16);
    buffers[i] = ring.at(i)->data();
  }
  for (int i = 0; i < 1000; ++i) {
    std::vector<int>* s = ring.claim();
    ASSERT_NE(s, nullptr);
    EXPECT_EQ(s, ring.at(static_cast<size_t>(i)));
    s->assign(1 + i % 16, i);
    ring.publish();
    if (i % 3 == 2) continue;  // the ring fills and drains around the wrap
    while (const std::vector<int>* f = ring.front()) {
      ASSERT_FALSE(f->empty());
      EXPECT_EQ(f->size(), static_cast<size_t>(1 + f->front() % 16));
      ring.release();
    }
  }
  for (size_t i = 0; i < ring.capacity(); ++i) {
    EXPECT_EQ(ring.at(i)->data(), buffers[i]) << "slot " << i << " reallocated";
    EXPECT_GE(ring.at(i)->capacity(), 16u);
  }
}

// A slot that can neither move nor copy (as the recorder's, which holds an atomic).
struct Pinned {
  Pinned() = default;
  Pinned(const Pinned&) = delete;
  Pinned& operator=(const Pinned&) = delete;
  std::atomic<int64_t> value{0};
};

TEST(Ring, SlotsThatCannotMove) {
  SpscRing<Pinned> ring(3);
  ASSERT_EQ(ring.capacity(), 4u);
  for (int64_t i = 0; i < 10; ++i) {
    Pinned* s = ring.claim();
    ASSERT_NE(s, nullptr);
    s->value.store(i, std::memory_order_relaxed);
    ring.publish();
    Pinned* f = ring.front();
    ASSERT_EQ(f, s);
    EXPECT_EQ(f->value.load(std::memory_order_relaxed), i);
    ring.release();
  }
}

// Each side yields when it must wait: on a loaded machine (or under TSan) a spinning side would
// otherwise hold the core the other one needs.
TEST(Ring, TwoThreadsMillionsOfItemsInOrderNoneLost) {
  SpscRing<uint64_t> ring(64);
  constexpr uint64_t n = 3'000'000;
  std::thread producer([&] {
    for (uint64_t i = 0; i < n;) {
      if (uint64_t* s = ring.claim()) {
        *s = i * 0x9E3779B97F4A7C15ull;  // a value, not just its index
        ring.publish();
        ++i;
      } else {
        std::this_thread::yield();
      }
    }
  });
  uint64_t expect = 0;
  bool in_order = true;
  while (expect < n) {
    if (const uint64_t* v = ring.front()) {
      in_order = in_order && *v == expect * 0x9E3779B97F4A7C15ull;
      ++expect;
      ring.release();
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  EXPECT_TRUE(in_order);
  EXPECT_EQ(expect, n);
  EXPECT_EQ(ring.front(), nullptr);
  EXPECT_EQ(ring.size(), 0u);
}

// The recorder's protocol: a producer publishes slots, a third thread reads each published
// slot's contents (head() + at()) and writes a decision into it (atomic, release), and the
// consumer takes a slot only once it has its decision (acquire). TSan checks the ordering.
struct Item {
  int64_t payload = 0;  // written by the producer only, before publish()
  std::atomic<int64_t> decision{-1};
};

TEST(Ring, ThirdThreadPeeksPublishedItemsInOrder) {
  SpscRing<Item> ring(16);
  constexpr int64_t n = 300'000;
  std::atomic<bool> ok{true};
  std::thread producer([&] {
    for (int64_t i = 0; i < n;) {
      if (Item* s = ring.claim()) {
        s->payload = i;
        s->decision.store(-1, std::memory_order_relaxed);
        ring.publish();
        ++i;
      } else {
        std::this_thread::yield();
      }
    }
  });
  std::thread decider([&] {
    for (size_t next = 0; next < static_cast<size_t>(n);) {
      if (next < ring.head()) {
        Item* s = ring.at(next);
        if (s->payload != static_cast<int64_t>(next)) ok = false;
        s->decision.store(s->payload * 2, std::memory_order_release);
        ++next;
      } else {
        std::this_thread::yield();
      }
    }
  });
  for (int64_t expect = 0; expect < n;) {
    Item* f = ring.front();
    int64_t d = -1;
    if (f && (d = f->decision.load(std::memory_order_acquire)) >= 0) {
      if (f->payload != expect || d != expect * 2) ok = false;
      ++expect;
      ring.release();
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  decider.join();
  EXPECT_TRUE(ok.load());
  EXPECT_EQ(ring.head(), static_cast<size_t>(n));
  EXPECT_EQ(ring.size(), 0u);
}

}  // namespace
}  // namespace planepose
