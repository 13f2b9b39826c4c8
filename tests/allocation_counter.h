// Heap-allocation counter for tests (after Drake's simulator_limit_malloc_test): malloc and
// friends forward to glibc's __libc_* entry points and count while counting is on; operator
// new/delete forward to malloc/free, so both paths are seen (Eigen and SUNDIALS allocate through
// malloc, the standard library through operator new).
//
// It replaces the global allocation functions, so include it in exactly one translation unit of a
// test executable.
#pragma once

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <new>

extern "C" {
void* __libc_malloc(std::size_t size) noexcept;
void* __libc_calloc(std::size_t count, std::size_t size) noexcept;
void* __libc_realloc(void* pointer, std::size_t size) noexcept;
void* __libc_memalign(std::size_t alignment, std::size_t size) noexcept;
void __libc_free(void* pointer) noexcept;
}

namespace cranelab_test_alloc {
inline std::atomic<bool> g_counting{false};
inline std::atomic<long> g_allocations{0};

inline void note_allocation() {
  if (g_counting.load(std::memory_order_relaxed))
    g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace cranelab_test_alloc
using cranelab_test_alloc::note_allocation;

extern "C" {
void* malloc(std::size_t size) noexcept {
  note_allocation();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  note_allocation();
  return __libc_calloc(count, size);
}
void* realloc(void* pointer, std::size_t size) noexcept {
  note_allocation();
  return __libc_realloc(pointer, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  note_allocation();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** pointer, std::size_t alignment, std::size_t size) noexcept {
  note_allocation();
  *pointer = __libc_memalign(alignment, size);
  return *pointer != nullptr ? 0 : ENOMEM;
}
void free(void* pointer) noexcept { __libc_free(pointer); }
}

void* operator new(std::size_t size) {
  if (void* pointer = std::malloc(size != 0 ? size : 1)) return pointer;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return ::operator new(size); }
void* operator new(std::size_t size, std::align_val_t alignment) {
  note_allocation();
  if (void* pointer = __libc_memalign(static_cast<std::size_t>(alignment), size != 0 ? size : 1))
    return pointer;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t alignment) {
  return ::operator new(size, alignment);
}
void operator delete(void* pointer) noexcept { std::free(pointer); }
void operator delete[](void* pointer) noexcept { std::free(pointer); }
void operator delete(void* pointer, std::size_t) noexcept { std::free(pointer); }
void operator delete[](void* pointer, std::size_t) noexcept { std::free(pointer); }
void operator delete(void* pointer, std::align_val_t) noexcept { std::free(pointer); }
void operator delete[](void* pointer, std::align_val_t) noexcept { std::free(pointer); }
void operator delete(void* pointer, std::size_t, std::align_val_t) noexcept { std::free(pointer); }
void operator delete[](void* pointer, std::size_t, std::align_val_t) noexcept {
  std::free(pointer);
}

namespace cranelab_test_alloc {

// Counts heap allocations between construction and stop().
class AllocationCount {
 public:
  AllocationCount() {
    cranelab_test_alloc::g_allocations.store(0);
    cranelab_test_alloc::g_counting.store(true);
  }
  ~AllocationCount() { cranelab_test_alloc::g_counting.store(false); }
  long stop() {
    cranelab_test_alloc::g_counting.store(false);
    return cranelab_test_alloc::g_allocations.load();
  }
};

}  // namespace cranelab_test_alloc
using cranelab_test_alloc::AllocationCount;
