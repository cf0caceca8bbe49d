#include "engine/nn/threads.h"
#include "engine/jobs/render_jobs.h"

#include <torch/torch.h>

#include <algorithm>
#include <cstring>
#include <map>

#include "engine/assets/mesh_builders.h"
#include "engine/core/error.h"
#include "engine/core/fs.h"
#include "engine/core/stats.h"
#include "engine/jobs/hand_scenes.h"
#include "engine/jobs/registry.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/schedule.h"
#include "engine/nn/encoder.h"
#include "engine/nn/metric_loss.h"

namespace reorient {
namespace {

constexpr char kMagic[8] = {'R', 'R', 'C', 'L', 'O', 'U', 'D', '1'};

template <class T>
void put(std::string* out, const T& v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof v);
}

class Reader {
 public:
  Reader(std::string bytes, std::string name) : b_(std::move(bytes)), name_(std::move(name)) {}
  void read(void* dst, std::size_t n) {
    if (pos_ + n > b_.size()) throw RunError(name_ + ": truncated rendered-cloud file");
    std::memcpy(dst, b_.data() + pos_, n);
    pos_ += n;
  }
  template <class T>
  T get() {
    T v;
    read(&v, sizeof v);
    return v;
  }
  bool done() const { return pos_ == b_.size(); }

 private:
  std::string b_, name_;
  std::size_t pos_ = 0;
};

}  // namespace

void write_rendered_dataset(const std::filesystem::path& path, const RenderedDataset& d) {
  std::string out(kMagic, 8);
  put(&out, static_cast<std::uint32_t>(d.samples.size()));
  put(&out, static_cast<std::uint32_t>(d.num_points));
  put(&out, static_cast<std::uint32_t>(d.objects.size()));
  for (const auto& name : d.objects) {
    put(&out, static_cast<std::uint32_t>(name.size()));
    out += name;
  }
  for (const auto& s : d.samples) {
    if (s.cloud.size() != d.num_points || s.mask.size() != d.num_points)
      throw std::invalid_argument("write_rendered_dataset: a sample does not have num_points rows");
    put(&out, static_cast<std::uint32_t>(s.object));
    put(&out, static_cast<std::uint32_t>(s.visible));
    for (double q : so3::to_wxyz(s.orientation)) put(&out, q);
    for (int k = 0; k < 3; ++k) put(&out, s.position[k]);
    out.append(reinterpret_cast<const char*>(s.cloud.data()), s.cloud.values().size() * 4);
    out.append(reinterpret_cast<const char*>(s.mask.data()), s.mask.size());
  }
  write_file_atomic(path, out);
}

RenderedDataset read_rendered_dataset(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path))
    throw RunError("rendered dataset " + path.string() + " not found");
  Reader r(read_file(path), path.string());
  char magic[8];
  r.read(magic, 8);
  if (std::memcmp(magic, kMagic, 8) != 0)
    throw RunError(path.string() + ": not a rendered-cloud file (bad magic)");
  RenderedDataset d;
  const auto n = r.get<std::uint32_t>();
  d.num_points = r.get<std::uint32_t>();
  const auto num_objects = r.get<std::uint32_t>();
  for (std::uint32_t i = 0; i < num_objects; ++i) {
    std::string name(r.get<std::uint32_t>(), '\0');
    r.read(name.data(), name.size());
    d.objects.push_back(name);
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    RenderedSample s;
    s.object = static_cast<int>(r.get<std::uint32_t>());
    s.visible = r.get<std::uint32_t>();
    std::array<double, 4> q;
    for (double& c : q) c = r.get<double>();
    s.orientation = so3::from_wxyz(q);
    for (int k = 0; k < 3; ++k) s.position[k] = r.get<float>();
    s.cloud = PointCloud(d.num_points);
    r.read(s.cloud.data(), d.num_points * PointCloud::kStride * 4);
    s.mask.resize(d.num_points);
    r.read(s.mask.data(), d.num_points);
    if (s.object < 0 || s.object >= static_cast<int>(num_objects) || s.visible > d.num_points)
      throw RunError(path.string() + ": sample " + std::to_string(i) + " is inconsistent");
    d.samples.push_back(std::move(s));
  }
  if (!r.done()) throw RunError(path.string() + ": trailing bytes after the last sample");
  return d;
}

