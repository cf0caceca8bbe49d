// Mathematical constants, defined once (M_PI is POSIX, not standard C++17).
#pragma once

namespace reorient {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr float kPiF = 3.14159265358979323846f;

}  // namespace reorient
