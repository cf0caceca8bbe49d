#include "engine/geometry/cloud_codec.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

namespace reorient {
namespace {

std::uint32_t u32_at(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t(static_cast<unsigned char>(b[at + i])) << (8 * i);
  return v;
}

void set_u32(std::string* b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) (*b)[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
}

PointCloud cloud(std::size_t n, float base) {
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    const float f = base + static_cast<float>(i);
    c.push_back({f, -f * 0.5f, f * 1e-3f}, {0.f, 1.f, static_cast<float>(i % 256) / 255.f});
  }
  return c;
}

void expect_malformed(const std::string& bytes, const std::string& what) {
  try {
    decode_clouds(bytes);
    ADD_FAILURE() << "no error for a buffer that should be malformed: " << what;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(CloudCodec, LayoutMatchesTheDocumentedFormat) {
  const PointCloud a = cloud(3, 1.f);
  const PointCloud b = cloud(2, 10.f);
  const std::string bytes = encode_clouds({&a, &b});
  ASSERT_EQ(bytes.size(), 20u + 4 * 2 + 12 * 5 + 3 * 5);
  EXPECT_EQ(bytes.substr(0, 4), "RCLD");
  EXPECT_EQ(u32_at(bytes, 4), 1u);   // version
  EXPECT_EQ(u32_at(bytes, 8), 5u);   // count
  EXPECT_EQ(u32_at(bytes, 12), 3u);  // stride
  EXPECT_EQ(u32_at(bytes, 16), 2u);  // groups
  EXPECT_EQ(u32_at(bytes, 20), 3u);
  EXPECT_EQ(u32_at(bytes, 24), 2u);
  const std::size_t xyz = 28;
  EXPECT_EQ(xyz % 4, 0u);
  float f[3];
  std::memcpy(f, bytes.data() + xyz + 12 * 3, 12);  // first point of the second cloud
  EXPECT_EQ(f[0], 10.f);
  EXPECT_EQ(f[1], -5.f);
  const std::size_t rgb = xyz + 12 * 5;
  EXPECT_EQ(static_cast<unsigned char>(bytes[rgb + 0]), 0);
  EXPECT_EQ(static_cast<unsigned char>(bytes[rgb + 1]), 255);
  EXPECT_EQ(static_cast<unsigned char>(bytes[rgb + 3 * 4 + 2]), 1);  // b of b's 2nd point
}

TEST(CloudCodec, RoundTripTwoGroups) {
  const PointCloud a = cloud(100, -3.f);
  const PointCloud b = cloud(37, 500.f);
  const std::vector<PointCloud> out = decode_clouds(encode_clouds({&a, &b}));
  ASSERT_EQ(out.size(), 2u);
  const PointCloud* in[2] = {&a, &b};
  for (int g = 0; g < 2; ++g) {
    ASSERT_EQ(out[g].size(), in[g]->size());
    for (std::size_t i = 0; i < out[g].size(); ++i) {
      EXPECT_EQ(out[g].xyz(i), in[g]->xyz(i));
      EXPECT_LE((out[g].rgb(i) - in[g]->rgb(i)).cwiseAbs().maxCoeff(), 1e-6f);
    }
  }
}

TEST(CloudCodec, EmptyGroupsAndColourClamping) {
  PointCloud odd;
  odd.push_back({1, 2, 3}, {-0.5f, 1.7f, 0.5f});
  const PointCloud empty;
  const std::vector<PointCloud> out = decode_clouds(encode_clouds({&empty, &odd, &empty}));
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].size(), 0u);
  EXPECT_EQ(out[2].size(), 0u);
  ASSERT_EQ(out[1].size(), 1u);
  EXPECT_EQ(out[1].rgb(0), Eigen::Vector3f(0.f, 1.f, 128.f / 255.f));  // 127.5 rounds up
  EXPECT_EQ(decode_clouds(encode_clouds({})).size(), 0u);
  EXPECT_EQ(encode_clouds({}).size(), 20u);
  EXPECT_THROW(encode_clouds({&odd, nullptr}), std::invalid_argument);
}

TEST(CloudCodec, MalformedBuffersThrow) {
  const PointCloud a = cloud(4, 0.f);
  const PointCloud b = cloud(3, 0.f);
  const std::string good = encode_clouds({&a, &b});
  ASSERT_NO_THROW(decode_clouds(good));
  expect_malformed("", "shorter than the 20-byte header");
  expect_malformed(good.substr(0, 19), "shorter than the 20-byte header");
  expect_malformed(good.substr(0, good.size() - 1), "the layout needs");
  expect_malformed(good + "x", "the layout needs");
  std::string bad = good;
  bad[0] = 'X';
  expect_malformed(bad, "bad magic");
  bad = good;
  set_u32(&bad, 4, 2);
  expect_malformed(bad, "unsupported version 2");
  bad = good;
  set_u32(&bad, 12, 4);
  expect_malformed(bad, "stride 4");
  bad = good;
  set_u32(&bad, 20, 5);
  expect_malformed(bad, "group sizes sum to 8, count is 7");
  bad = good;
  set_u32(&bad, 16, 0xffffffffu);  // absurd group count: refused before allocating
  expect_malformed(bad, "groups need");
}

}  // namespace
}  // namespace reorient
