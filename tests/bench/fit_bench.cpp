// `deflect fit` pipeline speed: read + derive + classify + group +
// paper fit + hold-out on a simulated log, beside reading alone (the floor,
// measured in the same process). The scipy comparison is
// scripts/bench_scipy_fit.py (a separate process by nature).
//   fit_bench [--rows_scale=N]: the 60k-row default program, sample rate x N.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <unistd.h>

#include "libfit/fit/pipeline.hpp"
#include "libfit/prep/classify.hpp"
#include "libfit/prep/derived.hpp"
#include "libfit/io/log_writer.hpp"
#include "libfit/io/reader.hpp"
#include "libfit/sim/simulator.hpp"

namespace {

std::string LogPath(int scale) {
  static std::string paths[32];
  std::string& p = paths[scale];
  if (!p.empty()) return p;
  libfit::sim::Scenario s;
  s.stations = libfit::sim::DefaultStations();
  s.program.sample_rate_hz *= scale;
  const auto out = libfit::sim::Simulate(s, 4242);
  p = (std::filesystem::temp_directory_path() / ("fit_bench_" + std::to_string(::getpid()) + "_" +
                                                 std::to_string(scale) + ".csv")).string();
  libfit::io::WriteLogFile(p, out.log);
  return p;
}

libfit::io::Log ReadPrepared(const std::string& path, std::vector<libfit::io::SampleClass>* cls) {
  libfit::io::Log log = libfit::io::ReadLog(path, libfit::io::ReadOptions{});
  libfit::prep::AddDerivedChannels(log);
  *cls = libfit::prep::ClassifySamples(log, libfit::prep::ClassifyOptions{});
  return log;
}

void BM_ReadClassify(benchmark::State& state) {
  const std::string path = LogPath(static_cast<int>(state.range(0)));
  std::size_t rows = 0;
  for (auto _ : state) {
    std::vector<libfit::io::SampleClass> cls;
    const auto log = ReadPrepared(path, &cls);
    rows = log.size();
    benchmark::DoNotOptimize(cls.data());
  }
  state.counters["rows"] = static_cast<double>(rows);
}

void BM_FitEndToEnd(benchmark::State& state) {
  const std::string path = LogPath(static_cast<int>(state.range(0)));
  std::size_t rows = 0;
  int groups = 0;
  for (auto _ : state) {
    std::vector<libfit::io::SampleClass> cls;
    std::vector<libfit::io::Log> logs;
    logs.push_back(ReadPrepared(path, &cls));
    rows = logs[0].size();
    const auto problem = libfit::fit::MakeFitProblem(logs, {cls}, libfit::fit::GroupingOptions{});
    const auto r = libfit::fit::RunFit(problem, libfit::fit::PipelineOptions{});
    groups = problem.num_groups();
    benchmark::DoNotOptimize(r.final_fit.holdout.rms_mm);
  }
  state.counters["rows"] = static_cast<double>(rows);
  state.counters["groups"] = groups;
}

// 1: the default program (~68k rows at 50 Hz); 15: ~1M rows (750 Hz).
BENCHMARK(BM_ReadClassify)->Arg(1)->Arg(15)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FitEndToEnd)->Arg(1)->Arg(15)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
