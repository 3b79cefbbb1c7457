#pragma once
// FNV-1a, 64 bit: a fast, stable (across runs, machines and versions) non-cryptographic hash, for content
// digests in model ids and rendezvous scores. Not for anything an adversary may choose to collide.
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace deflash {

class Fnv1a64 {
 public:
  void add(unsigned char byte) { hash_ = (hash_ ^ byte) * kPrime; }
  void add(const void* bytes, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(bytes);
    for (std::size_t i = 0; i < size; ++i) add(p[i]);
  }
  void add(std::string_view text) { add(text.data(), text.size()); }
  std::uint64_t value() const { return hash_; }

 private:
  static constexpr std::uint64_t kOffsetBasis = 0xcbf29ce484222325ull;
  static constexpr std::uint64_t kPrime = 0x100000001b3ull;
  std::uint64_t hash_ = kOffsetBasis;
};

}  // namespace deflash
