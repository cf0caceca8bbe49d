#include "engine/jobs/student_jobs.h"

#include <ATen/CPUGeneratorImpl.h>

#include <filesystem>
#include <optional>

#include "engine/core/error.h"
#include "engine/core/timer.h"
#include "engine/eval/policy_eval.h"
#include "engine/jobs/policy_env.h"
#include "engine/learn/collective.h"
#include "engine/learn/distillation.h"
#include "engine/learn/frozen_encoder_input.h"
#include "engine/learn/policy_checkpoint.h"
#include "engine/nn/threads.h"
#include "engine/sim/observations.h"

namespace reorient {

torch::Tensor teacher_columns() {
  const ObsLayout& from = critic_layout();
  std::vector<std::int64_t> cols;
  for (ObsPart part : teacher_layout().parts) {
    const int o = from.offset(part);
    for (int k = 0; k < obs_part_size(part); ++k) cols.push_back(o + k);
  }
  return torch::tensor(cols, torch::kInt64);
}

learn::ActorCritic load_teacher_for(const std::string& path, const learn::VecEnvSpec& spec,
                                    const std::string& field) {
  if (path.empty()) throw ConfigError(field, "method 'student' needs the teacher policy it imitates");
  if (!std::filesystem::is_regular_file(path))
    throw RunError(field + ": the teacher checkpoint '" + path + "' does not exist");
  json head;
  try {
    head = learn::read_policy_header(path);
  } catch (const RunError& e) {
    throw RunError(field + ": " + e.what() +
                   "; a student imitates a policy of method 'teacher' (policy.train's policy.pt "
                   "or policy_best.pt)");
  }
  const std::string input = head.value("actor_input", std::string("?"));
  const std::string layout = head.value("actor_layout", std::string("?"));
  const int dim = head.value("actor_dim", -1), actions = head.value("num_actions", -1);
  const std::string theirs = "'" + layout + "' (" + std::to_string(dim) + ") with " +
                             std::to_string(actions) + " actions";
  const std::string ours = "the task gives the privileged '" + spec.critic_layout + "' (" +
                           std::to_string(spec.critic_dim) + "), from which a teacher reads '" +
                           teacher_layout().name + "' (" + std::to_string(teacher_layout().size()) +
                           "), and " + std::to_string(spec.num_actions) + " actions";
  if (input != "identity" || layout != teacher_layout().name || dim != teacher_layout().size() ||
      actions != spec.num_actions || spec.critic_layout != critic_layout().name ||
      spec.critic_dim != critic_layout().size())
    throw RunError(field + ": teacher checkpoint '" + path + "' reads " +
                   (input != "identity" ? "the '" + input + "' input, " : std::string()) +
                   theirs + "; " + ours);
  learn::ActorCritic teacher = learn::load_policy(path);
  teacher->eval();
  for (auto& p : teacher->parameters()) p.set_requires_grad(false);
  return teacher;
}

void run_student_train(const PolicyTrainJobConfig& cfg, RunContext& ctx) {
  nn::set_torch_threads(cfg.torch_threads);
  if (learn::process_collective())
    throw RunError("method 'student' runs as one process; data-parallel ranks are for the PPO "
                   "methods");
  // The env is built (not stepped) first: the teacher is checked against its layouts.
  PolicyEnv train_env =
      make_policy_env(PolicyMethod::kStudent, cfg.env, cfg.vision, nn::PointNet2Encoder{nullptr},
                      "", "config.env");
  learn::VecEnv& env = train_env.env();
  const learn::VecEnvSpec spec = env.spec();
  learn::ActorCritic teacher =
      load_teacher_for(cfg.teacher.checkpoint, spec, "config.teacher.checkpoint");
  const torch::Tensor cols = teacher_columns();
  learn::TeacherFn label = [teacher, cols](const torch::Tensor& critic_obs) mutable {
    return teacher->act_inference(critic_obs.index_select(1, cols));
  };
  torch::manual_seed(cfg.distill.seed);  // the student's init
  learn::StudentPolicy student(spec.actor_dim, spec.num_actions, cfg.student, "config.student");
  const std::array<double, 3> origin = cfg.vision.rig.target;
  const json header = {{"actor_input", "student"},
                       {"vision", config::to_json(cfg.vision)},
                       {"teacher_checkpoint", cfg.teacher.checkpoint},
                       {"teacher_fingerprint", learn::parameter_fingerprint(*teacher)},
                       {"task", config::to_json(cfg.env.task)}};
  learn::DistillationRunner runner(env, label, student, cfg.distill, origin, header);
  ctx.log("vision: " + train_env.vision->observer().description());
  ctx.log("policy.train: method student, teacher " + cfg.teacher.checkpoint + ", proprio " +
          std::to_string(spec.actor_dim) + " + fused cloud " +
          std::to_string(2 * cfg.vision.num_points) + " x 6 (descriptor " +
          std::to_string(cfg.student.descriptor_dim()) + "), " + std::to_string(spec.num_envs) +
          " envs x " + std::to_string(cfg.distill.num_steps_per_env) + " steps, " +
          std::to_string(cfg.distill.num_learning_epochs) + " epochs, loss " +
          enum_name(cfg.distill.loss));

  eval::BestCheckpoint best(ctx);
  double eval_s = 0;
  auto protocol = [&](EvalActions actions) {
    EnvPoolConfig env_cfg = eval::protocol_env(cfg.env, cfg.env.task.object, cfg.eval.trials);
    env_cfg.seed = cfg.eval.seed;
    PolicyEnv eval_env = make_policy_env(PolicyMethod::kStudent, env_cfg, cfg.vision,
                                         nn::PointNet2Encoder{nullptr}, "", "config.eval");
    std::optional<torch::Generator> sample;
    if (actions == EvalActions::kStochastic)
      sample = at::make_generator<at::CPUGeneratorImpl>(cfg.eval.seed * 7919ULL + 1);
    eval::EpisodeTally t;
    t.add(eval::run_episodes(eval::student_actions(student, origin), eval_env.env(),
                             env_cfg.task.episode_length + 1, {}, sample));
    return t;
  };
  auto evaluate = [&](int iteration) {
    const Stopwatch sw;
    const eval::EpisodeTally t = protocol(cfg.eval.actions);
    eval::report_validation(ctx, iteration, t);
    const bool better = best.improves(t);
    if (better) {
      runner.save(best.checkpoint_path());
      best.record(iteration, t, cfg.eval.seed);
    }
    eval_s += sw.seconds();
    ctx.log(std::string(cfg.eval.actions == EvalActions::kStochastic ? "stochastic " : "") +
            "evaluation at iteration " + std::to_string(iteration) + ": " +
            std::to_string(t.reoriented) + "/" + std::to_string(t.episodes) + " reoriented, " +
            std::to_string(t.drops) + " drops, " + std::to_string(t.timeouts) + " time-outs" +
            (better ? " (best so far: policy_best.pt)" : ""));
  };
  double steps_per_s = 0;
  int n = 0;
  const Stopwatch train_sw;
  const bool done = runner.train(ctx, "policy.pt", [&](const learn::DistillStats& s) {
    steps_per_s += s.env_steps_per_s;
    ++n;
    const VisionEnvTimers vt = train_env.vision->timers();
    ctx.metric(s.iteration, "vision_s", vt.vision);
    ctx.metric(s.iteration, "physics_s", vt.physics);
    ctx.metric(s.iteration, "faults", static_cast<double>(train_env.pool().faults()));
    train_env.vision->reset_timers();
    if (cfg.eval.every > 0 &&
        (s.iteration % cfg.eval.every == 0 || s.iteration == cfg.distill.iterations))
      evaluate(s.iteration);
  });
  json summary = {{"iterations", runner.iteration()},
                  {"completed", done},
                  {"train_seconds", train_sw.seconds()},
                  {"eval_seconds", eval_s},
                  {"mean_env_steps_per_s", n > 0 ? steps_per_s / n : 0.0},
                  {"faults", train_env.pool().faults()},
                  {"checkpoint", "policy.pt"},
                  {"method", "student"},
                  {"teacher_checkpoint", cfg.teacher.checkpoint}};
  if (!best.best().is_null()) summary["best"] = best.best();
  ctx.summary(summary);
}

}  // namespace reorient
