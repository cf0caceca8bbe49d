#include "engine/core/isa.h"

#include <atomic>
#include <cstdlib>
#include <stdexcept>

namespace reorient {
namespace {

bool cpu_runs(Isa isa) {
  __builtin_cpu_init();
  switch (isa) {
    case Isa::kBaseline: return true;
    case Isa::kAvx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case Isa::kAvx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
             cpu_runs(Isa::kAvx2);
  }
  return false;
}

Isa initial_isa() {
  const char* env = std::getenv("REORIENT_ISA");
  if (env == nullptr || *env == '\0') return detected_isa();
  const Isa wanted = parse_isa(env);  // an unknown name fails loudly, not silently
  if (!cpu_runs(wanted))
    throw std::invalid_argument(
        std::string("REORIENT_ISA=") + env +
        ": this CPU cannot run it (best available: " + isa_name(detected_isa()) + ")");
  return wanted;
}

std::atomic<int>& active() {
  static std::atomic<int> isa{static_cast<int>(initial_isa())};
  return isa;
}

}  // namespace

const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::kBaseline: return "baseline";
    case Isa::kAvx2: return "avx2";
    case Isa::kAvx512: return "avx512";
  }
  return "unknown";
}

Isa parse_isa(const std::string& name) {
  for (Isa isa : {Isa::kBaseline, Isa::kAvx2, Isa::kAvx512})
    if (name == isa_name(isa)) return isa;
  throw std::invalid_argument("unknown instruction set '" + name +
                              "': expected one of baseline, avx2, avx512");
}

Isa detected_isa() {
  static const Isa best = cpu_runs(Isa::kAvx512) ? Isa::kAvx512
                          : cpu_runs(Isa::kAvx2) ? Isa::kAvx2
                                                 : Isa::kBaseline;
  return best;
}

std::vector<Isa> available_isas() {
  std::vector<Isa> out;
  for (Isa isa : {Isa::kBaseline, Isa::kAvx2, Isa::kAvx512})
    if (cpu_runs(isa)) out.push_back(isa);
  return out;
}

Isa active_isa() { return static_cast<Isa>(active().load(std::memory_order_relaxed)); }

void force_isa(Isa isa) {
  if (!cpu_runs(isa))
    throw std::invalid_argument(std::string("force_isa: this CPU cannot run ") + isa_name(isa) +
                                " (best available: " + isa_name(detected_isa()) + ")");
  active().store(static_cast<int>(isa), std::memory_order_relaxed);
}

}  // namespace reorient
