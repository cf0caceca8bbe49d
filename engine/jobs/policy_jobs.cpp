#include "engine/jobs/policy_jobs.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <type_traits>

#include "engine/core/error.h"
#include "engine/core/fs.h"
#include "engine/core/timer.h"
#include "engine/jobs/loaded_policy.h"
#include "engine/jobs/policy_env.h"
#include "engine/jobs/registry.h"
#include "engine/jobs/sim_vec_env.h"
#include "engine/jobs/student_jobs.h"
#include "engine/jobs/vision_vec_env.h"
#include "engine/geometry/cloud_codec.h"
#include "engine/geometry/so3.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/frozen_encoder_input.h"
#include "engine/eval/policy_eval.h"
#include "engine/learn/policy_checkpoint.h"
#include "engine/learn/ppo_runner.h"
#include "engine/nn/threads.h"

namespace reorient {
namespace {

/// The preset supplies `ppo`'s defaults; the user's keys are merged over them.
template <class C>
json resolve_with_preset(const json& user) {
  C base{};
  if (user.is_object() && user.contains("preset") && user["preset"].is_string()) {
    const Preset preset = parse_enum<Preset>(user["preset"].get<std::string>(), "config.preset");
    base.ppo = learn::ppo_preset(preset);
    base.preset = preset;
    if constexpr (std::is_same_v<C, PolicyTrainJobConfig>) base.student = learn::student_preset(preset);
  }
  json doc = config::to_json(base);
  if (user.is_object()) doc.merge_patch(user);
  return config::to_json(config::parse<C>(doc, "config"));
}

template <class C>
void add_preset_kind(JobRegistry* r, const std::string& name, const std::string& description,
                     void (*run)(const C&, RunContext&)) {
  JobKind k;
  k.name = name;
  k.description = description;
  k.schema = [] { return config::schema<C>(); };
  k.defaults = [] { return config::to_json(C{}); };
  k.resolve = [](const json& j) { return resolve_with_preset<C>(j); };
  k.run = [run](const json& j, RunContext& ctx) {
    run(config::parse<C>(resolve_with_preset<C>(j), "config"), ctx);
  };
  r->add_kind(std::move(k));
}

}  // namespace

void PolicyTrainJobConfig::validate(const std::string& path) const {
  if (method == PolicyMethod::kTeacher && env.actor_layout != ActorLayout::kTeacher)
    throw ConfigError(path + ".env.actor_layout",
                      "method 'teacher' reads the 'teacher' layout, got '" +
                          std::string(enum_name(env.actor_layout)) + "'");
  if (method == PolicyMethod::kOurs) {
    if (env.actor_layout != ActorLayout::kProprio)
      throw ConfigError(path + ".env.actor_layout",
                        "method 'ours' reads the 'proprio' layout, got '" +
                            std::string(enum_name(env.actor_layout)) + "'");
    if (encoder.checkpoint.empty())
      throw ConfigError(path + ".encoder.checkpoint", "method 'ours' needs an encoder checkpoint");
  }
  if (method == PolicyMethod::kStudent) {
    if (env.actor_layout != ActorLayout::kProprio)
      throw ConfigError(path + ".env.actor_layout",
                        "method 'student' reads the 'proprio' layout (the teacher's comes from "
                        "the privileged state), got '" +
                            std::string(enum_name(env.actor_layout)) + "'");
    if (teacher.checkpoint.empty())
      throw ConfigError(path + ".teacher.checkpoint",
                        "method 'student' needs the teacher policy it imitates");
    if (vision.num_points <= 0)
      throw ConfigError(path + ".vision.num_points",
                        "method 'student' has no encoder to take the point count from: set the "
                        "rows of each cloud block (the paper's: 1024)");
    if (!curriculum.stages.empty())
      throw ConfigError(path + ".curriculum.stages",
                        "method 'student' imitates its teacher on the task's goals; a goal "
                        "curriculum is for the PPO methods");
  }
  if (!curriculum.stages.empty() && eval.every <= 0)
    throw ConfigError(path + ".eval.every",
                      "a goal curriculum moves on at the periodic evaluation; set eval.every > 0");
}

void run_policy_train(const PolicyTrainJobConfig& cfg, RunContext& ctx) {
  if (cfg.method == PolicyMethod::kStudent) return run_student_train(cfg, ctx);
  nn::set_torch_threads(cfg.torch_threads);
  VisionConfig vision = cfg.vision;
  nn::PointNet2Encoder encoder{nullptr};
  if (cfg.method == PolicyMethod::kOurs)
    encoder = load_frozen_encoder(cfg.encoder.checkpoint, "config.encoder.checkpoint",
                                  cfg.env.task.object, &vision, "config.vision", ctx);
  // Data parallel when launched as one of several ranks (`reorient run --nproc N`, torchrun's or
  // Slurm's variables): each rank steps its own envs, seeded apart; rank 0 evaluates, keeps the
  // best checkpoint and decides the curriculum stage, which every rank then takes.
  const std::shared_ptr<learn::Collective> collective = learn::process_collective();
  const int rank = collective ? collective->rank() : 0;
  const bool root = rank == 0;
  EnvPoolConfig rank_env = cfg.env;
  rank_env.seed += 7919 * rank;
  if (collective && collective->world() > 1)
    ctx.log("data parallel: " + collective->info().describe() + ", envs seeded " +
            std::to_string(rank_env.seed));
  PolicyEnv train_env = make_policy_env(cfg.method, rank_env, vision, encoder,
                                        cfg.encoder.checkpoint, "config.env");
  learn::VecEnv& env = train_env.env();
  // The goal curriculum: the pool draws from the current stage's goals (before the runner's
  // first reset); the stage travels in the checkpoints.
  GoalCurriculum curriculum(cfg.curriculum, cfg.env.task);
  train_env.pool().set_goals(curriculum.goals());
  learn::PpoRunner runner(env, *train_env.input, cfg.ppo, "config.ppo");
  runner.distribute(collective);
  if (curriculum.enabled())
    runner.keep_state([&] { return json{{"curriculum", curriculum.state()}}; },
                      [&](const json& state) {
                        const std::string source =
                            ctx.resume_from() ? ctx.resume_from()->string() : "checkpoint";
                        if (!state.is_object() || !state.contains("curriculum")) {
                          ctx.log("the checkpoint has no curriculum stage: starting at stage 0");
                          return;
                        }
                        curriculum.restore(state["curriculum"], source);
                        train_env.pool().set_goals(curriculum.goals());
                        ctx.log("curriculum: resumed at stage " +
                                std::to_string(curriculum.stage()) + " of " +
                                std::to_string(curriculum.final_stage()) + ", goals " +
                                curriculum.goals().to_json().dump());
                      });
  const auto spec = env.spec();
  if (train_env.vision) ctx.log("vision: " + train_env.vision->observer().description());
  ctx.log("policy.train: method " + std::string(enum_name(cfg.method)) + ", actor " + spec.actor_layout + " (" +
          std::to_string(train_env.input->dim()) + "), critic " + spec.critic_layout + " (" +
          std::to_string(spec.critic_dim) + "), " + std::to_string(spec.num_envs) + " envs x " +
          std::to_string(cfg.ppo.runner.num_steps_per_env) + " steps per iteration");
  eval::BestCheckpoint best(ctx);
  double eval_s = 0;
  // The protocol on the goals of curriculum stage `stage`.
  auto protocol = [&](int stage, EvalActions actions) {
    EnvPoolConfig env_cfg = eval::protocol_env(cfg.env, cfg.env.task.object, cfg.eval.trials);
    env_cfg.seed = cfg.eval.seed;
    curriculum.goals_of(stage).apply_to(&env_cfg.task);
    PolicyEnv eval_env = make_policy_env(cfg.method, env_cfg, vision, encoder,
                                         cfg.encoder.checkpoint, "config.eval");
    std::optional<torch::Generator> sample;
    if (actions == EvalActions::kStochastic)
      sample = at::make_generator<at::CPUGeneratorImpl>(cfg.eval.seed * 7919ULL + 1);
    eval::EpisodeTally t;
    t.add(eval::run_episodes(runner.model(), *eval_env.input, eval_env.env(),
                             env_cfg.task.episode_length + 1, {}, sample));
    return t;
  };
  // Ranks other than 0 wait for rank 0's verdict on the stage.
  auto follow_root_stage = [&] {
    torch::Tensor s = torch::full({1}, static_cast<double>(curriculum.stage()), torch::kFloat64);
    collective->broadcast(s, 0);
    const int root_stage = static_cast<int>(s.item<double>());
    if (root_stage == curriculum.stage()) return;
    while (curriculum.stage() < root_stage) curriculum.observe(1.0);  // thresholds are <= 1
    train_env.pool().set_goals(curriculum.goals());
    ctx.log("curriculum: rank 0 moved on; now stage " + std::to_string(curriculum.stage()));
  };
  auto evaluate = [&](int iteration) {
    if (!root) return follow_root_stage();
    const Stopwatch sw;
    const int stage = curriculum.stage();
    const eval::EpisodeTally t = protocol(stage, cfg.eval.actions);
    eval::report_validation(ctx, iteration, t);
    const bool better = best.improves(t, stage);
    if (better) {
      runner.save(best.checkpoint_path(), /*with_optimizer=*/false);
      best.record(iteration, t, cfg.eval.seed, stage);
    }
    eval_s += sw.seconds();
    ctx.log(std::string(cfg.eval.actions == EvalActions::kStochastic ? "stochastic " : "") +
            "evaluation at iteration " + std::to_string(iteration) +
            (curriculum.enabled() ? " (curriculum stage " + std::to_string(stage) + ")" : "") +
            ": " + std::to_string(t.reoriented) + "/" + std::to_string(t.episodes) +
            " reoriented, " + std::to_string(t.drops) + " drops, " +
            std::to_string(t.timeouts) + " time-outs" +
            (better ? " (best so far: policy_best.pt)" : ""));
    const double threshold = curriculum.advance_at();
    if (curriculum.observe(t.success_rate())) {
      train_env.pool().set_goals(curriculum.goals());
      ctx.log("curriculum: stage " + std::to_string(stage) +
              (curriculum.reason() == "threshold"
                   ? " passed (" + std::to_string(t.success_rate()) + " >= " +
                         std::to_string(threshold) + ")"
                   : " plateaued below " + std::to_string(threshold) +
                         " (patience: no new best in " +
                         std::to_string(cfg.curriculum.stages[stage].patience) +
                         " evaluations)") +
              "; now stage " + std::to_string(curriculum.stage()) + ", goals " +
              curriculum.goals().to_json().dump());
    }
    if (collective && collective->world() > 1) follow_root_stage();
  };
  double steps_per_s = 0;
  int n = 0;
  const Stopwatch train_sw;
  const bool done = runner.train(ctx, "policy.pt", [&](const learn::IterationStats& s) {
    steps_per_s += s.env_steps_per_s;
    ++n;
    ctx.metric(s.iteration, "faults", static_cast<double>(train_env.pool().faults()));
    if (train_env.vision) {
      const VisionEnvTimers vt = train_env.vision->timers();
      ctx.metric(s.iteration, "vision_s", vt.vision);
      ctx.metric(s.iteration, "physics_s", vt.physics);
      train_env.vision->reset_timers();
    }
    if (curriculum.enabled())
      ctx.metric(s.iteration, "curriculum_stage", static_cast<double>(curriculum.stage()));
    if (cfg.eval.every > 0 &&
        (s.iteration % cfg.eval.every == 0 || s.iteration == cfg.ppo.runner.iterations))
      evaluate(s.iteration);
  });
  json summary = {{"iterations", runner.iteration()},
                  {"completed", done},
                  {"train_seconds", train_sw.seconds()},
                  {"eval_seconds", eval_s},
                  {"mean_env_steps_per_s", n > 0 ? steps_per_s / n : 0.0},
                  {"faults", train_env.pool().faults()},
                  {"checkpoint", "policy.pt"},
                  {"method", enum_name(cfg.method)}};
  if (encoder) {
    summary["encoder_checkpoint"] = cfg.encoder.checkpoint;
    summary["encoder_fingerprint"] = learn::encoder_fingerprint(encoder);
  }
  if (!best.best().is_null()) summary["best"] = best.best();
  if (collective && collective->world() > 1) {
    summary["rank"] = rank;
    summary["world_size"] = collective->world();
    // The same on every rank when the ranks agree.
    summary["parameter_sums"] = learn::parameter_fingerprint(*runner.model());
  }
  if (curriculum.enabled()) {
    summary["curriculum"] = curriculum.state();
    // The final evaluation: the last policy on the task's own goals, whatever stage was reached.
    if (done && root) {
      const eval::EpisodeTally t = protocol(curriculum.final_stage(), cfg.eval.actions);
      json f = t.protocol_json();
      f["actions"] = enum_name(cfg.eval.actions);
      f["goals"] = curriculum.goals_of(curriculum.final_stage()).to_json();
      f["iteration"] = runner.iteration();
      f["seed"] = cfg.eval.seed;
      summary["final_eval"] = f;
      ctx.metric(runner.iteration(), "final_eval_success_rate", t.success_rate());
      ctx.log("final evaluation (" + std::string(enum_name(cfg.eval.actions)) +
              " actions) on the task's goals: " + std::to_string(t.reoriented) + "/" +
              std::to_string(t.episodes) + " reoriented, " + std::to_string(t.drops) +
              " drops, " + std::to_string(t.timeouts) + " time-outs");
    }
  }
  ctx.summary(summary);
}

void run_policy_eval(const PolicyEvalJobConfig& cfg, RunContext& ctx) {
  nn::set_torch_threads(cfg.torch_threads);
  LoadedPolicy policy =
      load_any_policy(cfg.checkpoint, cfg.encoder.checkpoint, cfg.vision, cfg.objects, ctx);
  PolicyInputs& inputs = policy.inputs;
  const PolicyMethod method = inputs.method;
  const VisionConfig& vision = inputs.vision;
  nn::PointNet2Encoder& encoder = inputs.encoder;
  const std::string& encoder_path = inputs.encoder_path;
  json results = json::array();
  std::int64_t vision_step = 0;  // x of latent_distance / geodesic_distance, over the objects
  std::ostringstream csv;
  csv << "object,trials,successes,avg_steps_to_reorient,drops,timeouts,faults\n";
  for (std::size_t oi = 0; oi < cfg.objects.size(); ++oi) {
    const std::string& object = cfg.objects[oi];
    ctx.progress(static_cast<double>(oi) / cfg.objects.size(), "evaluating " + object);
    const EnvPoolConfig env_cfg = eval::protocol_env(cfg.env, object, cfg.trials);
    if (method != PolicyMethod::kTeacher && env_cfg.actor_layout != ActorLayout::kProprio)
      throw ConfigError("config.env.actor_layout",
                        "policy " + cfg.checkpoint + " (method " + enum_name(method) +
                            ") reads the 'proprio' layout, got '" +
                            std::string(enum_name(env_cfg.actor_layout)) + "'");
    const bool estimated = cfg.pose_source == PoseSource::kEstimator;
    if (estimated && method != PolicyMethod::kTeacher)
      throw ConfigError("config.pose_source",
                        "\"estimator\" replaces a teacher's object pose; policy " +
                            cfg.checkpoint + " is method " + enum_name(method));
    PolicyEnv penv =
        estimated ? make_estimator_policy_env(env_cfg, cfg.vision, cfg.estimator, "config.env")
                  : make_policy_env(method, env_cfg, vision, encoder, encoder_path, "config.env");
    learn::VecEnv& env = penv.env();
    const auto spec = env.spec();
    policy.check(penv);
    const eval::ActFn act = policy.actions(penv);
    // Frames: the viewer is built once per object (its mesh) and only when frames are wanted.
    std::unique_ptr<SimViewer> viewer;
    const int video_trials = std::min(cfg.video_trials, spec.num_envs);
    if (cfg.frame_every > 0 || video_trials > 0) {
      viewer = SimViewer::create(penv.pool().task(), cfg.viewer, ctx);
      if (viewer && oi == 0) ctx.log("frames: " + viewer->description());
    }
    std::vector<int> written(video_trials, 0);
    const std::string snap_name = "eval_" + object;
    // "ours": trial 0's latent distance next to its true d_R, and its two clouds.
    auto on_vision_step = [&](int t, const std::vector<bool>& done) {
      if (!penv.vision || done[0]) return;
      const VisionBatch& b = penv.vision->last();
      if (encoder) {
        torch::Tensor z;
        {
          torch::NoGradGuard no_grad;
          z = encoder->forward(torch::cat({b.current.slice(0, 0, 1), b.goal.slice(0, 0, 1)}));
        }
        const double latent = (z[0] - z[1]).norm().item<double>();
        const EnvData::Poses poses = penv.pool().env(0).poses();
        const double d_r =
            so3::geodesic(so3::Quat(poses.object.rotation()).normalized(), poses.goal);
        ctx.metric(vision_step, "latent_distance", latent);
        ctx.metric(vision_step, "geodesic_distance", d_r);
        ++vision_step;
      }
      if (cfg.frame_every > 0 && t % cfg.frame_every == 0) {
        auto row = [&](const torch::Tensor& clouds, std::int64_t n) {
          const auto c = clouds[0].contiguous();
          PointCloud pc(static_cast<std::size_t>(n));
          std::copy(c.data_ptr<float>(), c.data_ptr<float>() + n * 6, pc.data());
          return pc;
        };
        const std::int64_t visible =
            std::min<std::int64_t>(b.visible[0].item<std::int32_t>(), b.current.size(1));
        const PointCloud cur = row(b.current, visible), goal = row(b.goal, b.goal.size(1));
        ctx.snapshot({Snapshot::Kind::kCloud, "obs_" + object + "_current", t,
                      "application/x-reorient-cloud", encode_clouds({&cur})});
        ctx.snapshot({Snapshot::Kind::kCloud, "obs_" + object + "_goal", t,
                      "application/x-reorient-cloud", encode_clouds({&goal})});
      }
    };
    auto on_step = [&](int t, const std::vector<bool>& done) {
      on_vision_step(t, done);
      // The estimator: trial 0's observed cloud and the model at its estimated pose.
      if (penv.estimated && !done[0] && cfg.frame_every > 0 && t % cfg.frame_every == 0) {
        const PointCloud observed = penv.estimated->observed(0);
        const PointCloud model = penv.estimated->model_at_estimate(0);
        ctx.snapshot({Snapshot::Kind::kCloud, "registration_" + object, t,
                      "application/x-reorient-cloud", encode_clouds({&observed, &model})});
      }
      if (!viewer) return;
      if (cfg.frame_every > 0 && t % cfg.frame_every == 0)
        ctx.snapshot(viewer->snapshot(penv.pool().env(0), snap_name, t));
      if (t % cfg.video_every != 0) return;
      for (int k = 0; k < video_trials; ++k) {
        if (done[k] || written[k] >= cfg.video_max_frames) continue;
        char rel[160];
        std::snprintf(rel, sizeof rel, "frames/%s/trial_%02d/frame_%04d.png", object.c_str(), k,
                      t);
        viewer->write_png(penv.pool().env(k), ctx.artifacts_dir() / rel);
        ++written[k];
      }
    };
    std::optional<torch::Generator> sample;
    if (cfg.actions == EvalActions::kStochastic)
      sample = at::make_generator<at::CPUGeneratorImpl>(env_cfg.seed * 7919ULL + oi + 1);
    const auto episodes =
        eval::run_episodes(act, env, env_cfg.task.episode_length + 1, on_step, sample);
    for (int k = 0; k < video_trials; ++k) {
      if (written[k] == 0) continue;
      char rel[160];
      std::snprintf(rel, sizeof rel, "frames/%s/trial_%02d", object.c_str(), k);
      ctx.artifact(rel);
    }
    eval::EpisodeTally o;
    o.add(episodes);
    json r = {{"object", object}};
    r.update(o.protocol_json());
    if (penv.estimated) {
      r["pose_estimates"] = summarise_estimates(penv.estimated->records());
      const json& pe = r["pose_estimates"];
      char line[200];
      std::snprintf(line, sizeof line,
                    ": pose estimates: rotation error median %.3f rad (%.3f modulo symmetry), "
                    "%.1f ms each",
                    pe["rot_err"]["median"].get<double>(), pe["rot_err_sym"]["median"].get<double>(),
                    pe["ms_per_estimate"]["mean"].get<double>());
      ctx.log(object + line);
    }
    if (!written.empty()) {
      json v = json::array();
      for (int k = 0; k < video_trials; ++k) {
        if (written[k] == 0) continue;
        char rel[160];
        std::snprintf(rel, sizeof rel, "frames/%s/trial_%02d", object.c_str(), k);
        v.push_back({{"trial", k}, {"dir", rel}, {"frames", written[k]},
                     {"outcome", episodes.size() == std::size_t(spec.num_envs)
                                     ? to_json(episodes[k])
                                     : json()}});
      }
      r["videos"] = v;
    }
    results.push_back(r);
    csv << object << ',' << o.episodes << ',' << o.reoriented << ','
        << (o.reoriented ? o.avg_steps().dump() : "") << ',' << o.drops << ',' << o.timeouts
        << ',' << o.faults << '\n';
    ctx.metric(static_cast<std::int64_t>(oi), eval::metric::successes_of(object),
               static_cast<double>(o.reoriented));
    ctx.log(object + ": " + std::to_string(o.reoriented) + "/" + std::to_string(o.episodes) +
            " reoriented, " + std::to_string(o.drops) + " drops, " + std::to_string(o.timeouts) +
            " time-outs");
  }
  json report = {{"checkpoint", cfg.checkpoint},
                 {"method", enum_name(method)},
                 {"pose_source", enum_name(cfg.pose_source)},
                       {"protocol", {{"trials_per_object", cfg.trials},
                                     {"actions", cfg.actions == EvalActions::kStochastic
                                                     ? "stochastic (sampled from the policy)"
                                                     : "deterministic (policy mean)"},
                                     {"episode_length", cfg.env.task.episode_length},
                                     {"success_tolerance_rad", cfg.env.task.success_tolerance}}},
                       {"objects", results}};
  if (encoder) {
    report["encoder_checkpoint"] = encoder_path;
    report["sensor"] = enum_name(vision.sensor);
  }
  write_file_atomic(ctx.artifacts_dir() / "policy_eval.json", report.dump(2));
  ctx.artifact("policy_eval.json");
  write_file_atomic(ctx.artifacts_dir() / "policy_eval.csv", csv.str());
  ctx.artifact("policy_eval.csv");
  ctx.summary(report);
  ctx.progress(1.0, "done");
}

void run_ppo_classic(const PpoClassicJobConfig& cfg, RunContext& ctx) {
  learn::PointReachEnv env(cfg.env);
  learn::IdentityActorInput input(env.spec());
  learn::PpoRunner runner(env, input, cfg.ppo, "config.ppo");
  const Stopwatch sw;
  const bool done = runner.train(ctx, "policy.pt");
  const double train_s = sw.seconds();
  learn::PointReachConfig eval_cfg = cfg.env;
  eval_cfg.num_envs = cfg.eval_envs;
  eval_cfg.seed = cfg.env.seed + 1000003;  // episodes the policy did not train on
  learn::PointReachEnv eval_env(eval_cfg);
  learn::IdentityActorInput eval_input(eval_env.spec());
  const auto episodes =
      eval::run_episodes(runner.model(), eval_input, eval_env, cfg.env.episode_steps);
  eval::EpisodeTally t;
  t.add(episodes);
  const double n = std::max<std::size_t>(1, episodes.size());
  ctx.summary({{"iterations", runner.iteration()},
               {"completed", done},
               {"train_seconds", train_s},
               {"eval_episodes", episodes.size()},
               {"eval_mean_return", t.ret / n},
               {"eval_success_rate", double(t.reoriented) / n}});
}

void register_policy_kinds(JobRegistry* r) {
  add_preset_kind<PolicyTrainJobConfig>(
      r, "policy.train",
      "Train a reorientation policy with PPO (asymmetric critic) on the simulator's env pool",
      run_policy_train);
  r->add<PolicyEvalJobConfig>(
      "policy.eval",
      "Evaluate a policy: trials per object, deterministic actions; successes, steps, drops",
      run_policy_eval);
  add_preset_kind<PpoClassicJobConfig>(
      r, "ppo.classic", "Train PPO on the 2-D point-mass reach (end-to-end check of PPO)",
      run_ppo_classic);
}

}  // namespace reorient
