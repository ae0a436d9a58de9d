// FNV-1a, 64 bit (Fowler, Noll, Vo): a non-cryptographic hash that, unlike
// std::hash and absl::Hash, is the same in every build and on every platform,
// so its values can be stored: the numerics fingerprint (runner/provenance.h)
// and a run's identity (server/store: runs.identity).
//
// Thread safety: a value type.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace mmrl {

class Fnv1a {
 public:
  void Bytes(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h_ = (h_ ^ p[i]) * 0x100000001b3ULL;
  }
  void U64(uint64_t v) { Bytes(&v, sizeof v); }
  void Double(double v) { U64(std::bit_cast<uint64_t>(v)); }
  // The length, then the bytes: "ab" + "c" and "a" + "bc" differ.
  void Text(std::string_view s) {
    U64(s.size());
    Bytes(s.data(), s.size());
  }
  uint64_t value() const { return h_; }
  // 16 lower-case hex digits.
  std::string Hex() const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
    return buf;
  }

 private:
  uint64_t h_ = 0xcbf29ce484222325ULL;
};

}  // namespace mmrl
