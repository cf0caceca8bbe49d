// `reorient bench sim`: the simulator's policy and physics steps per second under random actions
// with the object in the hand (the task's reset puts it there; drops auto-reset), per env count
// and thread count, and where the time goes (collision detection, the rest of the physics step,
// observations, the remaining env work).
#include <chrono>
#include <ctime>
#include <sstream>
#include <string>
#include <thread>

#include "bench/benchmarks.h"
#include "engine/core/fs.h"
#include "engine/core/rng.h"
#include "engine/sim/env_pool.h"

namespace reorient::bench {
namespace {

// CPU seconds of this process (all threads): on a shared machine, wall-clock rates measure the
// share of the cores we got; policy steps per CPU second measure the simulator.
double process_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

std::string load_average() {
  std::string s = read_file("/proc/loadavg");
  return s.substr(0, s.find(' ', s.find(' ', s.find(' ') + 1) + 1));
}

}  // namespace

int bench_sim(const std::vector<std::string>& args) {
  std::vector<int> envs = {1, 8, 64}, threads = {1, 2};
  double seconds = 2.0;
  std::string object = "rubiks_cube";
  int solver_iterations = TaskConfig{}.solver_iterations;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const bool has = i + 1 < args.size();
    if (args[i] == "--envs" && has) envs = int_list(args[++i]);
    else if (args[i] == "--threads" && has) threads = int_list(args[++i]);
    else if (args[i] == "--seconds" && has) seconds = std::stod(args[++i]);
    else if (args[i] == "--object" && has) object = args[++i];
    else if (args[i] == "--solver-iterations" && has) solver_iterations = std::stoi(args[++i]);
    else {
      std::fprintf(stderr, "bench sim: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  emit("sim", json{{"hardware_threads", std::thread::hardware_concurrency()},
                   {"load_average", load_average()}});
  using Clock = std::chrono::steady_clock;
  for (int n : envs) {
    for (int t : threads) {
      EnvPoolConfig c;
      c.task.object = object;
      c.task.solver_iterations = solver_iterations;
      c.num_envs = n;
      c.threads = t;
      c.seed = 1;
      EnvPool pool(c);
      pool.reset();
      // A bank of random action batches, drawn before timing.
      Rng rng(2);
      std::vector<torch::Tensor> bank;
      for (int k = 0; k < 16; ++k) {
        torch::Tensor a = torch::empty({n, pool.num_actions()});
        float* p = a.data_ptr<float>();
        for (int i = 0; i < a.numel(); ++i) p[i] = float(rng.uniform(-1, 1));
        bank.push_back(a);
      }
      for (int k = 0; k < 10; ++k) pool.step(bank[k % bank.size()]);  // settle, warm caches
      pool.reset_timers();
      double elapsed = 0, cpu = 0;
      long steps = 0, in_hand = 0, drops = 0, resets = 0;
      while (elapsed < seconds || steps < 20) {
        const auto t0 = Clock::now();
        const double c0 = process_cpu_seconds();
        const PoolStep s = pool.step(bank[steps % bank.size()]);
        cpu += process_cpu_seconds() - c0;
        elapsed += std::chrono::duration<double>(Clock::now() - t0).count();
        ++steps;
        for (const auto& e : s.finished) drops += e.dropped, ++resets;
        for (int i = 0; i < n; ++i) in_hand += pool.env(i).world().object_contacts() > 0;
      }
      const PoolTimers tm = pool.timers();
      const double policy = double(steps) * n;
      auto us = [&](double s) { return 1e6 * s / policy; };
      const double total = tm.collision + tm.solver + tm.observation + tm.other;
      emit("sim", json{{"object", object}, {"solver_iterations", solver_iterations},
                       {"envs", n},
                       {"threads", t},
                       {"policy_steps_per_s", policy / elapsed},
                       {"policy_steps_per_s_per_core", policy / elapsed / std::min(t, n)},
                       {"policy_steps_per_cpu_s", policy / cpu},
                       {"physics_steps_per_s", double(tm.physics_steps) / elapsed},
                       {"physics_steps_per_cpu_s", double(tm.physics_steps) / cpu},
                       {"us_per_policy_step",
                        {{"collision", us(tm.collision)},
                         {"solver", us(tm.solver)},
                         {"observation", us(tm.observation)},
                         {"other", us(tm.other)},
                         {"wall_per_env_step", 1e6 * elapsed * std::min(t, n) / policy}}},
                       {"share", {{"collision", tm.collision / total},
                                  {"solver", tm.solver / total},
                                  {"observation", tm.observation / total},
                                  {"other", tm.other / total}}},
                       {"object_in_contact", double(in_hand) / policy},
                       {"drops_per_1000_steps", 1000.0 * drops / policy},
                       {"episodes_ended", resets},
                       {"faults", pool.faults()},
                       {"seconds", elapsed},
                       {"cpu_seconds", cpu}});
    }
  }
  emit("sim", json{{"load_average_after", load_average()}});
  return 0;
}

}  // namespace reorient::bench
