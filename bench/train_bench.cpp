// `reorient bench train`: env steps/s of the whole PPO training loop (collection + update) of the
// small teacher (configs/policy_teacher_small.json: 128 envs x 32 steps, actor and critic
// (256, 128)) per thread configuration: env-pool threads stepping the physics and torch's
// threads for the networks (the policy's actions during collection and the update). The first
// configuration is the baseline the others are reported against, measured in the same run.
#include <string>
#include <thread>

#include "bench/benchmarks.h"
#include "engine/jobs/sim_vec_env.h"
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

}  // namespace

int bench_train(const std::vector<std::string>& args) {
  std::vector<std::string> layouts = {"1", "2:1", "2"};
  int iterations = 8, warmup = 2, envs = 128;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const bool has = i + 1 < args.size();
    if (args[i] == "--threads" && has) layouts = comma_list(args[++i]);
    else if (args[i] == "--iterations" && has) iterations = whole_number(args[++i]);
    else if (args[i] == "--warmup" && has) warmup = whole_number(args[++i]);
    else if (args[i] == "--envs" && has) envs = whole_number(args[++i]);
    else {
      std::fprintf(stderr, "bench train: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  if (iterations < 1 || warmup < 0 || envs < 1) {
    std::fprintf(stderr, "bench train: --iterations and --envs must be >= 1, --warmup >= 0\n");
    return 2;
  }
  std::vector<std::pair<int, int>> parsed;
  for (const std::string& l : layouts) parsed.push_back(parse_layout(l));
  emit("train", json{{"hardware_threads", std::thread::hardware_concurrency()},
                     {"envs", envs},
                     {"iterations", iterations},
                     {"task", "configs/policy_teacher_small.json"}});
  double baseline = 0;
  for (const auto& [env_threads, torch_threads] : parsed) {
    nn::set_torch_threads(torch_threads);
    SimVecEnv env(small_teacher_env(envs, env_threads));
    learn::IdentityActorInput input(env.spec());
    learn::PpoConfig ppo = learn::ppo_preset(Preset::kSmall);
    ppo.policy.actor_hidden = {256, 128};
    ppo.policy.critic_hidden = {256, 128};
    ppo.policy.init_std = 0.25;
    ppo.runner.num_steps_per_env = 32;
    learn::PpoRunner runner(env, input, ppo);
    for (int i = 0; i < warmup; ++i) runner.iterate();
    double collect = 0, learn = 0;
    for (int i = 0; i < iterations; ++i) {
      const learn::IterationStats s = runner.iterate();
      collect += s.collection_s;
      learn += s.learn_s;
    }
    const double steps = static_cast<double>(envs) * ppo.runner.num_steps_per_env * iterations;
    const double rate = steps / (collect + learn);
    if (baseline == 0) baseline = rate;
    emit("train", json{{"env_threads", env_threads},
                       {"torch_threads", torch_threads},
                       {"env_steps_per_s", rate},
                       {"collection_env_steps_per_s", steps / collect},
                       {"s_per_iteration", {{"collection", collect / iterations},
                                            {"update", learn / iterations}}},
                       {"vs_first", rate / baseline}});
  }
  return 0;
}

}  // namespace reorient::bench
