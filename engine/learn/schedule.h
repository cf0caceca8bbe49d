// Learning-rate schedules, as pure functions of the global step (so a resumed run continues the
// exact schedule from its step counter).
#pragma once

#include <cstdint>

namespace torch::optim {
class Optimizer;
}

namespace reorient::learn {

/// Linear warm-up over the first `warmup` steps (step s gets base * (s + 1) / warmup, so the
/// first step already learns), then cosine annealing from base down to min_lr at step == total.
/// Steps past `total` stay at min_lr.
double warmup_cosine_lr(std::int64_t step, std::int64_t total, std::int64_t warmup, double base,
                        double min_lr);

/// Sets the learning rate of every parameter group of an Adam or AdamW optimiser (the ones this
/// project uses); throws std::invalid_argument for another optimiser.
void set_learning_rate(torch::optim::Optimizer& optimizer, double lr);

}  // namespace reorient::learn
