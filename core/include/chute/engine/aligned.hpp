#pragma once
// Per-grain arrays that start on a cache line.
//
// The step reads and writes the particle arrays four grains (32 bytes) at a time. A plain
// std::vector<double> starts wherever malloc puts it, 16 bytes into a line for large
// arrays, so that every other four-grain load or store straddles two lines; these arrays
// start on a 64-byte line instead, and a group of four grains starting at a multiple of
// four never straddles.
#include <cstddef>
#include <new>
#include <vector>

namespace chute {

inline constexpr std::size_t kCacheLine = 64;

/// std::allocator with every allocation aligned to a cache line.
template <class T>
struct CacheLineAllocator {
  using value_type = T;
  CacheLineAllocator() noexcept = default;
  template <class U>
  CacheLineAllocator(const CacheLineAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{kCacheLine}));
  }
  void deallocate(T* p, std::size_t n) noexcept {
    ::operator delete(p, n * sizeof(T), std::align_val_t{kCacheLine});
  }
  template <class U>
  bool operator==(const CacheLineAllocator<U>&) const noexcept { return true; }
};

/// One value per grain, starting on a cache line.
template <class T>
using GrainVector = std::vector<T, CacheLineAllocator<T>>;

}  // namespace chute
