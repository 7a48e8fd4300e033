// Parse cost of the tracker codecs, reported as a ratio to a baseline measured in the same
// run: CRC-16 over the same bytes, the least any verifying parser must do. Writes
// build/reports/emtracker_codecs.csv (name, ns per reply, ratio to baseline, wire time at
// 115200 and 921600 baud). Goals: BX with 4 tools < 200 ns, a bird record < 50 ns.
// The CRC baseline is itself slicing-by-8, so a ratio near 1 means parsing adds little.
#include <benchmark/benchmark.h>

#include "timing_reporter.hpp"

#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/emtracker/bird_codec.hpp"
#include "lapnav/emtracker/ndi_codec.hpp"

namespace ndi = lapnav::emtracker::ndi;
namespace bird = lapnav::emtracker::bird;

namespace {
ndi::TrackingReply make_reply(int tools) {
  ndi::TrackingReply r;
  r.count = static_cast<std::size_t>(tools);
  for (int i = 0; i < tools; ++i) {
    auto& h = r.handles[static_cast<std::size_t>(i)];
    h.handle = static_cast<std::uint8_t>(0x0A + i);
    h.state = ndi::HandleState::valid;
    h.has_transform = h.has_port_status = true;
    h.q = {0.5, 0.5, -0.5, 0.5};
    h.t_mm = {12.5 * i, -40.25, -250.0};
    h.rms = 0.08;
    h.port_status = 0x31;
    h.frame = 123456;
  }
  return r;
}

void BM_BxParse(benchmark::State& st) {
  const auto wire = ndi::encode_bx(make_reply(static_cast<int>(st.range(0))));
  ndi::TrackingReply out;
  for (auto _ : st) benchmark::DoNotOptimize(ndi::parse_bx(wire, out, 0x0801));
  st.counters["bytes"] = static_cast<double>(wire.size());
}
void BM_BxCrcBaseline(benchmark::State& st) {
  const auto wire = ndi::encode_bx(make_reply(static_cast<int>(st.range(0))));
  for (auto _ : st) benchmark::DoNotOptimize(ndi::crc16(wire));
  st.counters["bytes"] = static_cast<double>(wire.size());
}
void BM_TxParse(benchmark::State& st) {
  const auto line = ndi::make_reply(ndi::encode_tx_payload(make_reply(static_cast<int>(st.range(0)))));
  ndi::TrackingReply out;
  for (auto _ : st) {
    const auto checked = ndi::check_reply_line(std::string_view(line).substr(0, line.size() - 1));
    benchmark::DoNotOptimize(ndi::parse_tx(checked.payload, out, 0x0801));
  }
  st.counters["bytes"] = static_cast<double>(line.size());
}
void BM_TxCrcBaseline(benchmark::State& st) {
  const auto line = ndi::make_reply(ndi::encode_tx_payload(make_reply(static_cast<int>(st.range(0)))));
  for (auto _ : st) benchmark::DoNotOptimize(ndi::crc16(line));
  st.counters["bytes"] = static_cast<double>(line.size());
}
void BM_BirdDecode(benchmark::State& st, bird::RecordFormat format) {
  const bird::RecordLayout layout{format, false, true};
  bird::BirdRecord in;
  in.position_mm = {100, -50, 200};
  in.orientation = lapnav::core::quaternion_from_euler_zyx(0.3, -0.2, 1.0);
  in.address = 1;
  const auto wire = bird::encode_record(in, layout, bird::full_scale_mm(false));
  bird::BirdRecord out;
  for (auto _ : st)
    benchmark::DoNotOptimize(bird::decode_record(std::span(wire).first(layout.bytes()), layout, 914.4, out));
  st.counters["bytes"] = static_cast<double>(layout.bytes());
}
void BM_BirdCrcBaseline(benchmark::State& st, bird::RecordFormat format) {
  const std::size_t n = bird::RecordLayout{format, false, true}.bytes();
  std::vector<std::uint8_t> bytes(n, 0x11);
  for (auto _ : st) benchmark::DoNotOptimize(ndi::crc16(bytes));
  st.counters["bytes"] = static_cast<double>(n);
}
}  // namespace

BENCHMARK(BM_BxParse)->Arg(1)->Arg(4)->Arg(8);
BENCHMARK(BM_BxCrcBaseline)->Arg(1)->Arg(4)->Arg(8);
BENCHMARK(BM_TxParse)->Arg(1)->Arg(4)->Arg(8);
BENCHMARK(BM_TxCrcBaseline)->Arg(1)->Arg(4)->Arg(8);

namespace {
void write_report(const lapnav::bench::Timings& t, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return;
  std::fprintf(f, "benchmark,ns_per_reply,ratio_to_crc_baseline,bytes,wire_us_115200,wire_us_921600\n");
  std::printf("\n%-34s %10s %8s %10s %10s\n", "parse", "ns", "x CRC", "wire@115k", "wire@921k");
  for (const auto& [name, timing] : t) {
    const auto slash = name.find('/');
    const std::string kind = name.substr(0, slash), arg = name.substr(slash);
    if (kind.find("Baseline") != std::string::npos) continue;
    const std::string base =
        kind.substr(0, kind.find("Parse") != std::string::npos ? kind.find("Parse") : kind.find("Decode")) +
        "CrcBaseline" + arg;
    const double ns = timing.real_ns, ratio = ns / t.at(base).real_ns;
    const double bytes = timing.counters.at("bytes");
    const double w1 = bytes * 10 / 115200 * 1e6, w2 = bytes * 10 / 921600 * 1e6;  // 8N1: 10 bits a byte
    std::fprintf(f, "%s,%.1f,%.2f,%.0f,%.1f,%.1f\n", name.c_str(), ns, ratio, bytes, w1, w2);
    std::printf("%-34s %10.1f %8.2f %9.0fus %9.0fus\n", name.c_str(), ns, ratio, w1, w2);
  }
  std::fclose(f);
}
}  // namespace

int main(int argc, char** argv) {
  for (auto f : {bird::RecordFormat::position_quaternion, bird::RecordFormat::position_angles,
                 bird::RecordFormat::position_matrix}) {
    std::string arg = "/";
    arg += bird::to_string(f);
    benchmark::RegisterBenchmark(("BM_BirdDecode" + arg).c_str(), BM_BirdDecode, f);
    benchmark::RegisterBenchmark(("BM_BirdCrcBaseline" + arg).c_str(), BM_BirdCrcBaseline, f);
  }
  return lapnav::bench::run_benchmarks(argc, argv, "emtracker_codecs.csv", write_report);
}
