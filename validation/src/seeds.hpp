#pragma once
// The seed mixing of the Monte Carlo (validation/src only): SplitMix64's
// finaliser, so that nearby seeds (trial t and t + 1) give unrelated streams.
#include <cstdint>

namespace pointcal::validation {

inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace pointcal::validation
