// Siamese metric training of the rotation-aware encoder (paper Sec. 2.1, appendix "Encoder
// Training Details"): pairs of clouds of one object at q1, q2 with controlled relative angles;
// loss (||phi(P1) - phi(P2)|| - geodesic(q1, q2))^2; one encoder for all objects; the occlusion
// curriculum (stage s = epoch / stage_epochs, occlusion probability probabilities[s], applied to
// one randomly chosen side of each pair); Adam with linear warm-up then cosine annealing.
//
// Determinism and resume: epoch e's plan comes from the stream seed.split(e) and pair i of it
// from a stream derived from its index, so the data of any step is a pure function of
// (seed, epoch, step). A checkpoint (model, Adam state, epoch, step) therefore resumes the exact
// schedule: the next loss equals the uninterrupted run's.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/learn/pair_sampler.h"
#include "engine/nn/encoder.h"

namespace reorient::learn {

struct CurriculumConfig {
  int stage_epochs = 10;
  std::vector<double> probabilities = {0.0, 0.3, 0.6, 0.8};

  template <class V>
  void visit(V& v) {
    v("stage_epochs", stage_epochs, "epochs per curriculum stage", Rule().ge(1));
    v("probabilities", probabilities,
      "occlusion probability of each stage (the last stage lasts to the end)",
      Rule().ge(0).le(1).non_empty());
  }
};

struct AdamConfig {
  double lr = 1e-3;
  double weight_decay = 0.0;
  double warmup_epochs = 1.0;
  double min_lr = 1e-5;

  template <class V>
  void visit(V& v) {
    v("lr", lr, "Adam initial (peak) learning rate", Rule().gt(0));
    v("weight_decay", weight_decay, "Adam weight decay (paper: none)", Rule().ge(0));
    v("warmup_epochs", warmup_epochs, "linear warm-up length in epochs (fractional allowed)",
      Rule().ge(0));
    v("min_lr", min_lr, "learning rate at the end of the cosine annealing", Rule().ge(0));
  }
};

struct EncoderTrainConfig {
  Preset preset = Preset::kPaper;  ///< architecture preset, unless `encoder` is given
  std::optional<nn::EncoderConfig> encoder;
  std::vector<std::string> objects = {"peach", "pear", "rubiks_cube", "tuna_can"};
  std::vector<std::string> mesh_paths;  ///< extra real meshes (OBJ) trained alongside
  int epochs = 40;
  int pairs_per_object = 600;
  int angle_bins = 16;
  int batch_size = 32;
  CurriculumConfig curriculum;
  OcclusionConfig occlusion;
  AugmentConfig augment;
  AdamConfig optimizer;
  std::uint64_t seed = 0;
  int threads = 0;
  int log_every_steps = 10;
  int snapshot_every_steps = 100;
  int checkpoint_every_steps = 0;

  template <class V>
  void visit(V& v) {
    v("preset", preset, "encoder architecture preset (ignored when `encoder` is set)");
    v("encoder", encoder, "explicit encoder architecture; null = the preset");
    v("objects", objects, "library objects to train on (one encoder for all)",
      Rule().one_of(object_names()));
    v("mesh_paths", mesh_paths, "real meshes (Wavefront OBJ, e.g. YCB textured.obj) added to the objects",
      Rule().path());
    v("epochs", epochs, "training epochs", Rule().ge(1));
    v("pairs_per_object", pairs_per_object, "pairs per object per epoch", Rule().ge(1));
    v("angle_bins", angle_bins, "relative-angle bins over [0, pi]; pairs are spread evenly",
      Rule().ge(1));
    v("batch_size", batch_size, "pairs per optimiser step (2x clouds per forward)", Rule().ge(1));
    v("curriculum", curriculum, "occlusion curriculum");
    v("occlusion", occlusion, "how a cloud is occluded");
    v("augment", augment, "jitter and shuffling");
    v("optimizer", optimizer, "Adam with warm-up + cosine annealing");
    v("seed", seed, "seed of every random stream of the run");
    v("threads", threads, "torch threads (0 = all cores)", Rule().ge(0));
    v("log_every_steps", log_every_steps, "step metrics every N steps", Rule().ge(1));
    v("snapshot_every_steps", snapshot_every_steps,
      "publish a training pair (both clouds) every N steps; 0 = never", Rule().ge(0));
    v("checkpoint_every_steps", checkpoint_every_steps,
      "extra checkpoints inside an epoch every N steps (0 = at epoch ends only)", Rule().ge(0));
  }
  void validate(const std::string& path) const;

