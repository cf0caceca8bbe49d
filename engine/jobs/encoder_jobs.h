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
      Rule().non_empty().path());
    v("objects", objects, "library objects", Rule().one_of(object_names()));
    v("mesh_paths", mesh_paths, "real meshes (OBJ) evaluated too", Rule().path());
    v("occlusion", occlusion, "how clouds are occluded");
    v("augment", augment, "jitter and shuffling");
    settings.visit(v);
    v("threads", threads, "torch threads (0 = all cores)", Rule().ge(0));
    v("in_hand", in_hand, "in-hand pairs: the small-angle resolution the policy needs (states 0 = off)");
  }
  void validate(const std::string& path) const;
};

/// What encoder.finetune trains on: a rendered dataset's clouds (pairs of two samples of one
/// object), or fresh in-hand pairs from the simulator (the policy's comparison, fused in-hand
/// cloud vs goal cloud) with mesh pairs of the encoder's objects mixed in
/// (engine/jobs/in_hand_pair_source.h).
enum class FinetuneSource { kRendered, kInHand };
REORIENT_ENUM_NAMES(FinetuneSource, {FinetuneSource::kRendered, "rendered"},
                    {FinetuneSource::kInHand, "in_hand"})

struct FinetuneInHandConfig {
  std::vector<std::string> objects = {"rubiks_cube"};
  InHandPairsConfig pairs;        ///< states per object and epoch
  VisionConfig vision;            ///< num_points 0 = the encoder's
  int in_hand_per_batch = 16;
  int mesh_per_batch = 16;        ///< mesh pairs of the encoder's objects per step (0 = none)
  double mesh_occlusion = 0.6;    ///< occlusion probability of the mesh pairs
  int eval_states = 512;          ///< held-out in-hand states per object (before/after)

  FinetuneInHandConfig() { pairs.states = 256; }

  template <class V>
  void visit(V& v) {
    v("objects", objects, "library objects held by the hand", Rule().one_of(object_names()));
    pairs.visit(v);
    v("vision", vision, "cameras and sensor (num_points 0 = the encoder's)");
    v("in_hand_per_batch", in_hand_per_batch, "in-hand pairs per optimiser step", Rule().ge(1));
    v("mesh_per_batch", mesh_per_batch,
      "mesh pairs of the encoder's objects per step, against forgetting (0 = none)", Rule().ge(0));
    v("mesh_occlusion", mesh_occlusion, "occlusion probability of the mesh pairs",
      Rule().ge(0).le(1));
    v("eval_states", eval_states, "held-out in-hand states per object for before/after",
      Rule().ge(8));
  }
};

struct EncoderFinetuneConfig {
  std::string checkpoint;
  FinetuneSource source = FinetuneSource::kRendered;
  std::string dataset;
  FinetuneInHandConfig in_hand;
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
      Rule().non_empty().path());
    v("source", source, "\"rendered\" (a dataset.render file) or \"in_hand\" (simulated pairs)");
    v("dataset", dataset, "source rendered: rendered_clouds.bin written by dataset.render",
      Rule().path());
    v("in_hand", in_hand, "source in_hand: the pairs, mixed mesh pairs and held-out states");
    v("epochs", epochs, "epochs over the training pairs", Rule().ge(1));
    v("pairs_per_epoch", pairs_per_epoch, "source rendered: pairs of the same object per epoch",
      Rule().ge(1));
    v("batch_pairs", batch_pairs, "source rendered: pairs per optimiser step", Rule().ge(1));
    v("lr", lr, "Adam learning rate (no weight decay)", Rule().gt(0));
    v("warmup_steps", warmup_steps, "linear warm-up steps before cosine annealing", Rule().ge(0));
    v("holdout_fraction", holdout_fraction, "samples per object held out for evaluation",
      Rule().gt(0).lt(1));
    v("eval_pairs", eval_pairs, "held-out pairs of the before/after evaluation", Rule().ge(4));
    v("seed", seed, "random seed");
    v("threads", threads, "torch threads (0 = all cores)", Rule().ge(0));
  }
  void validate(const std::string& path) const;
};

void run_encoder_train(const EncoderTrainJobConfig& config, RunContext& ctx);
void run_encoder_eval(const EncoderEvalJobConfig& config, RunContext& ctx);

void run_encoder_finetune(const EncoderFinetuneConfig& config, RunContext& ctx);

void register_encoder_kinds(JobRegistry* registry);

}  // namespace reorient
