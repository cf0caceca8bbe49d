// Checkpoints of torch modules + optimiser + a JSON header, written atomically (temp file,
// fsync, rename): a checkpoint is never half-written. And the PyTorch-interop export.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <string>

#include "engine/core/config.h"
#include "engine/nn/encoder.h"

namespace reorient::learn {

/// Saves module parameters and buffers, the optimiser state (may be null) and `meta` (JSON).
void save_checkpoint(const std::filesystem::path& path, const torch::nn::Module& module,
                     const torch::optim::Optimizer* optimizer, const json& meta);

/// The JSON header of a checkpoint without loading its tensors. Throws RunError naming the file.
json read_checkpoint_meta(const std::filesystem::path& path);

/// Loads what save_checkpoint wrote into `module` (and `optimizer` when non-null) and returns
/// the meta JSON. Throws RunError naming the file when it is missing, corrupt or does not match
/// the module's parameters, and when it has no optimiser state for `optimizer` -- unless
/// `optimizer_loaded` is given: then a checkpoint saved without one (a weights-only best
/// checkpoint) leaves the optimiser as it is and sets *optimizer_loaded = false.
json load_checkpoint(const std::filesystem::path& path, torch::nn::Module& module,
                     torch::optim::Optimizer* optimizer, bool* optimizer_loaded = nullptr);

/// An encoder saved by encoder.train / encoder.finetune (a checkpoint whose header holds the
/// "encoder" architecture), built and loaded. Throws RunError naming the file otherwise.
nn::PointNet2Encoder load_encoder(const std::filesystem::path& path);

/// The module's state_dict (parameters and buffers by dotted name, as PyTorch names them) as a
/// pickled dict of tensors (torch::pickle_save): `torch.load(path)` in Python returns it, and
/// `model.load_state_dict(...)` of a PyTorch model with the same names loads it.
void export_state_dict(const std::filesystem::path& path, const torch::nn::Module& module);

}  // namespace reorient::learn
