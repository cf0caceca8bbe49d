// Allocator tuning for training processes.
//
// glibc malloc serves large blocks with mmap and returns freed memory to the OS (trim), so a
// training step that frees and re-allocates the same activation tensors every iteration faults
// every page back in. On this class of VM a page fault costs ~10 us: measured with the small
// encoder preset, one step of 32 pairs took ~90 000 minor faults with stock malloc and ~1 500
// after this call (bench: `reorient bench encoder`). Keeping freed memory in the process costs
// nothing here: a job's peak footprint is reached in its first step anyway.
#pragma once

namespace reorient {

/// Serve every allocation from the heap (no mmap), never trim it, and grow it in 64 MiB steps.
/// Call once at process start, before threads allocate. Idempotent. Returns false if glibc
/// refused a setting (the process then runs with stock behaviour).
bool tune_allocator_for_training();

}  // namespace reorient
