#include "engine/learn/ppo_runner.h"

#include <ATen/CPUGeneratorImpl.h>

#include <chrono>
#include <cmath>
#include <map>

#include "engine/core/error.h"
#include "engine/core/timer.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/policy_checkpoint.h"

namespace reorient::learn {
std::vector<std::pair<std::string, double>> episode_window_means(
    const std::deque<FinishedEpisode>& w) {
  double ret = 0, length = 0, successes = 0, success = 0, cs = 0, dropped = 0, rot = 0, fault = 0;
  for (const auto& e : w) {
    ret += e.ret;
    length += e.length;
    successes += e.successes;
    success += e.success();
    cs += e.consecutive_successes;
    dropped += e.dropped;
    rot += e.rot_dist;
    fault += e.fault;
  }
  if (w.empty()) return {};
  const double n = static_cast<double>(w.size());
  return {{"consecutive_successes", cs / n}, {"dropped", dropped / n},
          {"episode_length", length / n},   {"episode_return", ret / n},
          {"fault", fault / n},             {"rot_dist", rot / n},
          {"success_rate", success / n},    {"successes", successes / n}};
}


PpoRunner::PpoRunner(VecEnv& env, ActorInput& input, const PpoConfig& cfg,
                     const std::string& config_path)
    : env_(env), input_(input), cfg_(cfg), spec_(env.spec()) {
  const long batch = static_cast<long>(spec_.num_envs) * cfg.runner.num_steps_per_env;
  if (batch < cfg.algorithm.num_mini_batches)
    throw ConfigError(config_path + ".algorithm.num_mini_batches",
                      "more mini-batches than samples per rollout (" + std::to_string(batch) +
                          " = num_envs x num_steps_per_env)");
  if (spec_.num_actions <= 0 || spec_.critic_dim <= 0)
    throw RunError("environment spec has no actions or no critic observation");
  torch::manual_seed(cfg.runner.seed);  // default init of the linear layers
  model_ = ActorCritic(input.dim(), spec_.critic_dim, spec_.num_actions, cfg.policy);
  ppo_ = std::make_unique<Ppo>(model_, cfg.algorithm);
  storage_ = std::make_unique<RolloutStorage>(cfg.runner.num_steps_per_env, spec_.num_envs,
                                              input.dim(), spec_.critic_dim, spec_.num_actions);
  gen_ = at::make_generator<at::CPUGeneratorImpl>(cfg.runner.seed ^ 0x9e3779b97f4a7c15ULL);
  observe(env_.reset());
}

void PpoRunner::observe(const VecStep& step) {
  actor_obs_ = input_.features(step);
  critic_obs_ = step.critic_obs.detach().to(torch::kFloat32);
  // Statistics over every observation received, the whole env batch at once (RSL-RL).
  model_->update_normalizers(actor_obs_, critic_obs_, collective_.get());
}

namespace {
/// Rank r > 0's action-noise generator: apart from rank 0's (which is the single-rank run's) and
/// from the other ranks', and moved on at every resume so a resumed rank does not repeat itself.
torch::Generator rank_generator(std::uint64_t seed, int rank, int iteration) {
  return at::make_generator<at::CPUGeneratorImpl>((seed ^ 0x9e3779b97f4a7c15ULL) +
                                                  0x632be59bd9b4e019ULL * rank +
                                                  0x85ebca6bULL * iteration);
}
}  // namespace

void PpoRunner::distribute(std::shared_ptr<Collective> c) {
  collective_ = std::move(c);
  ppo_->set_collective(collective_);
  if (!collective_ || collective_->world() == 1) return;
  std::vector<torch::Tensor> f32, f64;
  for (const auto& p : model_->parameters()) f32.push_back(p);
  for (const auto& b : model_->buffers()) (b.scalar_type() == torch::kFloat64 ? f64 : f32).push_back(b);
  collective_->broadcast_from_root(f32);
  collective_->broadcast_from_root(f64);
  if (!collective_->is_root())
    gen_ = rank_generator(cfg_.runner.seed, collective_->rank(), iteration_);
}

IterationStats PpoRunner::iterate() {
  IterationStats st;
  Stopwatch collection;
  const double gamma = cfg_.algorithm.gamma;
  double reward_sum = 0;
  model_->limit_std(std_bound(cfg_.policy, iteration_));
  for (int t = 0; t < cfg_.runner.num_steps_per_env; ++t) {
    Transition tr;
    {
      torch::NoGradGuard no_grad;
      auto [mean, std] = model_->distribution(actor_obs_);
      tr.actions = mean + std * torch::randn(mean.sizes(), gen_);
      tr.log_probs = ActorCriticImpl::log_prob(mean, std, tr.actions);
      tr.values = model_->value(critic_obs_);
      tr.mean = mean;
      tr.std = std;
    }
    tr.actor_obs = actor_obs_;
    tr.critic_obs = critic_obs_;
    const VecStep next = env_.step(tr.actions);
    const auto reward = next.reward.to(torch::kFloat32);
    reward_sum += reward.mean().item<double>();
    tr.rewards = bootstrap_time_outs(reward, tr.values, next.truncated, gamma);
    tr.dones = torch::logical_or(next.terminated, next.truncated).to(torch::kFloat32);
    storage_->add(tr);
    for (const auto& e : next.finished) {
      window_.push_back(e);
      if (window_.size() > 100) window_.pop_front();
    }
    st.episodes_finished += static_cast<int>(next.finished.size());
    observe(next);
  }
  torch::Tensor last_values;
  {
    torch::NoGradGuard no_grad;
    last_values = model_->value(critic_obs_);
  }
  storage_->compute_returns(last_values, gamma, cfg_.algorithm.lam,
                            !cfg_.algorithm.normalize_advantage_per_mini_batch, collective_.get());
  st.collection_s = collection.seconds();

  Stopwatch learning;
  st.update = ppo_->update(*storage_, gen_);
  storage_->clear();
  st.learn_s = learning.seconds();
  if (!st.update.finite)
    throw RunError("non-finite PPO loss in the update of iteration " +
                   std::to_string(iteration_ + 1) + " (diverged: NaN/inf in loss or KL)");
  ++iteration_;
  st.iteration = iteration_;
  if (cfg_.policy.std_decay.final_std > 0) {
    model_->limit_std(std_bound(cfg_.policy, iteration_));
    st.update.action_std = model_->action_std().mean().item<double>();
  }
  st.mean_reward = reward_sum / cfg_.runner.num_steps_per_env;
  st.episode = episode_window_means(window_);
  const double steps = static_cast<double>(spec_.num_envs) * cfg_.runner.num_steps_per_env *
                       (collective_ ? collective_->world() : 1);
  st.env_steps_per_s = steps / std::max(1e-9, st.collection_s + st.learn_s);
  return st;
}

bool PpoRunner::train(RunContext& ctx, const std::string& checkpoint_name,
                      const std::function<void(const IterationStats&)>& on_iteration) {
  const auto ckpt = ctx.artifacts_dir() / checkpoint_name;
  if (const auto from = ctx.resume_from()) {
    const bool exact = load(*from);
    ctx.log("resumed from " + from->string() + " at iteration " + std::to_string(iteration_) +
            (exact ? " (env state restored)" : " (env reset: this env cannot save its state)") +
            (optimizer_restored_ ? "" : "; the checkpoint holds no Adam state (a best checkpoint): "
                                        "fresh moments"));
  }
  const int total = cfg_.runner.iterations;
  const bool root = !collective_ || collective_->is_root();
  int last_saved = -1;
  while (iteration_ < total) {
    if (collective_ ? collective_->any(ctx.should_stop()) : ctx.should_stop()) {
      if (root) save(ckpt), ctx.artifact(checkpoint_name);
      ctx.log("stopped at iteration " + std::to_string(iteration_) + "; checkpoint written");
      return false;
    }
    IterationStats st;
    try {
      st = iterate();
    } catch (const RunError& e) {
      throw RunError(std::string(e.what()) + "; " +
                     (last_saved >= 0 ? "the last checkpoint " + ckpt.string() +
                                            " (iteration " + std::to_string(last_saved) +
                                            ") is kept"
                                      : std::string("no checkpoint was written yet")));
    }
    const std::int64_t it = st.iteration;
    if (root && (it % cfg_.runner.log_interval == 0 || it == total)) {
      const auto& u = st.update;
      ctx.metric(it, "mean_reward", st.mean_reward);
      ctx.metric(it, "kl", u.kl);
      ctx.metric(it, "kl_start", u.kl_start);
      ctx.metric(it, "learning_rate", u.learning_rate);
      ctx.metric(it, "entropy", u.entropy);
      ctx.metric(it, "value_loss", u.value_loss);
      ctx.metric(it, "surrogate_loss", u.surrogate_loss);
      ctx.metric(it, "action_std", u.action_std);
      ctx.metric(it, "env_steps_per_s", st.env_steps_per_s);
      ctx.metric(it, "collection_s", st.collection_s);
      ctx.metric(it, "learn_s", st.learn_s);
      if (collective_ && collective_->world() > 1) ctx.metric(it, "allreduce_s", u.allreduce_s);
      for (const auto& [name, value] : st.episode) ctx.metric(it, name, value);
    }
    char msg[160];
    std::snprintf(msg, sizeof msg, "iteration %d/%d reward %.3f kl %.4f lr %.2e", st.iteration,
                  total, st.mean_reward, st.update.kl, st.update.learning_rate);
    ctx.progress(static_cast<double>(iteration_) / total, msg);
    if (on_iteration) on_iteration(st);
    if (root && (iteration_ % cfg_.runner.save_interval == 0 || iteration_ == total)) {
      save(ckpt);
      ctx.artifact(checkpoint_name);
      last_saved = iteration_;
    }
  }
  return true;
}

void PpoRunner::keep_state(std::function<json()> save, std::function<void(const json&)> load) {
  save_job_state_ = std::move(save);
  load_job_state_ = std::move(load);
}

void PpoRunner::save(const std::filesystem::path& path, bool with_optimizer) const {
  RunnerState state(model_, gen_.get_state(), actor_obs_, critic_obs_);
  json meta = {{"format", kPolicyCheckpointFormat},
               {"iteration", iteration_},
               {"learning_rate", ppo_->learning_rate()},
               {"actor_input", input_.name()},
               {"actor_input_config", input_.describe()},
               {"actor_dim", input_.dim()},
               {"critic_dim", spec_.critic_dim},
               {"num_actions", spec_.num_actions},
               {"num_envs", spec_.num_envs},
               {"actor_layout", spec_.actor_layout},
               {"critic_layout", spec_.critic_layout},
               {"ppo", config::to_json(cfg_)}};
  meta["episode_window"] = json::array();
  for (const auto& e : window_) meta["episode_window"].push_back(to_json(e));
  if (const auto* r = dynamic_cast<const ResumableEnv*>(&env_)) meta["env_state"] = r->save_state();
  if (save_job_state_) meta["job_state"] = save_job_state_();
  save_checkpoint(path, *state, with_optimizer ? &ppo_->optimizer() : nullptr, meta);
}

bool PpoRunner::load(const std::filesystem::path& path) {
  const json head = read_policy_header(path);
  for (const char* k : {"actor_dim", "critic_dim", "num_actions"}) {
    const int want = std::string(k) == "actor_dim" ? input_.dim()
                     : std::string(k) == "critic_dim" ? spec_.critic_dim
                                                      : spec_.num_actions;
    if (head.value(k, -1) != want)
      throw RunError("checkpoint " + path.string() + " has " + k + " " +
                     std::to_string(head.value(k, -1)) + ", this run needs " +
                     std::to_string(want));
  }
  auto rng = gen_.get_state();
  RunnerState state(model_, rng, actor_obs_.clone(), critic_obs_.clone());
  const json meta = load_checkpoint(path, *state, &ppo_->optimizer(), &optimizer_restored_);
  const auto buffers = state->named_buffers(/*recurse=*/false);
  gen_.set_state(buffers["rng_state"]);
  iteration_ = meta.at("iteration").get<int>();
  ppo_->set_learning_rate(meta.at("learning_rate").get<double>());
  window_.clear();
  for (const auto& e : meta.value("episode_window", json::array()))
    window_.push_back(episode_from_json(e, path.string() + ": episode_window"));
  if (load_job_state_) load_job_state_(meta.value("job_state", json()));
  const bool other_rank = collective_ && !collective_->is_root();
  if (other_rank) gen_ = rank_generator(cfg_.runner.seed, collective_->rank(), iteration_);
  auto* resumable = dynamic_cast<ResumableEnv*>(&env_);
  if (!other_rank && resumable && meta.contains("env_state") &&
      meta.value("num_envs", -1) == spec_.num_envs) {
    resumable->load_state(meta["env_state"]);
    actor_obs_ = buffers["actor_obs"].clone();
    critic_obs_ = buffers["critic_obs"].clone();
    return true;
  }
  // The env cannot continue its episodes: start new ones (normalisers already hold the old data).
  const VecStep first = env_.reset();
  actor_obs_ = input_.features(first);
  critic_obs_ = first.critic_obs.detach().to(torch::kFloat32);
  return false;
}

}  // namespace reorient::learn
