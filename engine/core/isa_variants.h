// Internal: compiles one kernel body for each path of isa.h and picks the active one per call.
//
//   REORIENT_ISA_VARIANTS(void, scale, (float* x, int n), (x, n), scale_body<float, W>)
// defines scale_baseline, scale_avx2 and scale_avx512, three copies of scale_body(x, n) built
// for the x86-64 baseline, AVX2 + FMA and AVX-512, where W is the path's vector width in bytes
// (16, 32, 64); REORIENT_ISA_CALL(scale, (x, n)) calls the active one. The body is an
// always_inline template without a target of its own, so each copy is compiled for its
// instruction set, and its vectors (Vec<T, W>) are the path's native registers: a GCC vector
// wider than the hardware's is split into pieces, often through memory.
#pragma once

#include <cstring>

#include "engine/core/isa.h"

namespace reorient::simd {

/// A GCC vector of W bytes of T, and unaligned loads and stores of it.
template <typename T, int W>
struct Vec {
  typedef T type __attribute__((vector_size(W)));
  static constexpr int kLanes = W / static_cast<int>(sizeof(T));
};
template <typename V, typename T>
[[gnu::always_inline]] inline V vload(const T* p) {
  V v;
  std::memcpy(&v, p, sizeof(V));
  return v;
}
template <typename V, typename T>
[[gnu::always_inline]] inline void vstore(T* p, const V& v) {
  std::memcpy(p, &v, sizeof(V));
}

}  // namespace reorient::simd

#define REORIENT_TARGET_AVX2 __attribute__((target("avx2,fma")))
#define REORIENT_TARGET_AVX512 \
  __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,avx2,fma")))

// The body names the vector width W, which each copy defines.
#define REORIENT_ISA_VARIANTS(ret, name, params, args, ...) \
  static ret name##_baseline params {                       \
    constexpr int W = 16;                                   \
    return __VA_ARGS__ args;                                \
  }                                                         \
  REORIENT_TARGET_AVX2 static ret name##_avx2 params {      \
    constexpr int W = 32;                                   \
    return __VA_ARGS__ args;                                \
  }                                                         \
  REORIENT_TARGET_AVX512 static ret name##_avx512 params {  \
    constexpr int W = 64;                                   \
    return __VA_ARGS__ args;                                \
  }

#define REORIENT_ISA_CALL(name, args)                         \
  switch (::reorient::active_isa()) {                         \
    case ::reorient::Isa::kAvx512: return name##_avx512 args; \
    case ::reorient::Isa::kAvx2: return name##_avx2 args;     \
    case ::reorient::Isa::kBaseline: break;                   \
  }                                                           \
  return name##_baseline args
