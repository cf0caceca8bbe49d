#include "engine/learn/collective.h"

#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <chrono>
#include <cstdlib>
#include <mutex>
#include <utility>

#include "engine/core/error.h"

namespace reorient::learn {
namespace {

const char* env(const char* name) {
  const char* v = std::getenv(name);
  return v && *v ? v : nullptr;
}

long long env_integer(const char* name, long long lo, long long hi) {
  const char* v = env(name);
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v, &end, 10);
  if (errno != 0 || end == v || *end != '\0' || x < lo || x > hi)
    throw RunError(std::string("environment variable ") + name + "=\"" + v +
                   "\": expected an integer in [" + std::to_string(lo) + ", " +
                   std::to_string(hi) + "]");
  return x;
}

std::chrono::milliseconds millis(double s) {
  return std::chrono::milliseconds(static_cast<long long>(s * 1000));
}

}  // namespace

RankInfo RankInfo::from_environment() {
  RankInfo r;
  if (env("REORIENT_DIST_TIMEOUT_S"))
    r.timeout_s = static_cast<double>(env_integer("REORIENT_DIST_TIMEOUT_S", 1, 86400));
  if (env("RANK") || env("WORLD_SIZE")) {
    if (!env("RANK") || !env("WORLD_SIZE"))
      throw RunError("environment: RANK and WORLD_SIZE go together (torchrun's variables)");
    r.world = static_cast<int>(env_integer("WORLD_SIZE", 1, 4096));
    r.rank = static_cast<int>(env_integer("RANK", 0, r.world - 1));
  } else if (env("SLURM_PROCID") && env("SLURM_NTASKS")) {
    r.world = static_cast<int>(env_integer("SLURM_NTASKS", 1, 4096));
    r.rank = static_cast<int>(env_integer("SLURM_PROCID", 0, r.world - 1));
  } else {
    return r;
  }
  if (!r.distributed()) return r;
  if (env("MASTER_ADDR")) r.master_addr = env("MASTER_ADDR");
  else if (env("SLURM_LAUNCH_NODE_IPADDR")) r.master_addr = env("SLURM_LAUNCH_NODE_IPADDR");
  else
    throw RunError("environment: a distributed run (WORLD_SIZE " + std::to_string(r.world) +
                   ") needs MASTER_ADDR, the host of rank 0");
  if (env("MASTER_PORT")) r.master_port = static_cast<int>(env_integer("MASTER_PORT", 1, 65535));
  else if (env("SLURM_JOB_ID"))
    r.master_port = static_cast<int>(20000 + env_integer("SLURM_JOB_ID", 0, 1LL << 40) % 10000);
  return r;
}

std::string RankInfo::describe() const {
  return "rank " + std::to_string(rank) + " of " + std::to_string(world) + " (" + master_addr +
         ":" + std::to_string(master_port) + ")";
}

struct Collective::Group {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
  std::mutex mutex;  // one collective at a time from this process
};

Collective::Collective(RankInfo info) : info_(std::move(info)) {}
Collective::~Collective() = default;

std::shared_ptr<Collective> Collective::connect(const RankInfo& info) {
  if (info.world < 1 || info.rank < 0 || info.rank >= info.world)
    throw RunError("collective: rank " + std::to_string(info.rank) + " outside a world of " +
                   std::to_string(info.world));
  std::shared_ptr<Collective> c(new Collective(info));
  if (!info.distributed()) return c;
  auto g = std::make_unique<Group>();
  try {
    c10d::TCPStoreOptions o;
    o.port = static_cast<std::uint16_t>(info.master_port);
    o.isServer = info.rank == 0;
    o.numWorkers = static_cast<std::size_t>(info.world);
    o.waitWorkers = true;
    o.timeout = millis(info.timeout_s);
    auto tcp = c10::make_intrusive<c10d::TCPStore>(info.master_addr, o);
    g->store = c10::make_intrusive<c10d::PrefixStore>("reorient", tcp);
    auto opts = c10d::ProcessGroupGloo::Options::create(millis(info.timeout_s));
    const char* ifname = env("GLOO_SOCKET_IFNAME");
    const bool loopback = info.master_addr == "127.0.0.1" || info.master_addr == "localhost";
    opts->devices.push_back(
        ifname     ? c10d::ProcessGroupGloo::createDeviceForInterface(ifname)
        : loopback ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                   : c10d::ProcessGroupGloo::createDefaultDevice());
    opts->threads = 1;
    g->pg = c10::make_intrusive<c10d::ProcessGroupGloo>(g->store, info.rank, info.world, opts);
  } catch (const std::exception& e) {
    throw RunError("collective: " + info.describe() + " could not join its peers: " + e.what());
  }
  c->group_ = std::move(g);
  return c;
}

