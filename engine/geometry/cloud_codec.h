// The binary wire format in which the server streams point clouds to the browser.
//
// Layout (all integers uint32 little-endian, floats IEEE-754 float32 little-endian):
//
//   offset              size            field
//   0                   4               magic "RCLD" (bytes 'R' 'C' 'L' 'D')
//   4                   4               version = 1
//   8                   4               count: total number of points over all clouds
//   12                  4               stride = 3: float32 components per point in the xyz block
//   16                  4               groups: number of clouds
//   20                  4 * groups      points in each cloud, in order (they sum to count)
//   20 + 4 * groups     12 * count      xyz of every point, cloud after cloud
//   20 + 4g + 12 count  3 * count       rgb as uint8 (rgb in [0, 1] * 255, rounded, clamped)
//
// The header is 20 + 4 * groups bytes, a multiple of 4, so a JavaScript reader can view the xyz
// block in place: new Float32Array(buffer, 20 + 4 * groups, 3 * count), and the colours as
// new Uint8Array(buffer, 20 + 4 * groups + 12 * count, 3 * count). The buffer holds exactly
// these bytes, nothing after them.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "engine/geometry/point_cloud.h"

namespace reorient {

/// Encode the clouds (none may be null; std::invalid_argument otherwise, or when the total
/// point count does not fit a uint32).
std::string encode_clouds(const std::vector<const PointCloud*>& clouds);

/// Decode a buffer written by encode_clouds (colours come back quantised to 1/255). Throws
/// std::invalid_argument naming the problem for a malformed buffer: wrong magic, version or
/// stride, group counts that do not sum to count, or a size other than the layout's.
std::vector<PointCloud> decode_clouds(std::string_view bytes);

}  // namespace reorient
