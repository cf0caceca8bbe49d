// `reorient bench train`: env steps/s of the whole PPO training loop (collection + update) of the
// small teacher (configs/policy_teacher_small.json: 128 envs x 32 steps, actor and critic
// (256, 128)) per thread configuration: env-pool threads stepping the physics and torch's
// threads for the networks (the policy's actions during collection and the update). The first
// configuration is the baseline the others are reported against, measured in the same run.
// `--ranks 1,2` measures each layout also as R data-parallel ranks (engine/learn/collective.h):
// R processes of this binary (exec'd, not forked: torch's thread pools do not survive a fork),
// each with its own `--envs` envs and the layout's threads, averaging gradients over c10d Gloo on
// loopback; the figure is all ranks' env steps per second, and the all-reduce's share of the
// update is reported beside it.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include "bench/benchmarks.h"
#include "engine/core/fs.h"
#include "engine/jobs/sim_vec_env.h"
#include "engine/learn/collective.h"
#include "engine/learn/free_port.h"
#include "engine/learn/ppo_config.h"
#include "engine/learn/ppo_runner.h"
#include "engine/nn/threads.h"

namespace reorient::bench {
namespace {

/// "E:T": E env threads, T torch threads ("2" alone: both).
std::pair<int, int> parse_layout(const std::string& s) {
  const auto colon = s.find(':');
  const int e = whole_number(s.substr(0, colon));
  const int t = colon == std::string::npos ? e : whole_number(s.substr(colon + 1));
  if (e < 1 || t < 1)
    throw std::invalid_argument("--threads: a layout is E:T with E, T >= 1, got \"" + s + "\"");
  return {e, t};
}

struct Measured {
  double rate = 0, collect = 0, learn = 0;  ///< env steps/s (all ranks), s per iteration
  double allreduce = 0;                     ///< s per iteration averaging gradients
};

/// One layout's loop in this process, as one rank of `collective` (null: alone).
Measured measure(int envs, int env_threads, int torch_threads, int warmup, int iterations,
                 const std::shared_ptr<learn::Collective>& collective) {
  nn::set_torch_threads(torch_threads);
  SimVecEnv env(small_teacher_env(envs, env_threads));
  learn::IdentityActorInput input(env.spec());
  learn::PpoConfig ppo = learn::ppo_preset(Preset::kSmall);
  ppo.policy.actor_hidden = {256, 128};
  ppo.policy.critic_hidden = {256, 128};
  ppo.policy.init_std = 0.25;
  ppo.runner.num_steps_per_env = 32;
  learn::PpoRunner runner(env, input, ppo);
  runner.distribute(collective);
  for (int i = 0; i < warmup; ++i) runner.iterate();
  Measured m;
  for (int i = 0; i < iterations; ++i) {
    const learn::IterationStats s = runner.iterate();
    m.collect += s.collection_s;
    m.learn += s.learn_s;
    m.allreduce += s.update.allreduce_s;
  }
  const int world = collective ? collective->world() : 1;
  const double steps = static_cast<double>(envs) * ppo.runner.num_steps_per_env * iterations * world;
  m.rate = steps / (m.collect + m.learn);
  m.collect /= iterations;
  m.learn /= iterations;
  m.allreduce /= iterations;
  return m;
}

/// R ranks of `bench train --rank-child`, exec'd with torchrun's variables; rank 0's figures.
Measured measure_ranks(int ranks, int envs, int env_threads, int torch_threads, int warmup,
                       int iterations) {
  const std::string exe = std::filesystem::read_symlink("/proc/self/exe").string();
  const auto result = std::filesystem::temp_directory_path() /
                      ("reorient_bench_train_" + std::to_string(getpid()) + ".json");
  std::filesystem::remove(result);
  const int port = learn::free_loopback_port();
  std::vector<pid_t> pids;
  for (int r = 0; r < ranks; ++r) {
    const pid_t pid = fork();
    if (pid < 0) throw std::runtime_error("bench train: fork failed");
    if (pid == 0) {
      setenv("RANK", std::to_string(r).c_str(), 1);
      setenv("WORLD_SIZE", std::to_string(ranks).c_str(), 1);
      setenv("MASTER_ADDR", "127.0.0.1", 1);
      setenv("MASTER_PORT", std::to_string(port).c_str(), 1);
      const std::vector<std::string> a = {
          exe, "bench", "train", "--rank-child", result.string(), "--envs", std::to_string(envs),
          "--threads", std::to_string(env_threads) + ":" + std::to_string(torch_threads),
          "--warmup", std::to_string(warmup), "--iterations", std::to_string(iterations)};
      std::vector<char*> argv;
      for (const auto& s : a) argv.push_back(const_cast<char*>(s.c_str()));
      argv.push_back(nullptr);
      execv(exe.c_str(), argv.data());
      _exit(127);
    }
    pids.push_back(pid);
  }
  bool ok = true;
  for (const pid_t p : pids) {
    int st = 0;
    waitpid(p, &st, 0);
    ok = ok && WIFEXITED(st) && WEXITSTATUS(st) == 0;
  }
  if (!ok || !std::filesystem::exists(result))
    throw std::runtime_error("bench train: a rank of the " + std::to_string(ranks) +
                             "-rank measurement failed");
  const json j = json::parse(read_file(result));
  std::filesystem::remove(result);
  return {j.at("rate").get<double>(), j.at("collect").get<double>(), j.at("learn").get<double>(),
          j.at("allreduce").get<double>()};
}

}  // namespace

int bench_train(const std::vector<std::string>& args) {
  std::vector<std::string> layouts = {"1", "2:1", "2"};
  std::vector<int> ranks = {1};
  std::string rank_child;  // internal: this process is one rank; rank 0 writes its figures here
  int iterations = 8, warmup = 2, envs = 128;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const bool has = i + 1 < args.size();
    if (args[i] == "--threads" && has) layouts = comma_list(args[++i]);
    else if (args[i] == "--iterations" && has) iterations = whole_number(args[++i]);
    else if (args[i] == "--warmup" && has) warmup = whole_number(args[++i]);
    else if (args[i] == "--envs" && has) envs = whole_number(args[++i]);
    else if (args[i] == "--ranks" && has) ranks = int_list(args[++i]);
    else if (args[i] == "--rank-child" && has) rank_child = args[++i];
    else {
      std::fprintf(stderr, "bench train: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  if (iterations < 1 || warmup < 0 || envs < 1) {
    std::fprintf(stderr, "bench train: --iterations and --envs must be >= 1, --warmup >= 0\n");
    return 2;
  }
  for (const int r : ranks)
    if (r < 1 || r > 64) {
      std::fprintf(stderr, "bench train: --ranks must be 1..64, got %d\n", r);
      return 2;
    }
  std::vector<std::pair<int, int>> parsed;
  for (const std::string& l : layouts) parsed.push_back(parse_layout(l));
  if (!rank_child.empty()) {
    auto c = learn::Collective::connect(learn::RankInfo::from_environment());
    const Measured m = measure(envs, parsed.at(0).first, parsed.at(0).second, warmup, iterations, c);
    if (c->is_root())
      write_file_atomic(rank_child,
                        json{{"rate", m.rate}, {"collect", m.collect}, {"learn", m.learn},
                             {"allreduce", m.allreduce}}
                            .dump());
    return 0;
  }
  emit("train", json{{"hardware_threads", std::thread::hardware_concurrency()},
                     {"envs", envs},
                     {"iterations", iterations},
                     {"task", "configs/policy_teacher_small.json"}});
  double baseline = 0;
  for (const auto& [env_threads, torch_threads] : parsed) {
    for (const int r : ranks) {
      const Measured m = r == 1 ? measure(envs, env_threads, torch_threads, warmup, iterations, nullptr)
                                : measure_ranks(r, envs, env_threads, torch_threads, warmup,
                                                iterations);
      if (baseline == 0) baseline = m.rate;
      emit("train", json{{"ranks", r},
                         {"env_threads", env_threads},
                         {"torch_threads", torch_threads},
                         {"envs_per_rank", envs},
                         {"env_steps_per_s", m.rate},
                         {"s_per_iteration", {{"collection", m.collect},
                                              {"update", m.learn},
                                              {"of_which_allreduce", m.allreduce}}},
                         {"vs_first", m.rate / baseline}});
    }
  }
  return 0;
}

}  // namespace reorient::bench
