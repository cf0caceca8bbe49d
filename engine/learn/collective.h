// Data parallelism over PyTorch's c10d: the ranks of one training run, each a process with its
// own environments, agree on one model by summing tensors across ranks (ProcessGroupGloo on CPU,
// a TCPStore rendezvous hosted by rank 0). We write no collective of our own: this is a thin,
// typed front of libtorch's.
//
// Why these operations and no others: data-parallel PPO (RSL-RL's multi-GPU runner) needs the
// ranks to start from rank 0's parameters (broadcast), to step on the mean of their gradients
// (one all-reduce per mini-batch), and to agree on whatever steers the update from data: the
// observation normalisers' batch moments, the advantage normalisation, the KL of the adaptive
// learning rate, a stop request. Every one of those is a sum.
//
// Who a process is comes from the launcher's variables: torchrun's RANK, WORLD_SIZE,
// MASTER_ADDR, MASTER_PORT (`reorient run --nproc N` sets them for its children), else Slurm's
// SLURM_PROCID / SLURM_NTASKS under srun (master: MASTER_ADDR, else SLURM_LAUNCH_NODE_IPADDR;
// port: MASTER_PORT, else 20000 + SLURM_JOB_ID % 10000). None set: one rank, no process group.
// A dead peer makes the next operation throw (Gloo reports the reset connection within
// milliseconds); a silent one after `timeout_s` (REORIENT_DIST_TIMEOUT_S, default 600 s: a rank
// may wait out rank 0's periodic evaluation).
//
// Example:
//   auto c = learn::Collective::connect(learn::RankInfo::from_environment());
//   torch::Tensor g = torch::ones({4});
//   c->all_reduce_sum(g);                 // every rank now holds world * 1
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

namespace reorient::learn {

struct RankInfo {
  int rank = 0;
  int world = 1;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  double timeout_s = 600;

  /// From the launcher's variables (header); RunError naming the variable when one is malformed,
  /// a rank outside [0, world) or a distributed run without a master address.
  static RankInfo from_environment();
  bool distributed() const { return world > 1; }
  std::string describe() const;  ///< "rank 1 of 2 (127.0.0.1:29500)"
};

class Collective {
 public:
  /// world 1: every operation is the identity (no process group). Otherwise rendezvous at
  /// master_addr:master_port (rank 0 hosts the store) and builds the Gloo group; RunError
  /// naming the address when the peers do not all arrive within timeout_s.
  static std::shared_ptr<Collective> connect(const RankInfo& info);
  ~Collective();

  int rank() const { return info_.rank; }
  int world() const { return info_.world; }
  bool is_root() const { return info_.rank == 0; }
  const RankInfo& info() const { return info_; }

  /// In place: every rank ends with the sum over ranks (a contiguous CPU tensor).
  void all_reduce_sum(torch::Tensor& t);
  /// In place: every rank ends with `root`'s values.
  void broadcast(torch::Tensor& t, int root = 0);
  /// The tensors (any shapes, one dtype) replaced by their mean over ranks, in one all-reduce
  /// of a flat buffer. Undefined tensors (a parameter without a gradient) are skipped.
  void average(const std::vector<torch::Tensor>& tensors);
  /// The tensors overwritten by rank 0's, in one broadcast.
  void broadcast_from_root(const std::vector<torch::Tensor>& tensors);
  /// True on every rank when `flag` is true on any.
  bool any(bool flag);

 private:
  explicit Collective(RankInfo info);
  struct Group;
  RankInfo info_;
  std::unique_ptr<Group> group_;
};

/// The collective of this process, set once by `reorient run` when launched as a rank (null in
/// an ordinary, single-process run).
std::shared_ptr<Collective> process_collective();
void set_process_collective(std::shared_ptr<Collective> c);

}  // namespace reorient::learn
