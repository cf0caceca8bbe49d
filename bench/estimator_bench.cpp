// `reorient bench estimator`: the registration baselines' pose estimator on in-hand clouds of
// the benchmark objects. A teacher (the shipped small one by default) moves each object in the
// hand for --steps policy steps in --envs envs, seeing the simulator's pose; every step the
// fused 1024-row cloud of every env goes to a tracker (EstimatorVecEnv without substitution),
// and every --global-every steps the cloud is also registered from scratch, globally only and
// globally + each refinement. Rotation errors are reported in full and modulo the object's
// geometric symmetry (the cube's 24 rotations, the can's axis), translation errors in mm, and
// the time per estimate at --threads threads (1: one core per env's estimate).
#include <filesystem>
#include <string>

#include "bench/benchmarks.h"
#include "engine/assets/objects.h"
#include "engine/core/error.h"
#include "engine/jobs/estimator_vec_env.h"
#include "engine/learn/policy_checkpoint.h"
#include "engine/nn/threads.h"

namespace reorient::bench {

int bench_estimator(const std::vector<std::string>& args) {
  std::vector<std::string> objects = {"rubiks_cube", "peach", "pear", "tuna_can"};
  std::vector<std::string> refinements = {"point_to_plane", "gicp"};
  int envs = 8, steps = 120, global_every = 10, threads = 1;
  std::string sensor = "points";
  std::string checkpoint =
      (std::filesystem::path(REORIENT_SOURCE_DIR) / "models/policy_teacher_small/policy_best.pt")
          .string();
  for (std::size_t i = 0; i < args.size(); ++i) {
    const bool has = i + 1 < args.size();
    if (args[i] == "--objects" && has) objects = comma_list(args[++i]);
    else if (args[i] == "--refinements" && has) refinements = comma_list(args[++i]);
    else if (args[i] == "--envs" && has) envs = whole_number(args[++i]);
    else if (args[i] == "--steps" && has) steps = whole_number(args[++i]);
    else if (args[i] == "--global-every" && has) global_every = whole_number(args[++i]);
    else if (args[i] == "--threads" && has) threads = whole_number(args[++i]);
    else if (args[i] == "--sensor" && has) sensor = args[++i];
    else if (args[i] == "--checkpoint" && has) checkpoint = args[++i];
    else {
      std::fprintf(stderr, "bench estimator: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  if (envs < 1 || steps < 1 || global_every < 1 || threads < 1) {
    std::fprintf(stderr, "bench estimator: --envs, --steps, --global-every, --threads >= 1\n");
    return 2;
  }
  nn::set_torch_threads(threads);
  learn::ActorCritic teacher = learn::load_policy(checkpoint);
  teacher->eval();
  VisionConfig vision;
  vision.num_points = 1024;
  vision.sensor = parse_enum<SensorKind>(sensor, "--sensor");
  emit("estimator", json{{"checkpoint", checkpoint}, {"threads", threads}, {"envs", envs},
                         {"steps", steps}, {"sensor", sensor}, {"num_points", 1024}});
  for (const std::string& object : objects) {
    for (const std::string& refinement : refinements) {
      perception::PoseEstimatorConfig cfg;
      cfg.refinement = parse_enum<perception::Refinement>(refinement, "--refinements");
      EnvPoolConfig env_cfg = small_teacher_env(envs, threads, ActorLayout::kTeacher);
      env_cfg.task.object = object;
      EstimatorVecEnv env(env_cfg, vision, cfg, /*substitute=*/false);
      const perception::Symmetry sym = perception::symmetry_of(object);
      std::vector<EstimateRecord> global_only, global_refined;
      perception::PoseEstimatorConfig global_cfg = cfg;
      global_cfg.refinement = perception::Refinement::kNone;
      const perception::PoseEstimator global_est(library_object(object).mesh, global_cfg, 3);
      const perception::PoseEstimator& refined_est = env.estimator();
      auto record = [&](const perception::PoseEstimate& est, const Eigen::Isometry3d& truth,
                        int e) {
        EstimateRecord r;
        r.env = e;
        r.ok = r.has_pose = est.ok;
        r.stage = est.stage;
        r.fitness = est.fitness, r.seconds = est.seconds, r.points = est.points;
        r.rot_err = perception::rotation_error(est.pose.linear(), truth.linear());
        r.rot_err_sym = perception::rotation_error(est.pose.linear(), truth.linear(), sym);
        r.trans_err = (est.pose.translation() - truth.translation()).norm();
        return r;
      };
      learn::VecStep s = env.reset();
      long drops = 0;
      for (int t = 0; t <= steps; ++t) {
        if (t % global_every == 0) {
          for (int e = 0; e < envs; ++e) {
            const PointCloud cloud = env.observed(e);
            const Eigen::Isometry3d truth = env.truth(e);
            global_only.push_back(record(global_est.global(cloud, std::uint64_t(t * envs + e)),
                                         truth, e));
            global_refined.push_back(
                record(refined_est.global(cloud, std::uint64_t(t * envs + e)), truth, e));
          }
        }
        if (t == steps) break;
        torch::Tensor a;
        {
          torch::NoGradGuard no_grad;
          a = teacher->act_inference(s.actor_obs);
        }
        s = env.step(a);
        drops += s.terminated.sum().item<long>();
      }
      const json tracked = summarise_estimates(env.records());
      if (refinement == refinements.front())
        emit("estimator", json{{"object", object}, {"mode", "global"},
                               {"symmetry", enum_name(sym)},
                               {"figures", summarise_estimates(global_only)}});
      emit("estimator", json{{"object", object}, {"mode", "global+" + refinement},
                             {"symmetry", enum_name(sym)},
                             {"figures", summarise_estimates(global_refined)}});
      emit("estimator", json{{"object", object}, {"mode", "tracking+" + refinement},
                             {"symmetry", enum_name(sym)}, {"drops", drops},
                             {"figures", tracked}});
    }
  }
  return 0;
}

}  // namespace reorient::bench
