// A set of octree voxel keys for one integration step: open addressing with generation stamps,
// so Clear() is O(1) and, once the table has grown to the largest frame, inserting allocates
// nothing (std::unordered_set would allocate a node per key, every frame). Insertion order is
// kept in keys() for iteration.
#pragma once

#include <cstdint>
#include <vector>

#include <octomap/OcTreeKey.h>

namespace pathformer {

class VoxelKeySet {
 public:
  explicit VoxelKeySet(std::size_t initial_capacity = 1 << 12) { Rehash(RoundUp(initial_capacity)); }

  static std::uint64_t Pack(const octomap::OcTreeKey& k) {
    return (std::uint64_t{k[0]} << 32) | (std::uint64_t{k[1]} << 16) | std::uint64_t{k[2]};
  }
  static octomap::OcTreeKey Unpack(std::uint64_t p) {
    return octomap::OcTreeKey(static_cast<octomap::key_type>(p >> 32),
                              static_cast<octomap::key_type>((p >> 16) & 0xffff),
                              static_cast<octomap::key_type>(p & 0xffff));
  }

  void Clear() {
    keys_.clear();
    if (++generation_ == 0) {  // stamp wrapped: forget every slot explicitly, once per 2^32 clears
      for (Slot& s : slots_) s.stamp = 0;
      generation_ = 1;
    }
  }

  // Returns true when `packed` was not in the set yet.
  bool Insert(std::uint64_t packed) {
    if (2 * (keys_.size() + 1) > slots_.size()) Grow();
    std::size_t i = Index(packed);
    while (slots_[i].stamp == generation_) {
      if (slots_[i].key == packed) return false;
      i = (i + 1) & mask_;
    }
    slots_[i] = {packed, generation_};
    keys_.push_back(packed);
    return true;
  }
  bool Insert(const octomap::OcTreeKey& k) { return Insert(Pack(k)); }

  bool Contains(std::uint64_t packed) const {
    std::size_t i = Index(packed);
    while (slots_[i].stamp == generation_) {
      if (slots_[i].key == packed) return true;
      i = (i + 1) & mask_;
    }
    return false;
  }
  bool Contains(const octomap::OcTreeKey& k) const { return Contains(Pack(k)); }

  std::size_t size() const { return keys_.size(); }
  // Packed keys in insertion order.
  const std::vector<std::uint64_t>& keys() const { return keys_; }

 private:
  static std::size_t RoundUp(std::size_t n) {
    std::size_t c = 16;
    while (c < n) c <<= 1;
    return c;
  }
  // Key and stamp side by side: one cache line per probe.
  struct Slot {
    std::uint64_t key;
    std::uint32_t stamp;
  };

  std::size_t Index(std::uint64_t packed) const {
    // Fibonacci hashing: the three 16-bit key components are spread over the high bits.
    return static_cast<std::size_t>((packed * 0x9E3779B97F4A7C15ull) >> shift_) & mask_;
  }
  void Rehash(std::size_t capacity) {
    slots_.assign(capacity, Slot{0, 0});
    generation_ = 1;
    mask_ = capacity - 1;
    int bits = 0;
    while ((std::size_t{1} << bits) < capacity) ++bits;
    shift_ = 64 - bits;
    for (std::uint64_t k : keys_) {
      std::size_t i = Index(k);
      while (slots_[i].stamp == generation_) i = (i + 1) & mask_;
      slots_[i] = {k, generation_};
    }
  }
  void Grow() { Rehash(slots_.size() * 2); }

  std::vector<Slot> slots_;
  std::vector<std::uint64_t> keys_;
  std::uint32_t generation_ = 1;
  std::size_t mask_ = 0;
  int shift_ = 64;
};

}  // namespace pathformer
