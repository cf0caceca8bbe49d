#include "engine/learn/schedule.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/core/numbers.h"

namespace reorient::learn {

double warmup_cosine_lr(std::int64_t step, std::int64_t total, std::int64_t warmup, double base,
                        double min_lr) {
  if (step < 0) step = 0;
  if (warmup > 0 && step < warmup) return base * static_cast<double>(step + 1) / warmup;
  const std::int64_t span = std::max<std::int64_t>(1, total - warmup);
  const double t = std::min(1.0, static_cast<double>(step - warmup) / span);
  return min_lr + 0.5 * (base - min_lr) * (1.0 + std::cos(kPi * t));
}

void set_learning_rate(torch::optim::Optimizer& optimizer, double lr) {
  for (auto& group : optimizer.param_groups()) {
    if (auto* adam = dynamic_cast<torch::optim::AdamOptions*>(&group.options()))
      adam->lr(lr);
    else if (auto* adamw = dynamic_cast<torch::optim::AdamWOptions*>(&group.options()))
      adamw->lr(lr);
    else
      throw std::invalid_argument("set_learning_rate: not an Adam/AdamW parameter group");
  }
}

}  // namespace reorient::learn
