// `reorient bench vision`: collection throughput of the paper's policy ("ours") -- env steps/s
// of physics + the vision observation + the frozen encoder + the policy's action -- per sensor
// back-end and env count, with the time split into those four parts; and, in the same run, the
// teacher layout's env steps/s (physics + the policy on the 154-dim state) as the baseline.
#include <chrono>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>

#include "bench/benchmarks.h"
#include "engine/core/timer.h"
#include "engine/jobs/sim_vec_env.h"
#include "engine/jobs/vision_vec_env.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/frozen_encoder_input.h"
#include "engine/learn/ppo_config.h"
#include "engine/learn/ppo_modules.h"
#include "engine/nn/threads.h"

namespace reorient::bench {
int bench_vision(const std::vector<std::string>& args) {
  std::vector<std::string> env_list = {"1", "16", "64", "128"}, sensors = {"points", "render"};
  double seconds = 3.0;
  int threads = 2;
  std::string encoder_path =
      (std::filesystem::path(REORIENT_SOURCE_DIR) / "models/encoder_small/encoder.pt").string();
  for (std::size_t i = 0; i < args.size(); ++i) {
    const bool has = i + 1 < args.size();
    if (args[i] == "--envs" && has) env_list = comma_list(args[++i]);
    else if (args[i] == "--sensors" && has) sensors = comma_list(args[++i]);
    else if (args[i] == "--seconds" && has) seconds = std::stod(args[++i]);
    else if (args[i] == "--threads" && has) threads = std::stoi(args[++i]);
    else if (args[i] == "--encoder" && has) encoder_path = args[++i];
    else {
      std::fprintf(stderr, "bench vision: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  nn::set_torch_threads(threads);
  nn::PointNet2Encoder encoder{nullptr};
  std::string encoder_source = encoder_path;
  if (std::filesystem::exists(encoder_path)) {
    encoder = learn::load_encoder(encoder_path);
  } else {
    encoder = nn::PointNet2Encoder(nn::encoder_preset(Preset::kSmall));
    encoder_source = "untrained small preset (" + encoder_path + " not found)";
  }
  const learn::PpoConfig ppo = learn::ppo_preset(Preset::kSmall);
  learn::PolicyNetConfig net = ppo.policy;
  net.actor_hidden = {256, 128};  // configs/policy_ours_small.json
  net.critic_hidden = {256, 128};
  emit("vision", json{{"hardware_threads", std::thread::hardware_concurrency()},
                      {"threads", threads},
                      {"encoder", encoder_source},
                      {"encoder_points", encoder->config().num_points}});
  for (const std::string& es : env_list) {
    const int n = std::stoi(es);
    torch::manual_seed(0);
    // The baseline: the teacher layout, physics + the policy.
    {
      SimVecEnv env(small_teacher_env(n, threads, ActorLayout::kTeacher));
      learn::ActorCritic model(env.spec().actor_dim, env.spec().critic_dim, 20, net);
      learn::VecStep s = env.reset();
      double physics = 0, policy = 0;
      long steps = 0;
      Stopwatch total;
      while (total.seconds() < seconds || steps < 5) {
        Stopwatch sw;
        const torch::Tensor a = model->act_inference(s.actor_obs);
        policy += sw.lap();
        s = env.step(a);
        physics += sw.lap();
        ++steps;
      }
      const double wall = total.seconds();
      emit("vision", json{{"layout", "teacher"}, {"envs", n},
                          {"env_steps_per_s", double(steps) * n / wall},
                          {"ms_per_step", {{"physics", 1e3 * physics / steps},
                                           {"policy", 1e3 * policy / steps}}}});
    }
    for (const std::string& sensor : sensors) {
      VisionConfig vc;
      vc.sensor = parse_enum<SensorKind>(sensor, "--sensors");
      vc.num_points = encoder->config().num_points;
      std::unique_ptr<VisionVecEnv> env;
      try {
        env = std::make_unique<VisionVecEnv>(small_teacher_env(n, threads, ActorLayout::kProprio), vc);
      } catch (const std::exception& e) {
        emit("vision", json{{"layout", "ours"}, {"sensor", sensor}, {"envs", n},
                            {"skipped", e.what()}});
        continue;
      }
      learn::FrozenEncoderActorInput input(env->spec(), encoder, encoder_source);
      learn::ActorCritic model(input.dim(), env->spec().critic_dim, 20, net);
      learn::VecStep s = env->reset();
      env->reset_timers();
      double encode = 0, policy = 0;
      long steps = 0;
      Stopwatch total;
      while (total.seconds() < seconds || steps < 5) {
        Stopwatch sw;
        const torch::Tensor f = input.features(s);
        encode += sw.lap();
        const torch::Tensor a = model->act_inference(f);
        policy += sw.lap();
        s = env->step(a);
        ++steps;
      }
      const double wall = total.seconds();
      const VisionEnvTimers vt = env->timers();
      const VisionTimers ot = env->observer().timers();
      auto ms = [&](double x) { return 1e3 * x / steps; };
      emit("vision",
           json{{"layout", "ours"}, {"sensor", sensor}, {"envs", n},
                {"env_steps_per_s", double(steps) * n / wall},
                {"ms_per_step", {{"physics", ms(vt.physics)},
                                 {"sensor", ms(ot.sensor)},
                                 {"resample", ms(ot.resample)},
                                 {"goal_clouds", ms(ot.goal)},
                                 {"encoder", ms(encode)},
                                 {"policy", ms(policy)}}},
                {"goals_drawn_per_step", double(ot.goals_drawn) / std::max<long>(1, ot.batches)},
                {"goals_encoded", input.goals_encoded()},
                {"description", env->observer().description()}});
    }
  }
  return 0;
}

}  // namespace reorient::bench
