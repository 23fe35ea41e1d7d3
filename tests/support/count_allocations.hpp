// Counting replacements of the global allocation functions, for the tests of the promise "no
// allocation per frame once warmed up". Include this header in exactly ONE source file of a test
// binary of its own: it defines operator new/delete (all forms, the nothrow ones too, which
// std::stable_sort's buffer uses) and, where no sanitizer owns them, malloc/calloc/realloc, so
// that allocations inside C libraries (LCM) count as well.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

#include "planepose/core.hpp"  // PLANEPOSE_ASAN, PLANEPOSE_TSAN

namespace planepose::testing {

inline std::atomic<long> g_allocations{0};
inline std::atomic<bool> g_counting{true};

// Allocations counted so far (while counting is on).
inline long allocations() {
  return g_allocations.load(std::memory_order_relaxed);
}
// Counting on or off (on by default), e.g. off during a set-up that is allowed to allocate.
inline void set_counting(bool on) {
  g_counting.store(on, std::memory_order_relaxed);
}
inline void count_one() {
  if (g_counting.load(std::memory_order_relaxed))
    g_allocations.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace planepose::testing

#if PLANEPOSE_ASAN || PLANEPOSE_TSAN
#define PLANEPOSE_COUNT_MALLOC 0
#else
#define PLANEPOSE_COUNT_MALLOC 1
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* malloc(size_t n) noexcept {
  planepose::testing::count_one();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t m) noexcept {
  planepose::testing::count_one();
  return __libc_calloc(n, m);
}
void* realloc(void* p, size_t n) noexcept {
  planepose::testing::count_one();
  return __libc_realloc(p, n);
}
}
#endif

// GCC pairs the inlined free() with the new-expression and warns; the pairing is the one
// intended.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t n) {
#if !PLANEPOSE_COUNT_MALLOC
  planepose::testing::count_one();
#endif
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
#if !PLANEPOSE_COUNT_MALLOC
  planepose::testing::count_one();
#endif
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept {
  return operator new(n, t);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  std::free(p);
}
