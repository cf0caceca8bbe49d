// Wall-clock timing of code sections (steady clock, seconds as double).
//
//   Stopwatch sw;            // starts now
//   work();
//   double s = sw.seconds(); // since the start
//   double l = sw.lap();     // since the start or the previous lap, and restarts
#pragma once

#include <chrono>

namespace reorient {

class Stopwatch {
 public:
  using Clock = std::chrono::steady_clock;
  Stopwatch() : start_(Clock::now()) {}
  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  double lap() {
    const auto now = Clock::now();
    const double s = std::chrono::duration<double>(now - start_).count();
    start_ = now;
    return s;
  }
  void restart() { start_ = Clock::now(); }

 private:
  Clock::time_point start_;
};

}  // namespace reorient
