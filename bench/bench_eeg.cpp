// The virtual subject's generation speed: "x_realtime" is seconds of 9-channel EEG produced
// per second of one core (the target is >= 1000).
#include <benchmark/benchmark.h>

#include <memory>

#include "reach/eeg/virtual_subject.hpp"

using namespace reach::eeg;

static void BM_VirtualSubject_Generate(benchmark::State& state) {
  const bool background = state.range(0) != 0;
  VirtualSubjectConfig cfg = VirtualSubjectConfig::for_subject(1);
  if (!background) cfg.pink = cfg.alpha = cfg.mains = cfg.sensor = cfg.artefacts = false;
  std::vector<ScriptedGaze::Segment> sched;
  for (int k = 0; k < 10000; ++k) sched.push_back({2.0 * k, k % 8});  // a new stimulus every 2 s
  SimulatedClock clock;
  VirtualSubject vs(cfg, std::make_shared<ScriptedGaze>(sched), clock);
  const std::int64_t n = 512;  // 1 s per call
  for (auto _ : state) {
    Chunk c = vs.generate(n);
    benchmark::DoNotOptimize(c.data.data());
  }
  state.counters["x_realtime"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(n) / cfg.srate_hz,
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_VirtualSubject_Generate)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
