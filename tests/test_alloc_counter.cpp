// The counting global allocator shared by the "no heap allocation" tests
// (test_field_cache.cpp, test_online_calibrator.cpp). Every non-aligned
// new/delete form is replaced so that each new/delete pair matches (ASan checks
// alloc-dealloc matching); they only count.
#include "alloc_counter.hpp"
#include "test_support.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_allocations{0};
void* counted_alloc(std::size_t size) noexcept {
  ++g_allocations;
  return std::malloc(size == 0 ? 1 : size);
}
}  // namespace

void* operator new(std::size_t size) {
  if (void* p = counted_alloc(size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  if (void* p = counted_alloc(size)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return counted_alloc(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return counted_alloc(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

long magcal::test::allocation_count() { return g_allocations.load(); }

namespace {
int* volatile g_sink = nullptr;  // keeps the compiler from removing new/delete pairs (-fallocation-dce)
}  // namespace

TEST_CASE("allocation counter counts every global new") {
  const long before = magcal::test::allocation_count();
  g_sink = new int(1);
  delete g_sink;
  g_sink = new int[4];
  delete[] g_sink;
  g_sink = new (std::nothrow) int(2);
  delete g_sink;
  CHECK(magcal::test::allocation_count() - before == 3);
}
