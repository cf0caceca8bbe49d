// The instruction set the hand-written CPU kernels run with, chosen once at start-up from CPUID.
//
// The build targets the x86-64 baseline (never -march=native: CI and the next machine may lack
// AVX-512), so the hot kernels (engine/nn/cloud_kernels.h, the point sensor's projection) are
// compiled three times, for the baseline, AVX2 + FMA and AVX-512 (isa_variants.h), and the
// active path is picked per call. The choice is
// the best the CPU offers unless REORIENT_ISA (baseline | avx2 | avx512) names a lower one, e.g.
// to check on an AVX-512 machine what a machine without it computes; tests force each
// available path with force_isa().
//
// Example:
//   reorient::active_isa();                 // Isa::kAvx512 on this machine
//   reorient::force_isa(Isa::kAvx2);         // throws for a path the CPU cannot run
#pragma once

#include <string>
#include <vector>

namespace reorient {

enum class Isa { kBaseline = 0, kAvx2 = 1, kAvx512 = 2 };

const char* isa_name(Isa isa);
/// "baseline" | "avx2" | "avx512" -> the Isa; throws std::invalid_argument naming the valid ones.
Isa parse_isa(const std::string& name);

/// The best path this CPU can run (CPUID).
Isa detected_isa();
/// Every path this CPU can run, lowest first.
std::vector<Isa> available_isas();
/// The path the kernels use now: REORIENT_ISA when set (read once), else detected_isa().
Isa active_isa();
/// Makes the kernels use `isa` from now on (all threads). Throws std::invalid_argument for one
/// the CPU cannot run.
void force_isa(Isa isa);

}  // namespace reorient
