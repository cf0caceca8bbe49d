// Job kinds of the encoder: `encoder.train` (metric training + final evaluation),
// `encoder.eval` (evaluation of a checkpoint) and `encoder.finetune` (an encoder checkpoint
// trained further on pairs of rendered clouds of the same object, engine/learn/rendered_pairs.h:
// the same loop as encoder.train, with Adam, linear warm-up + cosine to 0; the Pearson
// correlation of latent distance vs geodesic angle on held-out rendered pairs before and after).
#pragma once

#include "engine/eval/encoder_eval.h"
#include "engine/learn/encoder_trainer.h"
#include "engine/scene/in_hand_pairs.h"

namespace reorient {

class JobRegistry;

struct TrainEvalConfig {
  eval::EncoderEvalSettings final_eval;
  int every_epochs = 5;
  int quick_pairs_per_object = 48;
  bool compare_untrained = true;

  template <class V>
  void visit(V& v) {
    final_eval.visit(v);
    v("every_epochs", every_epochs, "quick evaluation every N epochs (0 = only at the end)",
      Rule().ge(0));
    v("quick_pairs_per_object", quick_pairs_per_object,
      "pairs per object and level of the quick evaluations", Rule().ge(2));
    v("compare_untrained", compare_untrained,
      "also evaluate the untrained encoder (same seed) for reference");
  }
};

struct EncoderTrainJobConfig {
  learn::EncoderTrainConfig train;
  TrainEvalConfig eval;

  template <class V>
  void visit(V& v) {
    train.visit(v);
    v("eval", eval, "evaluation during and after training");
  }
  void validate(const std::string& path) const { train.validate(path); }
};

/// encoder.eval's in-hand pairs (engine/scene/in_hand_pairs.h): the policy's real comparison,
/// partial fused cloud in the hand vs full goal cloud, and the small-angle resolution on it.
struct InHandEvalConfig {
  std::vector<std::string> objects = {"rubiks_cube"};
  InHandPairsConfig pairs;
  VisionConfig vision;

  template <class V>
  void visit(V& v) {
    v("objects", objects, "library objects held by the hand", Rule().one_of(object_names()));
    pairs.visit(v);
    v("vision", vision, "cameras and sensor (num_points 0 = the encoder's)");
  }
};

struct EncoderEvalJobConfig {
  std::string checkpoint;
  std::vector<std::string> objects = {"peach", "pear", "rubiks_cube", "tuna_can"};
  std::vector<std::string> mesh_paths;
  learn::OcclusionConfig occlusion;
  learn::AugmentConfig augment;
  eval::EncoderEvalSettings settings;
  int threads = 0;
  InHandEvalConfig in_hand;

  template <class V>
  void visit(V& v) {
    v("checkpoint", checkpoint, "encoder checkpoint (.pt written by encoder.train)",
      Rule().non_empty());
    v("objects", objects, "library objects", Rule().one_of(object_names()));
    v("mesh_paths", mesh_paths, "real meshes (OBJ) evaluated too");
    v("occlusion", occlusion, "how clouds are occluded");
    v("augment", augment, "jitter and shuffling");
    settings.visit(v);
    v("threads", threads, "torch threads (0 = all cores)", Rule().ge(0));
    v("in_hand", in_hand, "in-hand pairs: the small-angle resolution the policy needs (states 0 = off)");
  }
  void validate(const std::string& path) const;
};

struct EncoderFinetuneConfig {
  std::string checkpoint;
  std::string dataset;
  int epochs = 4;
  int pairs_per_epoch = 256;
  int batch_pairs = 8;
  double lr = 1e-3;
  int warmup_steps = 4;
  double holdout_fraction = 0.25;
  int eval_pairs = 128;
  std::uint64_t seed = 0;
  int threads = 0;

  template <class V>
  void visit(V& v) {
    v("checkpoint", checkpoint, "encoder checkpoint (.pt written by encoder.train)",
      Rule().non_empty());
    v("dataset", dataset, "rendered_clouds.bin written by dataset.render", Rule().non_empty());
    v("epochs", epochs, "epochs over the training pairs", Rule().ge(1));
    v("pairs_per_epoch", pairs_per_epoch, "pairs of the same object per epoch", Rule().ge(1));
    v("batch_pairs", batch_pairs, "pairs per optimiser step", Rule().ge(1));
    v("lr", lr, "Adam learning rate (no weight decay)", Rule().gt(0));
    v("warmup_steps", warmup_steps, "linear warm-up steps before cosine annealing", Rule().ge(0));
    v("holdout_fraction", holdout_fraction, "samples per object held out for evaluation",
      Rule().gt(0).lt(1));
    v("eval_pairs", eval_pairs, "held-out pairs of the before/after evaluation", Rule().ge(4));
    v("seed", seed, "random seed");
    v("threads", threads, "torch threads (0 = all cores)", Rule().ge(0));
  }
};

void run_encoder_train(const EncoderTrainJobConfig& config, RunContext& ctx);
void run_encoder_eval(const EncoderEvalJobConfig& config, RunContext& ctx);

void run_encoder_finetune(const EncoderFinetuneConfig& config, RunContext& ctx);

void register_encoder_kinds(JobRegistry* registry);

}  // namespace reorient
