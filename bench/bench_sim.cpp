// One simulated UR5 following a session-like command stream (a new speedl every 0.5 s, turning by
// 90 degrees each time), 500 Hz physics, the speedl controller at 125 Hz (every 4th step).
// Counters: realtime_x = simulated seconds per second of this thread's CPU time (one core);
// realtime_x_wall = the same per wall-clock second (lower when the machine is shared).
#include <ctime>

#include <benchmark/benchmark.h>

#include "reach/sim/sim_arm.hpp"

namespace rs = reach::sim;

namespace {
double thread_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
}  // namespace

static void BM_SimArm_OneSimulatedSecond(benchmark::State& state) {
  rs::SimArmConfig c;
  c.physics_rate_hz = static_cast<double>(state.range(0));
  rs::SimArm arm(c);
  double simulated_s = 0, cpu_s = 0;
  int k = 0;
  for (auto _ : state) {
    const double c0 = thread_cpu_s();
    for (int i = 0; i < 2; ++i, ++k) {
      const double v = 0.036;
      const Eigen::Vector3d cmd = (k % 4 == 0)   ? Eigen::Vector3d(v, 0, 0)
                                  : (k % 4 == 1) ? Eigen::Vector3d(0, v, 0)
                                  : (k % 4 == 2) ? Eigen::Vector3d(-v, 0, 0)
                                                 : Eigen::Vector3d(0, -v, 0);
      arm.speedl(cmd, 0.25, 0.5);
      arm.step(0.5);
    }
    cpu_s += thread_cpu_s() - c0;
    simulated_s += 1.0;
  }
  state.counters["realtime_x"] = simulated_s / cpu_s;
  state.counters["realtime_x_wall"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimArm_OneSimulatedSecond)->Arg(500)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
