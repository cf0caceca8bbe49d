// A policy step of one env (actions -> physics steps -> reward -> observations) allocates no
// heap memory once the env has run a while: every buffer of HandWorld, JointDrives and EnvData is
// reused. This binary interposes glibc's malloc family to count the calls made by the testing
// thread inside a window (C++ new, Eigen and Bullet all end in malloc).
#include <gtest/gtest.h>

#include <cstddef>
#include <vector>

#include "engine/sim/reorient_env.h"
#include "tests/sim/sim_test_util.h"

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);
}

namespace {
thread_local bool counting = false;  // local-exec TLS of the executable: no allocation itself
thread_local long allocations = 0;
}  // namespace

extern "C" {
void* malloc(std::size_t n) {
  if (counting) ++allocations;
  return __libc_malloc(n);
}
void* calloc(std::size_t k, std::size_t n) {
  if (counting) ++allocations;
  return __libc_calloc(k, n);
}
void* realloc(void* p, std::size_t n) {
  if (counting) ++allocations;
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
}

namespace reorient {
namespace {

/// Allocations made by `body` on this thread.
template <class F>
long count_allocations(F&& body) {
  allocations = 0;
  counting = true;
  body();
  counting = false;
  return allocations;
}

std::vector<double>* volatile vector_sink = nullptr;  // escapes, so new is not elided
Eigen::VectorXd* volatile eigen_sink = nullptr;

TEST(StepAlloc, TheCounterSeesAllocations) {
  EXPECT_GE(count_allocations([] { vector_sink = new std::vector<double>(100); }), 2);
  EXPECT_GE(count_allocations([] { eigen_sink = new Eigen::VectorXd(24); }), 2);
  delete vector_sink;
  delete eigen_sink;
}

TEST(StepAlloc, PolicyStepsAndObservationsAllocateNothing) {
  TaskConfig c = sim_test::resting_config();
  c.randomization = paper_randomization();  // noise on actions and observations too
  ReorientTask task(c);
  EnvData env(task, 7);
  const std::vector<float> hold = sim_test::hold_zero(task);
  std::vector<float> teacher(teacher_layout().size()), critic(critic_layout().size());
  auto policy_step = [&] {
    env.step(task, hold.data());
    env.observe(task, teacher_layout(), teacher.data(), true);
    env.observe(task, critic_layout(), critic.data(), false);
  };
  for (int i = 0; i < 60; ++i) policy_step();  // contacts settle; Bullet's arrays reach size
  EXPECT_EQ(count_allocations([&] {
              for (int i = 0; i < 30; ++i) policy_step();
            }),
            0);
}

}  // namespace
}  // namespace reorient
