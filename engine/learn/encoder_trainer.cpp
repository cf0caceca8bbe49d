#include "engine/nn/threads.h"
#include "engine/learn/encoder_trainer.h"

#include <cmath>
#include <cstdio>

#include "engine/core/error.h"
#include "engine/core/timer.h"
#include "engine/geometry/cloud_codec.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/schedule.h"
#include "engine/nn/metric_loss.h"

namespace reorient::learn {

void EncoderTrainConfig::validate(const std::string& path) const {
  if (objects.empty() && mesh_paths.empty())
    throw ConfigError(path + ".objects", "no objects to train on (objects and mesh_paths empty)");
  if (encoder) encoder->validate(path + ".encoder");
  occlusion.validate(path + ".occlusion");
}

nn::EncoderConfig EncoderTrainConfig::architecture() const {
  return encoder ? *encoder : nn::encoder_preset(preset);
}

std::vector<ObjectModel> load_training_objects(const EncoderTrainConfig& config,
                                               std::vector<std::string>* warnings) {
  std::vector<ObjectModel> out;
  for (const auto& name : config.objects) out.push_back(library_object(name));
  for (std::size_t i = 0; i < config.mesh_paths.size(); ++i) {
    try {
      out.push_back(load_obj(config.mesh_paths[i], warnings));
    } catch (const std::exception& e) {
      throw RunError("config.mesh_paths[" + std::to_string(i) + "]: " + e.what());
    }
  }
  return out;
}

namespace {

std::vector<const ObjectModel*> pointers(const std::vector<ObjectModel>& objects) {
  std::vector<const ObjectModel*> p;
  for (const auto& o : objects) p.push_back(&o);
  return p;
}

std::string snapshot_bytes(const PairBatch& batch) {
  auto to_cloud = [](const torch::Tensor& t) {
    const auto c = t.contiguous();
    PointCloud pc(static_cast<std::size_t>(c.size(0)));
    std::copy(c.data_ptr<float>(), c.data_ptr<float>() + c.numel(), pc.data());
    return pc;
  };
  const PointCloud a = to_cloud(batch.clouds1[0]), b = to_cloud(batch.clouds2[0]);
  // Side by side so the viewer shows both clouds of the pair apart.
  PointCloud bb = b;
  const Eigen::Vector3f ca = centroid(a), cb = centroid(b);
  translate(&bb, ca - cb + Eigen::Vector3f(0.15f, 0, 0));
  return encode_clouds({&a, &bb});
}

/// Pairs sampled from the objects' meshes, the occlusion curriculum deciding each epoch's
/// occlusion probability (the file comment of encoder_trainer.h: deterministic per step).
class MeshPairs : public PairSource {
 public:
  MeshPairs(const EncoderTrainConfig& config, const std::vector<ObjectModel>& objects)
      : config_(config),
        sampler_(pointers(objects), config.architecture().num_points, config.angle_bins,
                 config.occlusion, config.augment) {}

  std::int64_t steps_per_epoch() const override {
    const std::int64_t pairs =
        static_cast<std::int64_t>(sampler_.num_objects()) * config_.pairs_per_object;
    return (pairs + config_.batch_size - 1) / config_.batch_size;
  }

  PairBatch batch(int epoch, std::int64_t step) override {
    const auto& plan = plan_for(epoch);
    const std::size_t begin = static_cast<std::size_t>(step) * config_.batch_size;
    const std::size_t end =
        std::min(plan.size(), begin + static_cast<std::size_t>(config_.batch_size));
    // Stream of this epoch's pairs: distinct from the plan's stream.
    const Rng base =
        Rng(config_.seed ^ 0x5851f42d4c957f2dULL).split(static_cast<std::uint64_t>(epoch));
    return sampler_.make_batch(plan, begin, end, base);
  }

  void begin_epoch(int epoch, std::int64_t global_step, RunContext& ctx) override {
    ctx.metric(global_step, "occlusion_stage", curriculum_stage(config_, epoch));
    ctx.metric(global_step, "occlusion_probability", occlusion_probability(config_, epoch));
  }

  std::string epoch_label(int epoch) const override {
    return "stage " + std::to_string(curriculum_stage(config_, epoch));
  }

