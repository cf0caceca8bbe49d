#include "engine/learn/distillation.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <cmath>

#include "engine/core/error.h"
#include "engine/core/timer.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/ppo_runner.h"

namespace reorient::learn {
namespace {

/// What a checkpoint holds besides the optimiser: the student and the runner's tensors.
class StudentStateImpl : public torch::nn::Module {
 public:
  StudentStateImpl(StudentPolicy student, torch::Tensor rng, torch::Tensor proprio,
                   torch::Tensor critic_obs, torch::Tensor points, torch::Tensor mask) {
    register_module("student", student);
    register_buffer("rng_state", rng);
    register_buffer("proprio", proprio);
    register_buffer("critic_obs", critic_obs);
    register_buffer("points", points);
    register_buffer("mask", mask);
  }
};
TORCH_MODULE(StudentState);

/// The configured loss of the student's Gaussian (mean, std) against the teacher's labels.
torch::Tensor behaviour_loss(DistillLoss kind, const torch::Tensor& mean, const torch::Tensor& std,
                             const torch::Tensor& labels) {
  if (kind == DistillLoss::kMse) return (mean - labels).pow(2).mean();
  return -ActorCriticImpl::log_prob(mean, std, labels).mean();
}

}  // namespace

double TeacherMixConfig::at(int iteration) const {
  if (iterations <= 0) return end;
  const double f = std::min(1.0, static_cast<double>(iteration) / iterations);
  return start + (end - start) * f;
}

DistillationRunner::DistillationRunner(VecEnv& env, TeacherFn teacher, StudentPolicy student,
                                       const DistillationConfig& cfg,
                                       std::array<double, 3> origin, json header)
    : env_(env),
      teacher_(std::move(teacher)),
      student_(std::move(student)),
      cfg_(cfg),
      origin_(origin),
      header_(std::move(header)),
      spec_(env.spec()),
      optimizer_(student_->parameters(), torch::optim::AdamOptions(cfg.learning_rate)) {
  if (spec_.num_actions != student_->num_actions())
    throw RunError("the student has " + std::to_string(student_->num_actions()) +
                   " actions, the environment " + std::to_string(spec_.num_actions));
  if (spec_.actor_dim != student_->proprio_dim())
    throw RunError("the student reads " + std::to_string(student_->proprio_dim()) +
                   " proprioception values, the environment's actor layout '" +
                   spec_.actor_layout + "' gives " + std::to_string(spec_.actor_dim));
  const long rows = static_cast<long>(spec_.num_envs) * cfg_.num_steps_per_env;
  if (rows < cfg_.num_mini_batches)
    throw ConfigError("config.distill.num_mini_batches",
                      "more mini-batches than rows per rollout (" + std::to_string(rows) +
                          " = num_envs x num_steps_per_env)");
  gen_ = at::make_generator<at::CPUGeneratorImpl>(static_cast<std::uint64_t>(cfg_.seed) ^
                                                  0x5851f42d4c957f2dULL);
  student_->train();
  observe(env_.reset());
}

void DistillationRunner::observe(const VecStep& step) {
  proprio_ = step.actor_obs.detach().to(torch::kFloat32);
  critic_obs_ = step.critic_obs.detach().to(torch::kFloat32);
  cloud_ = student_cloud(step.clouds, origin_, student_->config().goal_offset);
  student_->update_normalizer(proprio_);
}

torch::Tensor DistillationRunner::loss(const torch::Tensor& proprio, const StudentCloud& cloud,
                                       const torch::Tensor& labels) {
  auto [mean, std] = student_->distribution(proprio, cloud);
  return behaviour_loss(cfg_.loss, mean, std, labels);
}

DistillStats DistillationRunner::iterate() {
  DistillStats st;
  const Stopwatch collection;
  const int T = cfg_.num_steps_per_env;
  const double beta = cfg_.teacher_mix.at(iteration_);
  st.teacher_mix = beta;
  std::vector<torch::Tensor> proprio, points, mask, labels, sent;
  for (int t = 0; t < T; ++t) {
    torch::Tensor action, label;
    {
      torch::NoGradGuard no_grad;
      // The action the teacher takes: the env clips every action to [-1, 1], so a mean of
      // 2.5 acts as 1 and the student is not asked for more.
      label = teacher_(critic_obs_).to(torch::kFloat32).clamp(-1.0, 1.0);
      auto [mean, std] = student_->distribution(proprio_, cloud_);
      action = mean + std * torch::randn(mean.sizes(), gen_);
      if (beta > 0) {
        const torch::Tensor take =
            torch::rand({spec_.num_envs, 1}, gen_).lt(beta).expand_as(action);
        action = torch::where(take, label, action);
      }
    }
    proprio.push_back(proprio_);
    points.push_back(cloud_.points);
    mask.push_back(cloud_.mask);
    labels.push_back(label);
    sent.push_back(action);
    const VecStep next = env_.step(action);
    for (const auto& e : next.finished) {
      window_.push_back(e);
      if (window_.size() > 100) window_.pop_front();
    }
    st.episodes_finished += static_cast<int>(next.finished.size());
    observe(next);
  }
  last_sent_ = torch::stack(sent);
  last_labels_ = torch::stack(labels);
  st.label_mse = (last_sent_ - last_labels_).pow(2).mean().item<double>();
  st.collection_s = collection.seconds();

  const Stopwatch learning;
  const torch::Tensor P = torch::cat(proprio), X = torch::cat(points), M = torch::cat(mask),
                      A = torch::cat(labels);
  const std::int64_t rows = P.size(0);
  const int nb = cfg_.num_mini_batches;
  double loss_sum = 0, mse_sum = 0;
  int steps = 0;
  for (int epoch = 0; epoch < cfg_.num_learning_epochs; ++epoch) {
    const torch::Tensor order = nb > 1 ? torch::randperm(rows, gen_) : torch::arange(rows);
    for (int b = 0; b < nb; ++b) {
      const std::int64_t lo = rows * b / nb, hi = rows * (b + 1) / nb;
      const torch::Tensor idx = order.slice(0, lo, hi);
      const StudentCloud c{X.index_select(0, idx), M.index_select(0, idx)};
      const torch::Tensor a = A.index_select(0, idx);
      auto [mean, std] = student_->distribution(P.index_select(0, idx), c);
      const torch::Tensor l = behaviour_loss(cfg_.loss, mean, std, a);
      const double lv = l.item<double>();
      if (!std::isfinite(lv))
        throw RunError("non-finite distillation loss in the update of iteration " +
                       std::to_string(iteration_ + 1));
      optimizer_.zero_grad();
      l.backward();
      if (cfg_.max_grad_norm > 0)
        torch::nn::utils::clip_grad_norm_(student_->parameters(), cfg_.max_grad_norm);
      optimizer_.step();
      loss_sum += lv;
      mse_sum += (mean.detach() - a).pow(2).mean().item<double>();
      ++steps;
    }
  }
  st.learn_s = learning.seconds();
  ++iteration_;
  st.iteration = iteration_;
  st.loss = loss_sum / steps;
  st.action_mse = mse_sum / steps;
  st.action_std = student_->action_std().mean().item<double>();
  st.episode = episode_window_means(window_);
  st.env_steps_per_s =
      static_cast<double>(spec_.num_envs) * T / std::max(1e-9, st.collection_s + st.learn_s);
  return st;
}

bool DistillationRunner::train(RunContext& ctx, const std::string& checkpoint_name,
                               const std::function<void(const DistillStats&)>& on_iteration) {
  const auto ckpt = ctx.artifacts_dir() / checkpoint_name;
  if (const auto from = ctx.resume_from()) {
    const bool exact = load(*from);
    ctx.log("resumed from " + from->string() + " at iteration " + std::to_string(iteration_) +
            (exact ? " (env state restored)" : " (env reset: this env cannot save its state)"));
  }
  const int total = cfg_.iterations;
  int last_saved = -1;
  while (iteration_ < total) {
    if (ctx.should_stop()) {
      save(ckpt);
      ctx.artifact(checkpoint_name);
      ctx.log("stopped at iteration " + std::to_string(iteration_) + "; checkpoint written");
      return false;
    }
    DistillStats st;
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
    if (it % cfg_.log_interval == 0 || it == total) {
      ctx.metric(it, "distill_loss", st.loss);
      ctx.metric(it, "action_mse", st.action_mse);
      ctx.metric(it, "action_std", st.action_std);
      ctx.metric(it, "teacher_mix", st.teacher_mix);
      ctx.metric(it, "sent_action_mse", st.label_mse);
      ctx.metric(it, "env_steps_per_s", st.env_steps_per_s);
      ctx.metric(it, "collection_s", st.collection_s);
      ctx.metric(it, "learn_s", st.learn_s);
      for (const auto& [name, value] : st.episode) ctx.metric(it, name, value);
    }
    char msg[160];
    std::snprintf(msg, sizeof msg, "iteration %d/%d loss %.4f action mse %.5f", st.iteration,
                  total, st.loss, st.action_mse);
    ctx.progress(static_cast<double>(iteration_) / total, msg);
    if (on_iteration) on_iteration(st);
    if (iteration_ % cfg_.save_interval == 0 || iteration_ == total) {
      save(ckpt);
      ctx.artifact(checkpoint_name);
      last_saved = iteration_;
    }
  }
  return true;
}

void DistillationRunner::save(const std::filesystem::path& path) const {
  StudentState state(student_, gen_.get_state(), proprio_, critic_obs_, cloud_.points,
                     cloud_.mask);
  json meta = header_;
  meta["format"] = kStudentCheckpointFormat;
  meta["iteration"] = iteration_;
  meta["student"] = config::to_json(student_->config());
  meta["proprio_dim"] = student_->proprio_dim();
  meta["num_actions"] = student_->num_actions();
  meta["critic_dim"] = spec_.critic_dim;
  meta["num_envs"] = spec_.num_envs;
  meta["actor_layout"] = spec_.actor_layout;
  meta["critic_layout"] = spec_.critic_layout;
  meta["origin"] = origin_;
  meta["distill"] = config::to_json(cfg_);
  meta["episode_window"] = json::array();
  for (const auto& e : window_) meta["episode_window"].push_back(to_json(e));
  if (const auto* r = dynamic_cast<const ResumableEnv*>(&env_)) meta["env_state"] = r->save_state();
  save_checkpoint(path, *state, &optimizer_, meta);
}

bool DistillationRunner::load(const std::filesystem::path& path) {
  const json head = read_checkpoint_meta(path);
  if (head.value("format", std::string()) != kStudentCheckpointFormat)
    throw RunError("'" + path.string() + "' is not a student checkpoint (format '" +
                   head.value("format", std::string("none")) + "'): a student resumes from " +
                   "a checkpoint of its own run");
  if (head.value("student", json()) != config::to_json(student_->config()))
    throw RunError("checkpoint " + path.string() + " holds a student of another architecture (" +
                   head.value("student", json()).dump() + ")");
  StudentState state(student_, gen_.get_state(), torch::zeros({0}), torch::zeros({0}),
                     torch::zeros({0}), torch::zeros({0}, torch::kUInt8));
  const json meta = load_checkpoint(path, *state, const_cast<torch::optim::Adam*>(&optimizer_));
  auto buffers = state->named_buffers(/*recurse=*/false);
  gen_.set_state(buffers["rng_state"]);
  iteration_ = meta.at("iteration").get<int>();
  window_.clear();
  for (const auto& e : meta.value("episode_window", json::array()))
    window_.push_back(episode_from_json(e, path.string() + ": episode_window"));
  auto* resumable = dynamic_cast<ResumableEnv*>(&env_);
  if (resumable && meta.contains("env_state") && meta.value("num_envs", -1) == spec_.num_envs) {
    resumable->load_state(meta["env_state"]);
    proprio_ = buffers["proprio"].clone();
    critic_obs_ = buffers["critic_obs"].clone();
    cloud_ = {buffers["points"].clone(), buffers["mask"].clone()};
    return true;
  }
  const VecStep first = env_.reset();
  proprio_ = first.actor_obs.detach().to(torch::kFloat32);
  critic_obs_ = first.critic_obs.detach().to(torch::kFloat32);
  cloud_ = student_cloud(first.clouds, origin_, student_->config().goal_offset);
  return false;
}

}  // namespace reorient::learn
