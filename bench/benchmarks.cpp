#include "bench/benchmarks.h"

#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <stdexcept>

namespace reorient::bench {

const std::vector<Benchmark>& all() {
  static const std::vector<Benchmark> list = {
      {"blas",
       "reorient bench blas [--sizes 256,512,1024]\n"
       "  sgemm through libtorch (torch::mm, float32): GFLOP/s per matrix size and thread count.\n"
       "  The machine's measured sgemm rate is the roofline other benchmarks compare against.",
       bench_blas},
      {"sample",
       "reorient bench sample [--points 1024]\n"
       "  area-weighted coloured surface sampling: clouds/s and points/s for every procedural\n"
       "  object (this is what each training pair costs on the data side).",
       bench_sample},
      {"encoder",
       "reorient bench encoder [--presets small,paper] [--batches 1,16,64,...] [--seconds 1]\n"
       "                      [--modes train,infer] [--repeats 3] [--baselines linear,conv]\n"
       "                      [--no-baseline]\n"
       "  PointNet++ encoder training and inference clouds/s per preset and batch size (inference\n"
       "  through the engine and, beside it, the composed ATen path), the achieved GFLOP/s (counted\n"
       "  in the reference's order) against the roofline (the better of OpenBLAS sgemm and oneDNN\n"
       "  on every core), and the pure-PyTorch baselines (bench/encoder_baseline.py: linear rows,\n"
       "  conv = 1x1 Conv2d on channels-last tensors through oneDNN) with tuned malloc, timed in\n"
       "  turn for --repeats rounds, each keeping its fastest; speedups against the best baseline.\n"
       "  REORIENT_STOCK_MALLOC=1 runs the C++ side with stock malloc; REORIENT_ISA=avx2|baseline\n"
       "  runs the hand-written kernels on a lower instruction set.\n",
       bench_encoder},
      {"tsne", "reorient bench tsne [--n 5000] [--dims 128]: t-SNE seconds, KL", bench_tsne},
      {"render", "reorient bench render [--envs 1,16,64,256] [--seconds 1] [--points 1024] [--objects a,b (default: all)]\n                     [--lod M (sensor level of detail, m; default 5e-4, 0 = full meshes)]\n                     [--scene primitives|hand (objects held by the simulated hand; adds the\n                      physics cost of a policy step and the render/physics ratio)]\n  fused clouds/s (3 RGB-D cameras 128x128 per env), draw/read-back/unproject/resample split", bench_render},
      {"vision",
       "reorient bench vision [--envs 1,16,64,128] [--sensors points,render] [--seconds 3]\n"
       "                      [--threads 2] [--encoder models/encoder_small/encoder.pt]\n"
       "  env steps/s of the paper's policy (physics + vision observation + frozen encoder +\n"
       "  policy), split per part, per sensor and env count; the teacher layout's in the same run",
       bench_vision},
      {"sim",
       "reorient bench sim [--envs 1,8,64] [--threads 1,2] [--seconds 2] [--object rubiks_cube]\n"
       "                  [--solver-iterations N (default: the task's, 20)]\n"
       "  Bullet Shadow Hand task under random actions: policy steps/s (and per core), physics\n"
       "  steps/s, us per policy step in collision / solver / observation / other.",
       bench_sim},
      {"train",
       "reorient bench train [--threads 1,2:1,2] [--ranks 1] [--iterations 8] [--warmup 2]\n"
       "                     [--envs 128]\n"
       "  env steps/s of the small teacher's whole PPO loop (collection + update) per thread\n"
       "  layout E:T (E env-pool threads, T torch threads; \"2\" = 2:2), with the time split\n"
       "  into collection and update, against the first layout in the same run; --ranks 1,2\n"
       "  also runs each layout as R data-parallel processes (c10d Gloo, --envs envs each).",
       bench_train},
      {"student",
       "reorient bench student [--presets small,paper] [--batch 256] [--envs 64] [--seconds 2]\n"
       "  the distilled student's cost: samples/s of a DAgger update (forward + backward + Adam on\n"
       "  a mini-batch of fused clouds) and clouds/s of acting (no grad, one per env), per preset,\n"
       "  against the small frozen encoder's inference per cloud in the same run",
       bench_student},
      {"estimator",
       "reorient bench estimator [--objects rubiks_cube,peach,pear,tuna_can]\n"
       "                         [--refinements point_to_plane,gicp] [--envs 8] [--steps 120]\n"
       "                         [--global-every 10] [--threads 1] [--sensor points|render]\n"
       "                         [--checkpoint models/policy_teacher_small/policy_best.pt]\n"
       "  the registration baselines' pose estimator on in-hand 1024-row clouds of a teacher's\n"
       "  motion: rotation error (full and modulo symmetry), translation error and ms per\n"
       "  estimate for global registration alone, global + each refinement, and tracking",
       bench_estimator},
  };
  return list;
}

std::vector<std::string> comma_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

int whole_number(const std::string& s) {
  std::size_t used = 0;
  int v = 0;
  try {
    v = std::stoi(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size())
    throw std::invalid_argument("expected a whole number, got \"" + s + "\"");
  return v;
}

std::vector<int> int_list(const std::string& s) {
  std::vector<int> out;
  for (const std::string& item : comma_list(s)) out.push_back(whole_number(item));
  if (out.empty()) throw std::invalid_argument("expected whole numbers separated by commas, got \"" + s + "\"");
  return out;
}

EnvPoolConfig small_teacher_env(int envs, int threads, ActorLayout layout) {
  EnvPoolConfig c;
  c.num_envs = envs;
  c.threads = threads;
  c.actor_layout = layout;
  c.seed = 1;
  c.task.object_reset_rotation = ResetRotation::kIdentity;
  c.task.goal_sampling = GoalSampling::kRelative;
  c.task.goal_axis = GoalAxis::kZ;
  c.task.goal_angle = {0.2, 0.4};
  return c;
}

void emit(const std::string& bench, json m) {
  json line = json::object();
  line["bench"] = bench;
  for (auto it = m.begin(); it != m.end(); ++it) line[it.key()] = it.value();
  std::cout << line.dump() << std::endl;
}

double time_per_call(const std::function<void()>& f, double min_seconds, int min_calls) {
  using clock = std::chrono::steady_clock;
  f();  // warm-up
  int calls = 0;
  const auto start = clock::now();
  double elapsed = 0;
  while (calls < min_calls || elapsed < min_seconds) {
    f();
    ++calls;
    elapsed = std::chrono::duration<double>(clock::now() - start).count();
  }
  return elapsed / calls;
}

int main(int argc, char** argv) {
  auto usage = [] {
    std::fputs("usage: reorient bench NAME [options]\n\nbenchmarks:\n", stdout);
    for (const auto& b : all()) std::printf("  %s\n", b.help.c_str());
  };
  if (argc < 3 || std::string(argv[2]) == "--help" || std::string(argv[2]) == "-h") {
    usage();
    return argc < 3 ? 2 : 0;
  }
  const std::string name = argv[2];
  std::vector<std::string> args(argv + 3, argv + argc);
  for (const auto& b : all()) {
    if (b.name != name) continue;
    for (const auto& a : args)
      if (a == "--help" || a == "-h") return std::printf("%s\n", b.help.c_str()), 0;
    return b.run(args);
  }
  std::fprintf(stderr, "reorient bench: unknown benchmark \"%s\"\n", name.c_str());
  usage();
  return 2;
}

}  // namespace reorient::bench
