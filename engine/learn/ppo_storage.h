// PPO's rollout buffer (RSL-RL storage/): T = steps per env, E = envs, A = actions,
// Da / Dc = actor / critic observation widths. Everything float32 on the CPU.
//
// Example:
//   learn::RolloutStorage st(T, E, Da, Dc, A);
//   for (int t = 0; t < T; ++t) st.add(transition);          // filled by the runner
//   st.compute_returns(last_values, 0.99, 0.95, /*normalize=*/true);
//   const auto idx = st.mini_batch_indices(4, gen);
//   for (int epoch = 0; epoch < 5; ++epoch) for (const auto& i : idx) use(st.gather(i));
//   st.clear();
#pragma once

#include <torch/torch.h>

#include <vector>

namespace reorient::learn {

class Collective;  // engine/learn/collective.h

/// One collected step of every env.
struct Transition {
  torch::Tensor actor_obs;   ///< (E, Da) the observation the action was taken from
  torch::Tensor critic_obs;  ///< (E, Dc)
  torch::Tensor actions;     ///< (E, A) sampled actions (before the env clips them)
  torch::Tensor rewards;     ///< (E) reward, time-out bootstrap already added
  torch::Tensor dones;       ///< (E) float 1 where the episode ended (terminated or truncated)
  torch::Tensor values;      ///< (E) V(critic_obs)
  torch::Tensor log_probs;   ///< (E) log pi(actions | actor_obs)
  torch::Tensor mean;        ///< (E, A) policy mean
  torch::Tensor std;         ///< (E, A) policy std
};

/// One mini-batch of M rows, flattened over (T, E).
struct MiniBatch {
  torch::Tensor actor_obs, critic_obs, actions;             ///< (M, Da), (M, Dc), (M, A)
  torch::Tensor old_values, returns, advantages;            ///< (M)
  torch::Tensor old_log_probs;                              ///< (M)
  torch::Tensor old_mean, old_std;                          ///< (M, A)
};

/// RSL-RL's time-out bootstrapping: rewards + gamma * values * truncated, all (E). A truncated
/// episode would have gone on, so its last reward carries the discounted value of the state the
/// action was taken from; GAE then treats the step as terminal.
torch::Tensor bootstrap_time_outs(const torch::Tensor& rewards, const torch::Tensor& values,
                                  const torch::Tensor& truncated, double gamma);

class RolloutStorage {
 public:
  RolloutStorage(int num_steps, int num_envs, int actor_dim, int critic_dim, int num_actions);

  /// Appends step `step()` of the rollout. Aborts when full.
  void add(const Transition& t);
  /// Generalised advantage estimation, backwards over T:
  ///   nonterminal = 1 - dones[t];  next = (t == T-1 ? last_values : values[t+1])
  ///   delta = r[t] + gamma * nonterminal * next - values[t]
  ///   A[t]  = delta + gamma * lam * nonterminal * A[t+1];   R[t] = A[t] + values[t]
  /// Time-outs enter through the rewards (r += gamma * V(s) on truncation, done by the caller)
  /// and stop the recursion like terminations. With `normalize_advantages`, A is normalised
  /// over the whole rollout: (A - mean) / (std + 1e-8); with a collective of several ranks,
  /// over the union of the ranks' rollouts.
  void compute_returns(const torch::Tensor& last_values, double gamma, double lam,
                       bool normalize_advantages, Collective* collective = nullptr);
  /// Row indices of num_mini_batches mini-batches of (T*E) / num_mini_batches rows each, from
  /// one random permutation drawn from `gen`. PPO draws it once per update and reuses it for every
  /// epoch, as RSL-RL does. Rows left over by the integer division are dropped.
  std::vector<torch::Tensor> mini_batch_indices(int num_mini_batches, torch::Generator gen) const;
  /// The rows `idx` (into the flattened (T*E) rollout) as a mini-batch.
  MiniBatch gather(const torch::Tensor& idx) const;
  void clear() { step_ = 0; }

  int step() const { return step_; }
  int num_steps() const { return num_steps_; }
  int num_envs() const { return num_envs_; }
  const torch::Tensor& rewards() const { return rewards_; }         ///< (T, E)
  const torch::Tensor& values() const { return values_; }           ///< (T, E)
  const torch::Tensor& returns() const { return returns_; }         ///< (T, E)
  const torch::Tensor& advantages() const { return advantages_; }   ///< (T, E)

 private:
  int num_steps_, num_envs_, step_ = 0;
  torch::Tensor actor_obs_, critic_obs_, actions_, rewards_, dones_, values_, log_probs_, mean_,
      std_, returns_, advantages_;
};

}  // namespace reorient::learn
