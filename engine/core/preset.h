// The one meaning of "preset" in every config: the scale of an experiment. `small` fits the
// 2-core development machine in minutes to an hour; `paper` is the paper's settings (a GPU-sized
// machine). A `preset` field supplies the defaults of the sub-config it governs (the encoder's
// architecture, PPO's networks and schedule); keys given explicitly override them.
#pragma once

#include "engine/core/config.h"

namespace reorient {

enum class Preset { kPaper, kSmall };
REORIENT_ENUM_NAMES(Preset, {Preset::kPaper, "paper"}, {Preset::kSmall, "small"})

}  // namespace reorient
