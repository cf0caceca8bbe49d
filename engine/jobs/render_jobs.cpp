#include "engine/jobs/render_jobs.h"

#include <algorithm>

#include "engine/core/error.h"
#include "engine/core/fs.h"
#include "engine/core/stats.h"
#include "engine/geometry/cloud_codec.h"
#include "engine/jobs/registry.h"

namespace reorient {

void run_dataset_render(const DatasetRenderConfig& cfg, RunContext& ctx) {
  using namespace render;
  auto gl = EglContext::create();
  ctx.log("EGL " + gl->platform() + ": " + gl->renderer() + ", " + gl->version());
  Renderer renderer(gl.get());
  ObjectScenes scenes(cfg.objects, cfg.occluders, cfg.rig, cfg.seed, &renderer);
  const std::vector<Camera> rig = make_rig(cfg.rig);
  Rng rng(cfg.seed);

  RenderedDataset data;
  data.objects = cfg.objects;
  data.num_points = cfg.observation.num_points;
  const int total = scenes.num_objects() * cfg.samples_per_object;
  std::vector<double> visible_counts;
  for (int begin = 0; begin < total; begin += cfg.batch_envs) {
    if (ctx.should_stop()) throw RunError("stopped before the dataset was complete");
    const int n = std::min(cfg.batch_envs, total - begin);
    std::vector<SceneInstances> envs(n);
    std::vector<GoalSpec> goals(n);
    std::vector<ObjectScenes::Scene> samples(n);
    for (int e = 0; e < n; ++e) {
      const int k = (begin + e) % scenes.num_objects();
      samples[e] = scenes.sample(k, rng);
      goals[e] = scenes.goal(k, samples[e]);
      envs[e] = samples[e].instances;
    }
    if (begin == 0) {
      const Camera viewer = viewer_camera(cfg.viewer, cfg.rig.target);
      ctx.snapshot(frame_snapshot(&renderer, viewer, envs[0], "dataset_sample", 0,
                                  cfg.viewer.format, cfg.viewer.jpeg_quality));
    }
    const auto obs = observe(&renderer, rig, envs, goals, cfg.observation, rng);
    {
      // The first sample of every batch for the dashboard's viewer: what the cameras fused
      // (visible rows) beside its goal cloud (the canonical mesh as the sample shows it).
      PointCloud seen(obs[0].current.visible);
      std::copy(obs[0].current.cloud.data(),
                obs[0].current.cloud.data() + seen.size() * PointCloud::kStride, seen.data());
      ctx.snapshot({Snapshot::Kind::kCloud, "sample_current", begin,
                    "application/x-reorient-cloud", encode_clouds({&seen})});
      ctx.snapshot({Snapshot::Kind::kCloud, "sample_goal", begin, "application/x-reorient-cloud",
                    encode_clouds({&obs[0].goal})});
    }
    for (int e = 0; e < n; ++e) {
      RenderedSample s;
      s.object = (begin + e) % scenes.num_objects();
      s.visible = obs[e].current.visible;
      s.orientation = samples[e].orientation;
      s.position = samples[e].position;
      s.cloud = obs[e].current.cloud;
      s.mask = obs[e].current.mask;
      visible_counts.push_back(static_cast<double>(s.visible));
      data.samples.push_back(std::move(s));
    }
    ctx.progress(double(begin + n) / total,
                 "rendered " + std::to_string(begin + n) + "/" + std::to_string(total));
  }
  write_rendered_dataset(ctx.artifacts_dir() / "rendered_clouds.bin", data);
  ctx.artifact("rendered_clouds.bin");
  std::size_t empty = 0;
  for (double v : visible_counts) empty += v == 0;
  json summary = json::object();
  summary["samples"] = data.samples.size();
  summary["num_points"] = data.num_points;
  summary["mean_visible_points"] = stats::mean(visible_counts);
  summary["empty_samples"] = empty;
  summary["file"] = "rendered_clouds.bin";
  summary["occluders"] = enum_name(cfg.occluders.kind);
  if (cfg.occluders.kind == OccluderKind::kHand) summary["hand_retries"] = scenes.hand_retries();
  summary["renderer"] = gl->renderer();
  ctx.summary(summary);
}

void register_render_kinds(JobRegistry* r) {
  r->add<DatasetRenderConfig>(
      "dataset.render",
      "Render objects at random orientations behind hand-like occluders; store fused clouds",
      run_dataset_render);
}

}  // namespace reorient
