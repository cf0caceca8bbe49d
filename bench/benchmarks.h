// `reorient bench NAME [options]`: benchmarks compiled into the binary. Each prints one JSON
// object per measurement on stdout (one line each), so runs can be compared and plotted.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/sim/env_pool.h"

namespace reorient::bench {

struct Benchmark {
  std::string name;
  std::string help;  ///< usage and what it measures
  std::function<int(const std::vector<std::string>& args)> run;
};

/// Every benchmark of this build.
const std::vector<Benchmark>& all();

/// Prints one measurement as a JSON line (adds "bench": name).
void emit(const std::string& bench, json measurement);

/// The items of a comma-separated option value ("1,16,64" -> {"1", "16", "64"}).
std::vector<std::string> comma_list(const std::string& s);
/// A whole number ("12"; std::invalid_argument naming the text otherwise: "12x", "").
int whole_number(const std::string& s);
/// comma_list's items as whole numbers (std::invalid_argument on an item that is not one).
std::vector<int> int_list(const std::string& s);

/// The small teacher's task (configs/policy_teacher_small.json: the cube from the identity,
/// goals 0.2-0.4 rad about the palm normal), seed 1, for the benchmarks that step it.
EnvPoolConfig small_teacher_env(int envs, int threads, ActorLayout layout = ActorLayout::kTeacher);

/// Seconds per call of f, timed over at least `min_seconds` after one warm-up call.
double time_per_call(const std::function<void()>& f, double min_seconds = 0.5, int min_calls = 3);

/// Entry point of `reorient bench`.
int main(int argc, char** argv);

// Individual benchmarks (one file each).
int bench_blas(const std::vector<std::string>& args);
int bench_sample(const std::vector<std::string>& args);
int bench_encoder(const std::vector<std::string>& args);
int bench_render(const std::vector<std::string>& args);
int bench_tsne(const std::vector<std::string>& args);
int bench_sim(const std::vector<std::string>& args);
int bench_vision(const std::vector<std::string>& args);
int bench_train(const std::vector<std::string>& args);
int bench_student(const std::vector<std::string>& args);
int bench_estimator(const std::vector<std::string>& args);

}  // namespace reorient::bench