void Collective::all_reduce_sum(torch::Tensor& t) {
  if (!group_) return;
  REORIENT_CHECK(t.is_contiguous(), "all_reduce_sum needs a contiguous tensor");
  std::lock_guard<std::mutex> lock(group_->mutex);
  std::vector<at::Tensor> v{t};
  try {
    group_->pg->allreduce(v)->wait();
  } catch (const std::exception& e) {
    throw RunError("collective: all-reduce failed at " + info_.describe() +
                   " (a peer died or timed out): " + e.what());
  }
}

void Collective::broadcast(torch::Tensor& t, int root) {
  if (!group_) return;
  REORIENT_CHECK(t.is_contiguous(), "broadcast needs a contiguous tensor");
  std::lock_guard<std::mutex> lock(group_->mutex);
  std::vector<at::Tensor> v{t};
  c10d::BroadcastOptions o;
  o.rootRank = root;
  try {
    group_->pg->broadcast(v, o)->wait();
  } catch (const std::exception& e) {
    throw RunError("collective: broadcast failed at " + info_.describe() +
                   " (a peer died or timed out): " + e.what());
  }
}

namespace {
std::vector<torch::Tensor> defined(const std::vector<torch::Tensor>& ts) {
  std::vector<torch::Tensor> out;
  for (const auto& t : ts)
    if (t.defined()) out.push_back(t);
  return out;
}
torch::Tensor flatten(const std::vector<torch::Tensor>& ts) {
  std::vector<torch::Tensor> flat;
  for (const auto& t : ts) flat.push_back(t.detach().reshape({-1}));
  return torch::cat(flat).contiguous();
}
void scatter_back(const torch::Tensor& flat, const std::vector<torch::Tensor>& ts) {
  torch::NoGradGuard no_grad;
  std::int64_t at = 0;
  for (const auto& t : ts) {
    const std::int64_t n = t.numel();
    t.copy_(flat.narrow(0, at, n).view(t.sizes()));
    at += n;
  }
}
}  // namespace

void Collective::average(const std::vector<torch::Tensor>& tensors) {
  if (!group_) return;
  const auto ts = defined(tensors);
  if (ts.empty()) return;
  torch::Tensor flat = flatten(ts);
  all_reduce_sum(flat);
  flat.div_(static_cast<double>(world()));
  scatter_back(flat, ts);
}

void Collective::broadcast_from_root(const std::vector<torch::Tensor>& tensors) {
  if (!group_) return;
  const auto ts = defined(tensors);
  if (ts.empty()) return;
  torch::Tensor flat = flatten(ts);
  broadcast(flat, 0);
  scatter_back(flat, ts);
}

bool Collective::any(bool flag) {
  if (!group_) return flag;
  torch::Tensor t = torch::full({1}, flag ? 1.0f : 0.0f);
  all_reduce_sum(t);
  return t.item<float>() > 0.5f;
}

namespace {
std::shared_ptr<Collective>& process_slot() {
  static std::shared_ptr<Collective> c;
  return c;
}
}  // namespace

std::shared_ptr<Collective> process_collective() { return process_slot(); }
void set_process_collective(std::shared_ptr<Collective> c) { process_slot() = std::move(c); }

}  // namespace reorient::learn