  static int curriculum_stage(const EncoderTrainConfig& c, int epoch) {
    const int n = static_cast<int>(c.curriculum.probabilities.size());
    return std::min(n - 1, epoch / c.curriculum.stage_epochs);
  }
  static double occlusion_probability(const EncoderTrainConfig& c, int epoch) {
    return c.curriculum.probabilities[curriculum_stage(c, epoch)];
  }

  const PairSampler& sampler() const { return sampler_; }

 private:
  const std::vector<PairPlan>& plan_for(int epoch) {
    if (plan_epoch_ != epoch) {
      Rng rng = Rng(config_.seed).split(static_cast<std::uint64_t>(epoch));
      plan_ = sampler_.epoch_plan(config_.pairs_per_object, occlusion_probability(config_, epoch),
                                  rng);
      plan_epoch_ = epoch;
    }
    return plan_;
  }

  EncoderTrainConfig config_;
  PairSampler sampler_;
  int plan_epoch_ = -1;
  std::vector<PairPlan> plan_;
};

}  // namespace

EncoderTrainer::EncoderTrainer(const EncoderTrainConfig& config, std::vector<ObjectModel> objects)
    : config_(config), objects_(std::move(objects)) {
  auto mesh_pairs = std::make_unique<MeshPairs>(config_, objects_);
  sampler_ = &mesh_pairs->sampler();
  source_ = std::move(mesh_pairs);
  nn::set_torch_threads(config_.threads);
  torch::manual_seed(config_.seed);
  model_ = nn::PointNet2Encoder(config_.architecture(), "config.encoder");
  model_->train();
  optimizer_ = std::make_unique<torch::optim::Adam>(
      model_->parameters(),
      torch::optim::AdamOptions(config_.optimizer.lr).weight_decay(config_.optimizer.weight_decay));
}

EncoderTrainer::EncoderTrainer(const EncoderTrainConfig& config, nn::PointNet2Encoder model,
                               std::unique_ptr<PairSource> source)
    : config_(config), source_(std::move(source)), model_(std::move(model)) {
  nn::set_torch_threads(config_.threads);
  optimizer_ = std::make_unique<torch::optim::Adam>(
      model_->parameters(),
      torch::optim::AdamOptions(config_.optimizer.lr).weight_decay(config_.optimizer.weight_decay));
}

EncoderTrainer::~EncoderTrainer() = default;

const PairSampler& EncoderTrainer::sampler() const {
  if (!sampler_) throw std::logic_error("EncoderTrainer::sampler: this trainer has no mesh pairs");
  return *sampler_;
}

std::int64_t EncoderTrainer::steps_per_epoch() const { return source_->steps_per_epoch(); }

int EncoderTrainer::curriculum_stage(int epoch) const {
  return MeshPairs::curriculum_stage(config_, epoch);
}

double EncoderTrainer::occlusion_probability(int epoch) const {
  return MeshPairs::occlusion_probability(config_, epoch);
}

double EncoderTrainer::learning_rate(std::int64_t step) const {
  const std::int64_t total = steps_per_epoch() * config_.epochs;
  const auto warmup = static_cast<std::int64_t>(
      std::llround(config_.optimizer.warmup_epochs * steps_per_epoch()));
  return warmup_cosine_lr(step, total, warmup, config_.optimizer.lr, config_.optimizer.min_lr);
}

double EncoderTrainer::train_step(int epoch, std::int64_t step_in_epoch) {
  last_batch_ = source_->batch(epoch, step_in_epoch);
  const auto n = last_batch_.angle.size(0);

  const double lr = learning_rate(global_step_);
  set_learning_rate(*optimizer_, lr);
  const auto z = model_->forward(torch::cat({last_batch_.clouds1, last_batch_.clouds2}, 0));
  const auto loss = nn::metric_loss(z.slice(0, 0, n), z.slice(0, n, 2 * n), last_batch_.angle);
  const double value = loss.item<double>();
  if (!std::isfinite(value))
    throw RunError("non-finite loss (" + std::to_string(value) + ") at epoch " +
                   std::to_string(epoch) + " step " + std::to_string(step_in_epoch) +
                   "; training stopped, the last good checkpoint is kept");
  optimizer_->zero_grad();
  loss.backward();
  optimizer_->step();
  ++global_step_;
  return value;
}

void EncoderTrainer::save(const std::filesystem::path& path) const {
  json meta = json::object();
  meta["format"] = "reorient.encoder_trainer/1";
  meta["epoch"] = epoch_;
  meta["step_in_epoch"] = step_in_epoch_;
  meta["global_step"] = global_step_;
  meta["config"] = config::to_json(config_);
  meta["encoder"] = config::to_json(config_.architecture());
  save_checkpoint(path, *model_, optimizer_.get(), meta);
}

void EncoderTrainer::resume(const std::filesystem::path& checkpoint) {
  const json meta = load_checkpoint(checkpoint, *model_, optimizer_.get());
  if (meta.value("format", "") != "reorient.encoder_trainer/1")
    throw RunError("checkpoint " + checkpoint.string() + " is not an encoder training checkpoint");
  if (meta["encoder"] != config::to_json(config_.architecture()))
    throw RunError("checkpoint " + checkpoint.string() + " was written for another encoder architecture");
  epoch_ = meta["epoch"].get<int>();
  step_in_epoch_ = meta["step_in_epoch"].get<std::int64_t>();
  global_step_ = meta["global_step"].get<std::int64_t>();
}

bool EncoderTrainer::train(RunContext& ctx, const std::function<void(const EpochEnd&)>& on_epoch_end) {
  const auto ckpt = ctx.artifacts_dir() / "checkpoints" / "latest.pt";
  const std::int64_t spe = steps_per_epoch();
  const std::int64_t total = spe * config_.epochs;
  Stopwatch since_log;
  std::int64_t pairs_since_log = 0;
  model_->train();
  for (; epoch_ < config_.epochs; ++epoch_, step_in_epoch_ = 0) {
    source_->begin_epoch(epoch_, global_step_, ctx);
    const std::string label = source_->epoch_label(epoch_);
    double epoch_loss = 0;
    std::int64_t epoch_steps = 0;
    for (; step_in_epoch_ < spe; ++step_in_epoch_) {
      if (ctx.should_stop()) {
        save(ckpt);
        ctx.artifact("checkpoints/latest.pt");
        ctx.log("stop requested: checkpoint written at epoch " + std::to_string(epoch_) +
                " step " + std::to_string(step_in_epoch_));
        return false;
      }
      const double lr = learning_rate(global_step_);
      const double loss = train_step(epoch_, step_in_epoch_);
      epoch_loss += loss;
      ++epoch_steps;
      pairs_since_log += last_batch_.angle.size(0);
      if (global_step_ % config_.log_every_steps == 0) {
        const double dt = since_log.lap();
        ctx.metric(global_step_, "loss", loss);
        ctx.metric(global_step_, "lr", lr);
        if (dt > 0) ctx.metric(global_step_, "pairs_per_s", pairs_since_log / dt);
        pairs_since_log = 0;
      }
      if (config_.snapshot_every_steps > 0 && global_step_ % config_.snapshot_every_steps == 1) {
        Snapshot s;
        s.kind = Snapshot::Kind::kCloud;
        s.name = "train_pair";
        s.step = global_step_;
        s.mime = "application/x-reorient-cloud";
        s.bytes = snapshot_bytes(last_batch_);
        ctx.snapshot(s);
      }
      if (config_.checkpoint_every_steps > 0 && global_step_ % config_.checkpoint_every_steps == 0) {
        ++step_in_epoch_;
        save(ckpt);
        --step_in_epoch_;
        ctx.artifact("checkpoints/latest.pt");
      }
      char msg[160];
      std::snprintf(msg, sizeof msg, "epoch %d/%d%s%s loss %.4f", epoch_ + 1, config_.epochs,
                    label.empty() ? "" : " ", label.c_str(), loss);
      ctx.progress(static_cast<double>(global_step_) / total, msg);
    }
    const double mean_loss = epoch_steps ? epoch_loss / epoch_steps : NAN;
    ctx.metric(global_step_, "epoch_loss", mean_loss);
    ctx.metric(global_step_, "epoch", epoch_ + 1);
    // Checkpoint the position after this epoch.
    ++epoch_;
    step_in_epoch_ = 0;
    save(ckpt);
    --epoch_;
    ctx.artifact("checkpoints/latest.pt");
    if (on_epoch_end) on_epoch_end({epoch_, global_step_, mean_loss});
  }
  return true;
}

}  // namespace reorient::learn
