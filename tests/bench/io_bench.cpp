// Log reader speed on a 1M-row combined log (docs/formats.md columns plus
// an extra channel, ~87 MB), reported as bytes/s and as ratios against two
// baselines measured in the same process over the same bytes:
//   memchr_lines   a plain memchr line count (the memory-bandwidth ceiling)
//   getline_strtod a std::getline + strtod column reader (the naive reader)
// Counters (thread CPU time per pass): MB_s, x_getline (speedup over
// getline+strtod), of_memchr (fraction of the memchr line-count rate).
//
//   build-*/tests/bench/io_bench --benchmark_min_time=1
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "libfit/io/reader.hpp"

namespace {

constexpr long kRows = 1000000;

const std::string& Csv() {
  static const std::string s = [] {
    std::string out =
        "# deflect benchmark log\n# x_max_mm: 3697\n# z_max_mm: 2400\n"
        "t_s,z_mm,theta_deg,x_mm,T_mm,X_mm,Y_mm,Z_mm,station,valid,payload_kg\n";
    out.reserve(90u << 20);
    char buf[512];
    for (long i = 0; i < kRows; ++i) {
      const double t = static_cast<double>(i) * 0.01;
      const bool miss = i % 997 == 0;
      int n;
      if (miss)
        n = std::snprintf(buf, sizeof buf, "%.2f,%.4f,%.5f,%.4f,%.3f,,,,%ld,0,%.2f\n", t,
                          1200 + 500 * std::sin(t * 0.01), 90 * std::sin(t * 0.02), 1800 + 1500 * std::cos(t * 0.013),
                          3500.0, i % 3, 12.5);
      else
        n = std::snprintf(buf, sizeof buf, "%.2f,%.4f,%.5f,%.4f,%.3f,%.4f,%.4f,%.4f,%ld,1,%.2f\n", t,
                          1200 + 500 * std::sin(t * 0.01), 90 * std::sin(t * 0.02), 1800 + 1500 * std::cos(t * 0.013),
                          3500.0, 1234.5678 + std::sin(t), -2345.678 + std::cos(t), 987.6543 + t * 1e-3, i % 3, 12.5);
      out.append(buf, static_cast<std::size_t>(n));
    }
    return out;
  }();
  return s;
}

const std::string& CsvFile() {
  static const std::string path = [] {
    std::string p = "/tmp/deflect_io_bench_" + std::to_string(::getpid()) + ".csv";
    std::ofstream f(p, std::ios::binary);
    f << Csv();
    std::atexit([] { std::remove(CsvFile().c_str()); });
    return p;
  }();
  return path;
}

std::size_t MemchrLines(const std::string& s) {
  std::size_t n = 0;
  const char* p = s.data();
  const char* e = p + s.size();
  while ((p = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(e - p)))) != nullptr) ++n, ++p;
  return n;
}

// The naive reader: getline per line, split on commas, strtod per cell.
std::size_t GetlineStrtod(const std::string& s) {
  std::istringstream in(s);
  std::string line;
  std::vector<std::vector<double>> cols(11);
  bool header = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      header = true;
      continue;
    }
    std::size_t c = 0, a = 0;
    while (c < cols.size()) {
      const std::size_t b = line.find(',', a);
      const std::string cell = line.substr(a, b == std::string::npos ? std::string::npos : b - a);
      cols[c++].push_back(cell.empty() ? NAN : std::strtod(cell.c_str(), nullptr));
      if (b == std::string::npos) break;
      a = b + 1;
    }
  }
  return cols[0].size();
}

// CPU seconds of this thread (user + system: page faults of fresh columns
// count). The machine may be shared: CPU time is the one-core figure.
double ThreadSeconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// CPU seconds per pass of a baseline: best of 3 (measured once per process).
double BaselineSeconds(bool getline) {
  static double memchr_s = 0, getline_s = 0;
  double& v = getline ? getline_s : memchr_s;
  if (v == 0) {
    v = 1e30;
    for (int k = 0; k < 3; ++k) {
      const double t0 = ThreadSeconds();
      const std::size_t n = getline ? GetlineStrtod(Csv()) : MemchrLines(Csv());
      benchmark::DoNotOptimize(n);
      v = std::min(v, ThreadSeconds() - t0);
    }
  }
  return v;
}

void Report(benchmark::State& state, double seconds_per_pass) {
  const double bytes = static_cast<double>(Csv().size());
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(Csv().size()));
  state.counters["MB_s"] = bytes / 1e6 / seconds_per_pass;
  state.counters["x_getline"] = BaselineSeconds(true) / seconds_per_pass;
  state.counters["of_memchr"] = BaselineSeconds(false) / seconds_per_pass;
}

template <typename F>
void Timed(benchmark::State& state, F&& f) {
  double total = 0;
  for (auto _ : state) {
    const double t0 = ThreadSeconds();
    f();
    total += ThreadSeconds() - t0;
  }
  Report(state, total / static_cast<double>(state.iterations()));
}

void BM_MemchrLineCount(benchmark::State& state) {
  Timed(state, [] { benchmark::DoNotOptimize(MemchrLines(Csv())); });
}
void BM_GetlineStrtod(benchmark::State& state) {
  Timed(state, [] { benchmark::DoNotOptimize(GetlineStrtod(Csv())); });
}
void BM_ParseLog(benchmark::State& state) {
  libfit::io::ReadOptions o;
  o.compute_sha256 = state.range(0) != 0;
  Timed(state, [&] {
    libfit::io::Log log = libfit::io::ParseLog(Csv(), "bench.csv", o);
    if (log.size() != kRows) state.SkipWithError("wrong row count");
    benchmark::DoNotOptimize(log.t_s.data());
  });
}
void BM_ReadLogFile(benchmark::State& state) {
  const std::string& path = CsvFile();
  libfit::io::ReadOptions o;
  o.compute_sha256 = state.range(0) != 0;
  Timed(state, [&] {
    libfit::io::Log log = libfit::io::ReadLog(path, o);
    if (log.size() != kRows) state.SkipWithError("wrong row count");
    benchmark::DoNotOptimize(log.t_s.data());
  });
}

BENCHMARK(BM_MemchrLineCount)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GetlineStrtod)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParseLog)->ArgName("sha256")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadLogFile)->ArgName("sha256")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  // Input and baselines before any timing.
  std::fprintf(stderr, "io_bench: %ld rows, %.1f MB; baselines: memchr %.1f MB/s, getline+strtod %.1f MB/s (CPU time)\n",
               kRows, static_cast<double>(Csv().size()) / 1e6, static_cast<double>(Csv().size()) / 1e6 / BaselineSeconds(false),
               static_cast<double>(Csv().size()) / 1e6 / BaselineSeconds(true));
  CsvFile();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
