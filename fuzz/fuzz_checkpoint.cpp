// Fuzz target: the checkpoint reader (engine/learn/checkpoint.h) on untrusted files: libtorch's
// archive (a zip of pickles and tensor records), reorient's JSON header, and the load into a
// model and its optimiser. A file it cannot use must end in a RunError that names it; a file it
// loads must leave the model usable (a forward and backward pass, an optimiser step).
// libtorch itself is not instrumented: its crashes show, its silent memory errors do not.
//
// The seed corpus (fuzz/corpus/checkpoint/) is written by this binary:
//   REORIENT_FUZZ_WRITE_SEEDS=fuzz/corpus/checkpoint build/fuzz/fuzz_checkpoint
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>

#include "engine/core/error.h"
#include "engine/learn/checkpoint.h"
#include "fuzz/fuzz_file.h"

namespace {

/// A model with parameters and buffers (BatchNorm's running statistics and counter).
struct TinyImpl : torch::nn::Module {
  TinyImpl() {
    fc = register_module("fc", torch::nn::Linear(4, 3));
    bn = register_module("bn", torch::nn::BatchNorm1d(3));
  }
  torch::Tensor forward(const torch::Tensor& x) { return bn->forward(fc->forward(x)); }
  torch::nn::Linear fc{nullptr};
  torch::nn::BatchNorm1d bn{nullptr};
};
TORCH_MODULE(Tiny);

void write_seeds(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  torch::manual_seed(0);
  Tiny model;
  torch::optim::Adam opt(model->parameters(), torch::optim::AdamOptions(1e-3));
  const torch::Tensor loss = model->forward(torch::randn({5, 4})).pow(2).sum();
  loss.backward();
  opt.step();  // so the optimiser has state to save
  reorient::learn::save_checkpoint(dir / "model_and_adam.pt", *model, &opt,
                                   {{"kind", "fuzz"}, {"iteration", 1}});
  reorient::learn::save_checkpoint(dir / "model_only.pt", *model, nullptr, {{"kind", "fuzz"}});
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  torch::set_num_threads(1);
  if (const char* dir = std::getenv("REORIENT_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = reorient::fuzz::input_file("in.pt", data, size);
  try {
    (void)reorient::learn::read_checkpoint_meta(path);
    Tiny model;
    torch::optim::Adam opt(model->parameters(), torch::optim::AdamOptions(1e-3));
    reorient::learn::load_checkpoint(path, *model, &opt);
    const torch::Tensor loss = model->forward(torch::randn({5, 4})).pow(2).sum();
    loss.backward();
    opt.step();
  } catch (const reorient::RunError&) {
  }
  return 0;
}
