// Internal: the per-device kernel table behind pointnet2_ops.h. The public functions validate
// their arguments, allocate the outputs and call pointnet2_ops(device), which picks the table of
// the input's device:
//  * CPU: pointnet2_ops_cpu.cpp (always built).
//  * CUDA: selected only when reorient is built with REORIENT_WITH_CUDA *and* a CUDA libtorch, in
//    which case pointnet2_ops_cuda.cu must provide cuda_pointnet2_kernels(). This checkout builds
//    against the CPU-only Debian libtorch, so there is no such file and a CUDA tensor is rejected
//    by a TORCH_CHECK telling the caller how to proceed.
// Kernels receive contiguous tensors of one floating dtype that have already been checked.
#pragma once

#include <torch/torch.h>

namespace reorient::nn::detail {

struct Pointnet2Kernels {
  /// xyz (B, N, 3); start (B) int64 in [0, N); out (B, M) int64, M <= N.
  void (*farthest_point_sample)(const at::Tensor& xyz, const at::Tensor& start, at::Tensor& out);
  /// xyz (B, N, 3); centres (B, M, 3) of the same dtype; radius > 0; out (B, M, K) int64.
  void (*ball_query)(const at::Tensor& xyz, const at::Tensor& centres, double radius,
                     at::Tensor& out);
};

/// The CPU kernels (pointnet2_ops_cpu.cpp).
const Pointnet2Kernels& cpu_pointnet2_kernels();

#ifdef REORIENT_WITH_CUDA
/// The CUDA kernels (pointnet2_ops_cuda.cu), compiled only with REORIENT_WITH_CUDA.
const Pointnet2Kernels& cuda_pointnet2_kernels();
#endif

/// The kernels for tensors on `device`; throws c10::Error for a device without kernels.
const Pointnet2Kernels& pointnet2_ops(const c10::Device& device);

}  // namespace reorient::nn::detail
