// Deterministic random numbers: the same seed gives the same stream on every platform
// (no std:: distributions, whose output is implementation-defined). The state serialises to a
// string so checkpoints can resume the exact stream.
#pragma once

#include <cstdint>
#include <string>

namespace reorient {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) { reseed(seed); }
  void reseed(std::uint64_t seed);

  std::uint64_t next_u64();                 ///< xoshiro256** step
  double uniform();                         ///< [0, 1), 53 random bits
  double uniform(double lo, double hi);     ///< [lo, hi)
  double normal();                          ///< N(0, 1), Box-Muller (pairs cached)
  double normal(double mean, double stddev);
  std::uint64_t below(std::uint64_t n);     ///< uniform integer in [0, n), unbiased; n > 0
  bool bernoulli(double p) { return uniform() < p; }

  /// An independent child stream (for per-object / per-env / per-thread streams).
  Rng split(std::uint64_t stream_id) const;

  std::string state() const;                ///< serialise (hex)
  void set_state(const std::string& s);     ///< throws std::invalid_argument on a bad string

 private:
  std::uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace reorient
