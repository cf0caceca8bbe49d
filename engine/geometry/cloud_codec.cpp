#include "engine/geometry/cloud_codec.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace reorient {
namespace {

constexpr char kMagic[4] = {'R', 'C', 'L', 'D'};
constexpr std::uint32_t kVersion = 1;
constexpr std::uint32_t kStride = 3;
constexpr std::size_t kFixedHeader = 20;

void put_u32(std::string* out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

std::uint32_t get_u32(std::string_view bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) {
    v |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
  }
  return v;
}

std::uint8_t to_u8(float c) {
  if (!(c > 0.f)) return 0;  // also NaN
  if (c >= 1.f) return 255;
  return static_cast<std::uint8_t>(std::lround(c * 255.f));
}

[[noreturn]] void malformed(const std::string& what) {
  throw std::invalid_argument("decode_clouds: malformed buffer: " + what);
}

}  // namespace

std::string encode_clouds(const std::vector<const PointCloud*>& clouds) {
  std::uint64_t total = 0;
  for (std::size_t g = 0; g < clouds.size(); ++g) {
    if (clouds[g] == nullptr) {
      throw std::invalid_argument("encode_clouds: cloud " + std::to_string(g) + " is null");
    }
    total += clouds[g]->size();
  }
  if (total > std::numeric_limits<std::uint32_t>::max() ||
      clouds.size() > std::numeric_limits<std::uint32_t>::max()) {
    throw std::invalid_argument("encode_clouds: too many points for a uint32 count");
  }
  std::string out;
  out.reserve(kFixedHeader + 4 * clouds.size() + 15 * total);
  out.append(kMagic, 4);
  put_u32(&out, kVersion);
  put_u32(&out, static_cast<std::uint32_t>(total));
  put_u32(&out, kStride);
  put_u32(&out, static_cast<std::uint32_t>(clouds.size()));
  for (const PointCloud* c : clouds) put_u32(&out, static_cast<std::uint32_t>(c->size()));
  for (const PointCloud* c : clouds) {
    for (std::size_t i = 0; i < c->size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        std::uint32_t bits;
        const float f = c->point(i)[k];
        std::memcpy(&bits, &f, 4);
        put_u32(&out, bits);
      }
    }
  }
  for (const PointCloud* c : clouds) {
    for (std::size_t i = 0; i < c->size(); ++i) {
      for (int k = 3; k < 6; ++k) out.push_back(static_cast<char>(to_u8(c->point(i)[k])));
    }
  }
  return out;
}

std::vector<PointCloud> decode_clouds(std::string_view bytes) {
  if (bytes.size() < kFixedHeader) {
    malformed(std::to_string(bytes.size()) + " bytes, shorter than the 20-byte header");
  }
  if (std::memcmp(bytes.data(), kMagic, 4) != 0) malformed("bad magic (expected \"RCLD\")");
  const std::uint32_t version = get_u32(bytes, 4);
  if (version != kVersion) malformed("unsupported version " + std::to_string(version));
  const std::uint32_t count = get_u32(bytes, 8);
  const std::uint32_t stride = get_u32(bytes, 12);
  if (stride != kStride) malformed("stride " + std::to_string(stride) + ", expected 3");
  const std::uint32_t groups = get_u32(bytes, 16);
  const std::uint64_t header = kFixedHeader + 4ull * groups;
  const std::uint64_t expected = header + 15ull * count;
  if (bytes.size() < header) {
    malformed(std::to_string(groups) + " groups need a " + std::to_string(header) +
              "-byte header, the buffer has " + std::to_string(bytes.size()) + " bytes");
  }
  std::vector<std::uint32_t> sizes(groups);
  std::uint64_t sum = 0;
  for (std::uint32_t g = 0; g < groups; ++g) {
    sizes[g] = get_u32(bytes, kFixedHeader + 4ull * g);
    sum += sizes[g];
  }
  if (sum != count) {
    malformed("group sizes sum to " + std::to_string(sum) + ", count is " +
              std::to_string(count));
  }
  if (bytes.size() != expected) {
    malformed(std::to_string(bytes.size()) + " bytes, the layout needs " +
              std::to_string(expected));
  }
  std::vector<PointCloud> clouds;
  clouds.reserve(groups);
  std::size_t xyz_at = static_cast<std::size_t>(header);
  std::size_t rgb_at = static_cast<std::size_t>(header + 12ull * count);
  for (std::uint32_t g = 0; g < groups; ++g) {
    PointCloud c(sizes[g]);
    for (std::size_t i = 0; i < sizes[g]; ++i) {
      float* p = c.point(i);
      for (int k = 0; k < 3; ++k, xyz_at += 4) {
        const std::uint32_t bits = get_u32(bytes, xyz_at);
        std::memcpy(&p[k], &bits, 4);
      }
      for (int k = 3; k < 6; ++k, ++rgb_at) {
        p[k] = static_cast<float>(static_cast<unsigned char>(bytes[rgb_at])) / 255.f;
      }
    }
    clouds.push_back(std::move(c));
  }
  return clouds;
}

}  // namespace reorient
