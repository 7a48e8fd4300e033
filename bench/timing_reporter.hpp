#pragma once
// Shared by the Google Benchmark programs: keeps each run's time per iteration and its
// counters by name while printing as usual, then hands them to the program's own report,
// which writes the CSV of ratios against a baseline measured in the same run.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace lapnav::bench {

struct Timing {
  double real_ns = 0, cpu_ns = 0;
  std::map<std::string, double> counters;
};
using Timings = std::map<std::string, Timing>;

class TimingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      Timing& t = timings_[r.benchmark_name()];
      t.real_ns = r.GetAdjustedRealTime();
      t.cpu_ns = r.GetAdjustedCPUTime();
      for (const auto& [name, c] : r.counters) t.counters[name] = c.value;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  const Timings& timings() const { return timings_; }

 private:
  Timings timings_;
};

// Runs the registered benchmarks, then report(timings, "build/reports/<csv_name>").
inline int run_benchmarks(int argc, char** argv, const std::string& csv_name,
                          const std::function<void(const Timings&, const std::string&)>& report) {
  benchmark::Initialize(&argc, argv);
  TimingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  std::filesystem::create_directories("build/reports");
  report(reporter.timings(), "build/reports/" + csv_name);
  benchmark::Shutdown();
  return 0;
}

}  // namespace lapnav::bench
