#include "engine/core/rng.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace reorient {
namespace {

std::uint64_t splitmix64(std::uint64_t* x) {
  std::uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

inline std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

void Rng::reseed(std::uint64_t seed) {
  std::uint64_t x = seed;
  for (auto& s : s_) s = splitmix64(&x);
  has_spare_ = false;
  spare_ = 0.0;
}

std::uint64_t Rng::next_u64() {
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

double Rng::uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

double Rng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u1 = uniform();
  while (u1 <= 0.0) u1 = uniform();
  const double u2 = uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 2.0 * M_PI * u2;
  spare_ = r * std::sin(a);
  has_spare_ = true;
  return r * std::cos(a);
}

double Rng::normal(double mean, double stddev) { return mean + stddev * normal(); }

std::uint64_t Rng::below(std::uint64_t n) {
  if (n == 0) throw std::invalid_argument("Rng::below: n must be > 0");
  const std::uint64_t limit = ~std::uint64_t{0} - (~std::uint64_t{0} % n);
  std::uint64_t x;
  do {
    x = next_u64();
  } while (x >= limit);
  return x % n;
}

Rng Rng::split(std::uint64_t stream_id) const {
  std::uint64_t x = s_[0] ^ rotl(s_[1], 13) ^ rotl(s_[2], 29) ^ rotl(s_[3], 47);
  x ^= splitmix64(&stream_id);
  return Rng(splitmix64(&x));
}

std::string Rng::state() const {
  char buf[4 * 17 + 32];
  int n = std::snprintf(buf, sizeof buf, "%016llx%016llx%016llx%016llx%d",
                        (unsigned long long)s_[0], (unsigned long long)s_[1],
                        (unsigned long long)s_[2], (unsigned long long)s_[3], has_spare_ ? 1 : 0);
  std::string out(buf, n);
  if (has_spare_) {
    char sb[32];
    std::snprintf(sb, sizeof sb, ":%a", spare_);
    out += sb;
  }
  return out;
}

void Rng::set_state(const std::string& s) {
  if (s.size() < 65) throw std::invalid_argument("Rng::set_state: state string too short");
  std::uint64_t v[4];
  for (int i = 0; i < 4; ++i) {
    try {
      std::size_t used = 0;
      v[i] = std::stoull(s.substr(i * 16, 16), &used, 16);
      if (used != 16) throw std::invalid_argument("");
    } catch (...) {
      throw std::invalid_argument("Rng::set_state: malformed state string");
    }
  }
  const char spare_flag = s[64];
  if (spare_flag != '0' && spare_flag != '1')
    throw std::invalid_argument("Rng::set_state: malformed state string");
  double spare = 0.0;
  if (spare_flag == '1') {
    if (s.size() < 67 || s[65] != ':')
      throw std::invalid_argument("Rng::set_state: malformed state string");
    spare = std::strtod(s.c_str() + 66, nullptr);
  }
  for (int i = 0; i < 4; ++i) s_[i] = v[i];
  has_spare_ = spare_flag == '1';
  spare_ = spare;
}

}  // namespace reorient
