// reorient bench render: fused partial clouds per second through the paper's three 128x128
// RGB-D cameras, for N environments rendered as one tiled batch, and the time split per stage.
#include <chrono>
#include <sstream>

#include "bench/benchmarks.h"
#include "engine/assets/mesh_builders.h"
#include "engine/assets/objects.h"
#include "engine/scene/hand_scenes.h"
#include "engine/scene/object_scenes.h"
#include "engine/render/observation.h"

namespace reorient::bench {

int bench_render(const std::vector<std::string>& args) {
  std::vector<int> env_counts = {1, 16, 64, 256};
  double seconds = 1.0;
  int points = 1024;
  std::vector<std::string> objects = object_names();
  render::RendererOptions options;
  std::string scene = "primitives";
  for (std::size_t i = 0; i + 1 < args.size(); i += 2) {
    if (args[i] == "--envs") {
      env_counts = int_list(args[i + 1]);
    } else if (args[i] == "--seconds") {
      seconds = std::stod(args[i + 1]);
    } else if (args[i] == "--points") {
      points = std::stoi(args[i + 1]);
    } else if (args[i] == "--scene") {
      scene = args[i + 1];
      if (scene != "primitives" && scene != "hand") {
        std::fprintf(stderr, "bench render: --scene is primitives or hand, not %s\n",
                     scene.c_str());
        return 2;
      }
    } else if (args[i] == "--lod") {
      options.sensor_lod_error_m = std::stod(args[i + 1]);
    } else if (args[i] == "--objects") {
      objects = comma_list(args[i + 1]);
    } else {
      std::fprintf(stderr, "bench render: unknown option %s\n", args[i].c_str());
      return 2;
    }
  }
  using namespace render;
  std::unique_ptr<EglContext> ctx;
  try {
    ctx = EglContext::create();
  } catch (const EglError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  Renderer renderer(ctx.get(), options);
  std::vector<int> ids;
  std::vector<const Mesh*> meshes;
  for (const auto& name : objects) {
    ids.push_back(renderer.add_mesh(library_object(name).mesh));
    meshes.push_back(&library_object(name).mesh);
  }
  const int capsule = renderer.add_mesh(mesh_build::capsule(0.01f, -0.03f, 0.03f, 6, 16));
  const CameraRigConfig rig_cfg;
  const std::vector<Camera> rig = make_rig(rig_cfg);
  // --scene hand: the objects held by the simulated hand, and the physics cost of a policy
  // step of those envs (one thread), which the target compares the rendering with.
  std::unique_ptr<HandScenes> hand;
  double physics_us = 0;
  if (scene == "hand") {
    const OccluderConfig occluders;  // dataset.render's defaults for the hand
    hand = std::make_unique<HandScenes>(
        objects, 0, Eigen::Vector3d(rig_cfg.target[0], rig_cfg.target[1], rig_cfg.target[2]),
        occluders.hand_settle_steps, occluders.hand_action_range, &renderer);
    Rng arng(1);
    std::vector<float> action(20);
    int steps = 0;
    const auto p0 = std::chrono::steady_clock::now();
    for (int round = 0; round < 100; ++round)
      for (std::size_t k = 0; k < objects.size(); ++k) {
        for (float& a : action) a = static_cast<float>(arng.uniform(-1, 1));
        hand->env(static_cast<int>(k)).step_auto(hand->task(static_cast<int>(k)), action.data());
        ++steps;
      }
    physics_us =
        1e6 * std::chrono::duration<double>(std::chrono::steady_clock::now() - p0).count() / steps;
  }
  ObservationConfig cfg;
  cfg.num_points = points;
  cfg.goal_points = points;
  Rng rng(0);
  const Eigen::Vector3f target(rig_cfg.target[0], rig_cfg.target[1], rig_cfg.target[2]);
  for (int n : env_counts) {
    std::vector<SceneInstances> envs(n);
    std::vector<GoalSpec> goals(n);
    for (int e = 0; e < n; ++e) {
      const int k = e % static_cast<int>(ids.size());
      if (hand) {
        HandScenes::Scene s = hand->sample(k, ids[k], rng);
        envs[e] = std::move(s.instances);
        goals[e] = GoalSpec{meshes[k], s.orientation, s.position, s.scale};
        continue;
      }
      Instance o;
      o.mesh = ids[k];
      o.pose.linear() = so3::random_uniform(rng).toRotationMatrix().cast<float>();
      o.pose.translation() = target;
      envs[e].push_back(o);
      for (int f = 0; f < 3; ++f) {  // three finger-like occluders
        Instance h;
        h.mesh = capsule;
        h.segment = kHand;
        h.pose.linear() = so3::random_uniform(rng).toRotationMatrix().cast<float>();
        h.pose.translation() = target + (so3::random_axis(rng) * 0.06).cast<float>();
        envs[e].push_back(h);
      }
      goals[e] = GoalSpec{meshes[k], so3::random_uniform(rng), target, 1.f};
    }
    std::size_t triangles = 0;  // drawn per env and camera, on average
    for (const auto& env : envs)
      for (const Instance& inst : env) triangles += renderer.sensor_faces(inst.mesh);
    ObserveTimings sum;
    int calls = 0;
    const auto run = [&] {
      ObserveTimings t;
      observe(&renderer, rig, envs, goals, cfg, rng, &t);
      sum.draw_s += t.draw_s;
      sum.readback_s += t.readback_s;
      sum.back_projection_s += t.back_projection_s;
      sum.resampling_s += t.resampling_s;
      sum.goal_s += t.goal_s;
      ++calls;
    };
    run();  // warm-up (framebuffer allocation), not counted
    sum = ObserveTimings{};
    calls = 0;
    const auto start = std::chrono::steady_clock::now();
    double elapsed = 0;
    while (calls < 2 || elapsed < seconds) {
      run();
      elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    const double per_call = elapsed / calls;
    const double ms = 1000.0 / calls;
    emit("render",
         json{{"envs", n},
              {"cameras", rig.size()},
              {"resolution", std::to_string(rig_cfg.width) + "x" + std::to_string(rig_cfg.height)},
              {"points", points},
              {"sensor_lod_error_m", options.sensor_lod_error_m},
              {"triangles_per_view", double(triangles) / n},
              {"calls", calls},
              {"clouds_per_s", n / per_call},
              {"ms_per_batch", per_call * 1000},
              {"ms_per_env", per_call * 1000 / n},
              {"draw_ms", sum.draw_s * ms},
              {"readback_ms", sum.readback_s * ms},
              {"backprojection_ms", sum.back_projection_s * ms},
              {"resampling_ms", sum.resampling_s * ms},
              {"goal_sampling_ms", sum.goal_s * ms},
              {"scene", scene},
              {"physics_us_per_policy_step", hand ? json(physics_us) : json(nullptr)},
              {"render_over_physics", hand ? json(per_call * 1e6 / n / physics_us) : json(nullptr)},
              {"renderer", ctx->renderer()},
              {"platform", ctx->platform()}});
  }
  return 0;
}

}  // namespace reorient::bench
