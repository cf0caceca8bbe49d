#include "engine/eval/policy_eval.h"

#include "engine/core/error.h"
#include "engine/core/fs.h"

namespace reorient::eval {

std::string metric::successes_of(const std::string& object) { return "successes_" + object; }

void EpisodeTally::add(const FinishedEpisode& e) {
  ++episodes;
  goals += e.successes;
  dropped += e.dropped;
  length += e.length;
  ret += e.ret;
  if (e.fault) {
    ++faults;
  } else if (e.success()) {
    ++reoriented;
    reorient_steps += e.length;
  } else if (e.dropped) {
    ++drops;
  } else {
    ++timeouts;
    timeout_rot += e.rot_dist;
  }
}

void EpisodeTally::add(const std::vector<FinishedEpisode>& es) {
  for (const auto& e : es) add(e);
}

json EpisodeTally::avg_steps() const {
  return reoriented > 0 ? json(reorient_steps / reoriented) : json();
}

json EpisodeTally::timeout_mean_rot_dist() const {
  return timeouts > 0 ? json(timeout_rot / timeouts) : json();
}

json EpisodeTally::protocol_json() const {
  return json{{"trials", episodes},
              {"successes", reoriented},
              {"avg_steps_to_reorient", avg_steps()},
              {"drops", drops},
              {"timeouts", timeouts},
              {"faults", faults},
              {"success_rate", success_rate()},
              {"timeout_mean_rot_dist", timeout_mean_rot_dist()}};
}

EnvPoolConfig protocol_env(EnvPoolConfig env, const std::string& object, int trials) {
  env.task.object = object;
  env.task.max_consecutive_success = 1;
  env.num_envs = trials;
  return env;
}

ActFn actor_critic_actions(learn::ActorCritic model, learn::ActorInput& input) {
  return [model, &input](const learn::VecStep& step,
                         std::optional<torch::Generator>& sample) mutable {
    if (!sample) return model->act_inference(input.features(step));
    torch::NoGradGuard no_grad;
    auto [mean, std] = model->distribution(input.features(step));
    return mean + std * torch::randn(mean.sizes(), *sample);
  };
}

ActFn student_actions(learn::StudentPolicy student, std::array<double, 3> origin) {
  return [student, origin](const learn::VecStep& step,
                           std::optional<torch::Generator>& sample) mutable {
    torch::NoGradGuard no_grad;
    const learn::StudentCloud cloud =
        learn::student_cloud(step.clouds, origin, student->config().goal_offset);
    auto [mean, std] = student->distribution(step.actor_obs, cloud);
    if (!sample) return mean;
    return mean + std * torch::randn(mean.sizes(), *sample);
  };
}

std::vector<FinishedEpisode> run_episodes(
    learn::ActorCritic model, learn::ActorInput& input, learn::VecEnv& env, int max_steps,
    const std::function<void(int t, const std::vector<bool>& done)>& on_step,
    std::optional<torch::Generator> sample) {
  return run_episodes(actor_critic_actions(model, input), env, max_steps, on_step, sample);
}

std::vector<FinishedEpisode> run_episodes(
    const ActFn& act, learn::VecEnv& env, int max_steps,
    const std::function<void(int t, const std::vector<bool>& done)>& on_step,
    std::optional<torch::Generator> sample) {
  const int n = env.spec().num_envs;
  std::vector<FinishedEpisode> first(n);
  std::vector<bool> done(n, false);
  int remaining = n;
  learn::VecStep step = env.reset();
  if (on_step) on_step(0, done);
  for (int t = 0; t < max_steps && remaining > 0; ++t) {
    step = env.step(act(step, sample));
    const auto ended = torch::logical_or(step.terminated, step.truncated).to(torch::kBool);
    const auto ended_acc = ended.accessor<bool, 1>();
    std::size_t k = 0;
    for (int e = 0; e < n; ++e) {
      if (!ended_acc[e]) continue;
      if (k >= step.finished.size())
        throw RunError("environment reported fewer finished episodes than done flags");
      if (!done[e]) {
        first[e] = step.finished[k];
        done[e] = true;
        --remaining;
      }
      ++k;
    }
    if (k != step.finished.size())
      throw RunError("environment reported more finished episodes than done flags");
    if (on_step) on_step(t + 1, done);
  }
  std::vector<FinishedEpisode> out;
  for (int e = 0; e < n; ++e)
    if (done[e]) out.push_back(first[e]);
  return out;
}

void report_validation(RunContext& ctx, std::int64_t step, const EpisodeTally& t) {
  ctx.metric(step, metric::kSuccessRate, t.success_rate());
  ctx.metric(step, metric::kDrops, static_cast<double>(t.drops));
  ctx.metric(step, metric::kTimeouts, static_cast<double>(t.timeouts));
  if (t.reoriented > 0) ctx.metric(step, metric::kAvgSteps, t.avg_steps().get<double>());
}

BestCheckpoint::BestCheckpoint(RunContext& ctx) : ctx_(ctx) {
  namespace fs = std::filesystem;
  const auto record = ctx.artifacts_dir() / kRecord;
  const auto checkpoint = checkpoint_path();
  const auto from = ctx.resume_from();
  if (!from) return;
  const auto prev = from->parent_path();
  if (!fs::exists(prev / kRecord) || !fs::exists(prev / kCheckpoint)) return;
  if (!fs::exists(record) || !fs::equivalent(prev / kRecord, record)) {
    fs::copy_file(prev / kCheckpoint, checkpoint, fs::copy_options::overwrite_existing);
    fs::copy_file(prev / kRecord, record, fs::copy_options::overwrite_existing);
  }
  best_ = json::parse(read_file(record));
}

bool BestCheckpoint::improves(const EpisodeTally& t, int stage) const {
  if (best_.is_null()) return true;
  const int best_stage = best_.value("curriculum_stage", 0);
  return stage > best_stage || (stage == best_stage && t.reoriented > best_.value("successes", -1));
}

std::filesystem::path BestCheckpoint::checkpoint_path() const {
  return ctx_.artifacts_dir() / kCheckpoint;
}

void BestCheckpoint::record(int iteration, const EpisodeTally& t, std::int64_t seed, int stage) {
  ctx_.artifact(kCheckpoint);
  best_ = {{"iteration", iteration},        {"trials", t.episodes},
           {"successes", t.reoriented},     {"success_rate", t.success_rate()},
           {"drops", t.drops},              {"timeouts", t.timeouts},
           {"faults", t.faults},            {"avg_steps_to_reorient", t.avg_steps()},
           {"seed", seed}};
  if (stage > 0) best_["curriculum_stage"] = stage;
  write_file_atomic(ctx_.artifacts_dir() / kRecord, best_.dump(2));
  ctx_.artifact(kRecord);
}

}  // namespace reorient::eval
