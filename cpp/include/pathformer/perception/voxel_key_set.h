// A set of octree voxel keys for one integration step: open addressing with generation stamps,
// so Clear() is O(1) and, once the table has grown to the largest frame, inserting allocates
// nothing (std::unordered_set would allocate a node per key, every frame). Insertion order is
// kept in keys() for iteration.
//
// Dense box (SetBox): keys inside an axis-aligned key box are tracked in a bitmap instead, one bit
// per voxel, several times cheaper per insert than a table probe; keys outside it still use the
// table. The ray voxels of a frame all lie in the box of the camera origin and the ray ends (a
// ray's voxels lie in the box of its two end voxels), so OccupancyMap sets that box and the table
// is then never touched. Clear() resets exactly the bits that were set (O(inserted keys)).
#pragma once

#include <cstddef>  // before OcTreeKey.h, which uses size_t without including it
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
    if (box_on_) {
      for (std::uint64_t k : keys_) {
        std::size_t bit;
        if (BoxBit(k, &bit)) bits_[bit >> 6] &= ~(std::uint64_t{1} << (bit & 63));
      }
      box_on_ = false;
    }
    keys_.clear();
    table_size_ = 0;
    if (++generation_ == 0) {  // stamp wrapped: forget every slot explicitly, once per 2^32 clears
      for (Slot& s : slots_) s.stamp = 0;
      generation_ = 1;
    }
  }

  // Box mode for the keys in [lo, hi] (inclusive, per axis) until the next Clear(). Call on an
  // empty set (right after Clear()); returns false (and stays in table mode) when the set is not
  // empty, the box is empty or it has more than max_voxels voxels. The bitmap only grows (no
  // allocation once the largest box has been seen).
  bool SetBox(const octomap::OcTreeKey& lo, const octomap::OcTreeKey& hi,
              std::size_t max_voxels = std::size_t{1} << 27) {
    if (!keys_.empty() || box_on_) return false;
    std::size_t n = 1;
    for (int a = 0; a < 3; ++a) {
      if (hi[a] < lo[a]) return false;
      box_lo_[a] = lo[a];
      box_n_[a] = std::size_t{hi[a]} - lo[a] + 1;
      n *= box_n_[a];
    }
    if (n > max_voxels) return false;
    const std::size_t words = (n + 63) / 64;
    if (bits_.size() < words) bits_.resize(words, 0);  // new words are zero; old ones were reset
    box_on_ = true;
    return true;
  }
  bool box_on() const { return box_on_; }

  // Returns true when `packed` was not in the set yet.
  bool Insert(std::uint64_t packed) {
    std::size_t bit;
    if (box_on_ && BoxBit(packed, &bit)) {
      std::uint64_t& w = bits_[bit >> 6];
      const std::uint64_t m = std::uint64_t{1} << (bit & 63);
      if (w & m) return false;
      w |= m;
      keys_.push_back(packed);
      return true;
    }
    if (2 * (table_size_ + 1) > slots_.size()) Grow();
    std::size_t i = Index(packed);
    while (slots_[i].stamp == generation_) {
      if (slots_[i].key == packed) return false;
      i = (i + 1) & mask_;
    }
    slots_[i] = {packed, generation_};
    keys_.push_back(packed);
    ++table_size_;
    return true;
  }
  bool Insert(const octomap::OcTreeKey& k) { return Insert(Pack(k)); }

  bool Contains(std::uint64_t packed) const {
    std::size_t bit;
    if (box_on_ && BoxBit(packed, &bit)) return (bits_[bit >> 6] >> (bit & 63)) & 1;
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
  // The bit of a packed key inside the box (false: outside it).
  bool BoxBit(std::uint64_t packed, std::size_t* bit) const {
    const std::size_t x = static_cast<std::size_t>(packed >> 32) - box_lo_[0];
    const std::size_t y = static_cast<std::size_t>((packed >> 16) & 0xffff) - box_lo_[1];
    const std::size_t z = static_cast<std::size_t>(packed & 0xffff) - box_lo_[2];
    // Below the box the unsigned differences wrap around to huge values: one compare per axis.
    if (x >= box_n_[0] || y >= box_n_[1] || z >= box_n_[2]) return false;
    *bit = (x * box_n_[1] + y) * box_n_[2] + z;
    return true;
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
      std::size_t bit;
      if (box_on_ && BoxBit(k, &bit)) continue;  // in the bitmap, not the table
      std::size_t i = Index(k);
      while (slots_[i].stamp == generation_) i = (i + 1) & mask_;
      slots_[i] = {k, generation_};
    }
  }
  void Grow() { Rehash(slots_.size() * 2); }

  std::vector<Slot> slots_;
  std::vector<std::uint64_t> keys_;
  std::size_t table_size_ = 0;  // keys of keys_ held by the table (not the bitmap)
  // Box mode: bits_[i] covers box voxels 64 i .. 64 i + 63 (x-major, then y, then z); every bit
  // is zero whenever box_on_ is false.
  std::vector<std::uint64_t> bits_;
  std::size_t box_lo_[3] = {0, 0, 0};
  std::size_t box_n_[3] = {0, 0, 0};
  bool box_on_ = false;
  std::uint32_t generation_ = 1;
  std::size_t mask_ = 0;
  int shift_ = 64;
};

}  // namespace pathformer