  /// The architecture this config trains.
  nn::EncoderConfig architecture() const;
};

/// Where the training loop's pairs come from: one loop, two data sources (clouds sampled from
/// the objects' meshes under the occlusion curriculum, built by the trainer from its config, and
/// rendered clouds, engine/learn/rendered_pairs.h).
class PairSource {
 public:
  virtual ~PairSource() = default;
  virtual std::int64_t steps_per_epoch() const = 0;
  /// Batch `step` of `epoch`. The trainer asks for an epoch's batches in order (from step 0, or
  /// from where a resumed run stopped).
  virtual PairBatch batch(int epoch, std::int64_t step) = 0;
  /// Called when an epoch starts (the curriculum reports its stage as metrics at global_step).
  virtual void begin_epoch(int epoch, std::int64_t global_step, RunContext& ctx) {}
  /// An epoch's label in progress messages ("stage 2"; empty for none).
  virtual std::string epoch_label(int epoch) const { return {}; }
};

/// The objects of a config: library objects then loaded meshes (warnings go to `warnings`).
std::vector<ObjectModel> load_training_objects(const EncoderTrainConfig& config,
                                               std::vector<std::string>* warnings);

/// What the trainer reports after each epoch (for hooks such as periodic evaluation).
struct EpochEnd {
  int epoch;                 ///< 0-based epoch just finished
  std::int64_t step;         ///< global step after it
  double mean_loss;
};

class EncoderTrainer {
 public:
  /// A new encoder (config.architecture(), initialised from config.seed) on pairs sampled from
  /// `objects` with the config's curriculum, occlusion and augmentation.
  EncoderTrainer(const EncoderTrainConfig& config, std::vector<ObjectModel> objects);
  /// `model` (e.g. a trained encoder to fine-tune) on the pairs of `source`. Of `config` this
  /// reads epochs, batch_size (for the learning-rate schedule only), optimizer, seed, threads and
  /// the logging, snapshot and checkpoint intervals.
  EncoderTrainer(const EncoderTrainConfig& config, nn::PointNet2Encoder model,
                 std::unique_ptr<PairSource> source);
  ~EncoderTrainer();

  /// Continue from a checkpoint written by this trainer (same config).
  void resume(const std::filesystem::path& checkpoint);

  /// Trains until the configured epochs are done or ctx.should_stop(); checkpoints to
  /// ctx.artifacts_dir()/checkpoints/latest.pt at each epoch end and when stopping. Throws
  /// RunError on a non-finite loss (the last good checkpoint stays).
  /// Returns true when all epochs are done.
  bool train(RunContext& ctx, const std::function<void(const EpochEnd&)>& on_epoch_end = {});

  /// One optimiser step on batch `step_in_epoch` of epoch `epoch`; returns the loss.
  double train_step(int epoch, std::int64_t step_in_epoch);

  void save(const std::filesystem::path& path) const;

  nn::PointNet2Encoder& model() { return model_; }
  /// The sampler of the mesh pairs; throws std::logic_error for a trainer built on another source.
  const PairSampler& sampler() const;
  int epoch() const { return epoch_; }
  std::int64_t step_in_epoch() const { return step_in_epoch_; }
  std::int64_t global_step() const { return global_step_; }
  std::int64_t steps_per_epoch() const;
  int curriculum_stage(int epoch) const;
  double occlusion_probability(int epoch) const;
  double learning_rate(std::int64_t global_step) const;

 private:
  EncoderTrainConfig config_;
  std::vector<ObjectModel> objects_;
  std::unique_ptr<PairSource> source_;
  const PairSampler* sampler_ = nullptr;  ///< the mesh pairs' sampler (null for other sources)
  nn::PointNet2Encoder model_{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer_;
  int epoch_ = 0;
  std::int64_t step_in_epoch_ = 0;
  std::int64_t global_step_ = 0;
  PairBatch last_batch_;
};

}  // namespace reorient::learn