void run_dataset_render(const DatasetRenderConfig& cfg, RunContext& ctx) {
  using namespace render;
  auto gl = EglContext::create();
  ctx.log("EGL " + gl->platform() + ": " + gl->renderer() + ", " + gl->version());
  Renderer renderer(gl.get());
  std::vector<int> ids;
  for (const auto& name : cfg.objects) ids.push_back(renderer.add_mesh(library_object(name).mesh));
  Mesh capsule = mesh_build::capsule(0.01f, -0.03f, 0.03f, 6, 16);
  capsule.default_color = {0.85f, 0.7f, 0.6f};
  Mesh box = mesh_build::box({0.02f, 0.02f, 0.06f});
  box.default_color = {0.3f, 0.3f, 0.35f};
  const int occ_meshes[2] = {renderer.add_mesh(capsule), renderer.add_mesh(box)};
  std::unique_ptr<HandScenes> hand;
  if (cfg.occluders.kind == "hand") {
    const Eigen::Vector3d rig_target(cfg.rig.target[0], cfg.rig.target[1], cfg.rig.target[2]);
    hand = std::make_unique<HandScenes>(cfg.objects, cfg.seed, rig_target,
                                        cfg.occluders.hand_settle_steps,
                                        cfg.occluders.hand_action_range, &renderer);
  }
  const std::vector<Camera> rig = make_rig(cfg.rig);
  const Eigen::Vector3f target(cfg.rig.target[0], cfg.rig.target[1], cfg.rig.target[2]);
  Rng rng(cfg.seed);

  RenderedDataset data;
  data.objects = cfg.objects;
  data.num_points = cfg.observation.num_points;
  const int total = static_cast<int>(cfg.objects.size()) * cfg.samples_per_object;
  std::vector<double> visible_counts;
  for (int begin = 0; begin < total; begin += cfg.batch_envs) {
    if (ctx.should_stop()) throw RunError("stopped before the dataset was complete");
    const int n = std::min(cfg.batch_envs, total - begin);
    std::vector<SceneInstances> envs(n);
    std::vector<GoalSpec> goals(n);
    std::vector<so3::Quat> orientations(n);
    std::vector<Eigen::Vector3f> positions(n, target);
    for (int e = 0; e < n; ++e) {
      const int k = (begin + e) % static_cast<int>(cfg.objects.size());
      if (hand) {
        HandScenes::Scene scene = hand->sample(k, ids[k], rng);
        envs[e] = std::move(scene.instances);
        orientations[e] = scene.orientation;
        positions[e] = scene.position;
        goals[e] = GoalSpec{&library_object(cfg.objects[k]).mesh, scene.orientation,
                            scene.position, scene.scale};
        continue;
      }
      orientations[e] = so3::random_uniform(rng);
      Instance o;
      o.mesh = ids[k];
      o.pose.linear() = orientations[e].toRotationMatrix().cast<float>();
      o.pose.translation() = target;
      envs[e].push_back(o);
      for (int j = 0; j < cfg.occluders.count; ++j) {
        // Towards a random camera, offset sideways: between that camera and the object.
        const Eigen::Vector3f to_cam =
            (rig[rng.below(rig.size())].position() - target).normalized();
        const Eigen::Vector3f side = so3::random_axis(rng).cast<float>() * 0.03f;
        Instance h;
        h.mesh = occ_meshes[rng.below(2)];
        h.segment = kHand;
        h.scale = static_cast<float>(
            rng.uniform(cfg.occluders.min_radius, cfg.occluders.max_radius) / 0.01);
        h.pose.linear() = so3::random_uniform(rng).toRotationMatrix().cast<float>();
        h.pose.translation() = target + static_cast<float>(cfg.occluders.distance) * to_cam + side;
        envs[e].push_back(h);
      }
      goals[e] = GoalSpec{&library_object(cfg.objects[k]).mesh, orientations[e], target, 1.f};
    }
    if (begin == 0) {
      const Camera viewer = viewer_camera(cfg.viewer, cfg.rig.target);
      ctx.snapshot(frame_snapshot(&renderer, viewer, envs[0], "dataset_sample", 0,
                                  cfg.viewer.format, cfg.viewer.jpeg_quality));
    }
    const auto obs = observe(&renderer, rig, envs, goals, cfg.observation, rng);
    for (int e = 0; e < n; ++e) {
      RenderedSample s;
      s.object = (begin + e) % static_cast<int>(cfg.objects.size());
      s.visible = obs[e].current.visible;
      s.orientation = orientations[e];
      s.position = positions[e];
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
  summary["occluders"] = cfg.occluders.kind;
  if (hand) summary["hand_retries"] = hand->retries();
  summary["renderer"] = gl->renderer();
  ctx.summary(summary);
}

}  // namespace reorient

namespace reorient {
namespace {

struct Pair {
  std::size_t a, b;
  double angle;
};

/// Random pairs of two distinct samples of the same object from `groups` (sample indices per
/// object; groups with fewer than two samples are skipped).
std::vector<Pair> make_pairs(const RenderedDataset& d,
                             const std::vector<std::vector<std::size_t>>& groups, int count,
                             Rng& rng) {
  std::vector<const std::vector<std::size_t>*> usable;
  for (const auto& g : groups)
    if (g.size() >= 2) usable.push_back(&g);
  if (usable.empty()) throw RunError("encoder.finetune: no object has two usable rendered samples");
  std::vector<Pair> out;
  for (int i = 0; i < count; ++i) {
    const auto& g = *usable[rng.below(usable.size())];
    const std::size_t a = rng.below(g.size());
    std::size_t b = rng.below(g.size() - 1);
    if (b >= a) ++b;
    out.push_back(
        {g[a], g[b], so3::geodesic(d.samples[g[a]].orientation, d.samples[g[b]].orientation)});
  }
  return out;
}

/// The rendered rows of a sample resampled to the encoder's point count, as (N, 6).
torch::Tensor sample_tensor(const RenderedSample& s, int num_points, Rng& rng) {
  PointCloud valid(s.visible);
  std::copy(s.cloud.data(), s.cloud.data() + s.visible * PointCloud::kStride, valid.data());
  PointCloud c = resample(valid, num_points, rng);
  return torch::from_blob(c.data(), {num_points, PointCloud::kStride}, torch::kFloat32).clone();
}

torch::Tensor pair_batch(const RenderedDataset& d, const std::vector<Pair>& pairs,
                         std::size_t begin, std::size_t end, int num_points, Rng& rng) {
  std::vector<torch::Tensor> first, second;
  for (std::size_t i = begin; i < end; ++i) {
    first.push_back(sample_tensor(d.samples[pairs[i].a], num_points, rng));
    second.push_back(sample_tensor(d.samples[pairs[i].b], num_points, rng));
  }
  return torch::cat({torch::stack(first), torch::stack(second)});
}

/// Pearson correlation of latent distance vs geodesic angle over `pairs`.
double correlation(nn::PointNet2Encoder& model, const RenderedDataset& d,
                   const std::vector<Pair>& pairs, int num_points, std::uint64_t seed) {
  torch::NoGradGuard no_grad;
  model->eval();
  Rng rng(seed);  // the same resampling before and after fine-tuning
  std::vector<double> dist, angle;
  for (std::size_t b = 0; b < pairs.size(); b += 16) {
    const std::size_t e = std::min(pairs.size(), b + 16);
    const auto z = model->forward(pair_batch(d, pairs, b, e, num_points, rng));
    const auto n = static_cast<std::int64_t>(e - b);
    const auto dz = (z.slice(0, 0, n) - z.slice(0, n, 2 * n)).norm(2, 1);
    for (std::int64_t i = 0; i < n; ++i) {
      dist.push_back(dz[i].item<double>());
      angle.push_back(pairs[b + i].angle);
    }
  }
  return stats::pearson(dist, angle);
}

}  // namespace

void run_encoder_finetune(const EncoderFinetuneConfig& cfg, RunContext& ctx) {
  nn::set_torch_threads(cfg.threads);
  nn::PointNet2Encoder model = learn::load_encoder(cfg.checkpoint);
  const nn::EncoderConfig arch = model->config();
  const RenderedDataset data = read_rendered_dataset(cfg.dataset);

  Rng rng(cfg.seed);
  std::vector<std::vector<std::size_t>> train(data.objects.size()), held(data.objects.size());
  std::size_t skipped = 0;
  for (std::size_t o = 0; o < data.objects.size(); ++o) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < data.samples.size(); ++i)
      if (data.samples[i].object == static_cast<int>(o)) {
        if (data.samples[i].visible > 0)
          idx.push_back(i);
        else
          ++skipped;
      }
    for (std::size_t i = idx.size(); i > 1; --i) std::swap(idx[i - 1], idx[rng.below(i)]);
    const std::size_t h = static_cast<std::size_t>(std::round(cfg.holdout_fraction * idx.size()));
    held[o].assign(idx.begin(), idx.begin() + h);
    train[o].assign(idx.begin() + h, idx.end());
  }
  if (skipped) ctx.log("skipped " + std::to_string(skipped) + " samples with no visible point");
  const std::vector<Pair> eval_pairs = make_pairs(data, held, cfg.eval_pairs, rng);
  const std::uint64_t eval_seed = cfg.seed + 7919;
  ctx.progress(0.0, "evaluating before fine-tuning");
  const double before = correlation(model, data, eval_pairs, arch.num_points, eval_seed);
  ctx.metric(0, "heldout_pearson", before);
  ctx.log("held-out rendered pairs: pearson before = " + std::to_string(before));

  torch::optim::Adam opt(model->parameters(), torch::optim::AdamOptions(cfg.lr).weight_decay(0));
  const int steps_per_epoch = (cfg.pairs_per_epoch + cfg.batch_pairs - 1) / cfg.batch_pairs;
  const std::int64_t total = static_cast<std::int64_t>(steps_per_epoch) * cfg.epochs;
  std::int64_t step = 0;
  for (int epoch = 0; epoch < cfg.epochs; ++epoch) {
    const std::vector<Pair> pairs = make_pairs(data, train, cfg.pairs_per_epoch, rng);
    double loss_sum = 0;
    for (int s = 0; s < steps_per_epoch; ++s, ++step) {
      if (ctx.should_stop()) throw RunError("stopped during fine-tuning");
      const double lr = learn::warmup_cosine_lr(step, total, cfg.warmup_steps, cfg.lr, 0.0);
      for (auto& g : opt.param_groups())
        static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
      const std::size_t b = static_cast<std::size_t>(s) * cfg.batch_pairs;
      const std::size_t e = std::min(pairs.size(), b + cfg.batch_pairs);
      model->train();
      const auto z = model->forward(pair_batch(data, pairs, b, e, arch.num_points, rng));
      const auto n = static_cast<std::int64_t>(e - b);
      std::vector<float> ang;
      for (std::size_t i = b; i < e; ++i) ang.push_back(static_cast<float>(pairs[i].angle));
      const auto target = torch::tensor(ang);
      const auto loss = nn::metric_loss(z.slice(0, 0, n), z.slice(0, n, 2 * n), target);
      opt.zero_grad();
      loss.backward();
      opt.step();
      loss_sum += loss.item<double>();
      ctx.metric(step, "loss", loss.item<double>());
      ctx.metric(step, "lr", lr);
    }
    ctx.progress(double(epoch + 1) / cfg.epochs, "epoch " + std::to_string(epoch + 1) + "/" +
                                                     std::to_string(cfg.epochs) + " loss " +
                                                     std::to_string(loss_sum / steps_per_epoch));
  }
  const double after = correlation(model, data, eval_pairs, arch.num_points, eval_seed);
  ctx.metric(step, "heldout_pearson", after);
  learn::save_checkpoint(ctx.artifacts_dir() / "encoder.pt", *model, nullptr,
                         json{{"format", "reorient.encoder/1"},
                              {"encoder", config::to_json(arch)},
                              {"finetuned_from", cfg.checkpoint},
                              {"dataset", cfg.dataset}});
  ctx.artifact("encoder.pt");
  json summary = json::object();
  summary["heldout_pairs"] = eval_pairs.size();
  summary["pearson_before"] = before;
  summary["pearson_after"] = after;
  summary["steps"] = step;
  ctx.summary(summary);
}

void register_render_kinds(JobRegistry* r) {
  r->add<DatasetRenderConfig>(
      "dataset.render",
      "Render objects at random orientations behind hand-like occluders; store fused clouds",
      run_dataset_render);
  r->add<EncoderFinetuneConfig>(
      "encoder.finetune",
      "Fine-tune an encoder checkpoint on rendered clouds; held-out correlation before/after",
      run_encoder_finetune);
}

}  // namespace reorient
