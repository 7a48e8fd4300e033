// Loading a CT: a synthetic 512 x 512 x 90 CT written as a DICOM series (90 files),
// NRRD, NIfTI and MetaImage, each loaded with read_volume (in its child process, and in this
// one) against the bare read of the same files' bytes in the same process (ratio: what
// parsing, sorting, checking, rescaling and the child's hand-over add over the file system).
// Files are in the page cache after the first pass, so the bare read is memory speed (into a
// fresh buffer) and the ratio is the reader's own cost at its largest. Writes build/reports/volume_loading.csv.
#include <benchmark/benchmark.h>

#include <unistd.h>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "lapnav/io/volume_file.hpp"
#include "lapnav/sim/dicom_writer.hpp"
#include "timing_reporter.hpp"

namespace fs = std::filesystem;
namespace core = lapnav::core;

namespace {

struct Files {
  fs::path dir, dicom, nrrd, nifti, metaimage;
  Files() : dir(fs::temp_directory_path() / ("lapnav_bench_volume_" + std::to_string(::getpid()))) {
    fs::create_directories(dir / "dicom");
    core::VolumeGeometry g;
    g.size = {512, 512, 90};
    g.spacing_mm = {0.7, 0.7, 2.0};
    g.origin_mm = {-179, -300, -250};
    core::Volume ct = core::Volume::zeros(g, core::VoxelType::int16);
    auto v = ct.voxels<std::int16_t>();
    for (std::size_t i = 0; i < v.size(); ++i)
      v[i] = static_cast<std::int16_t>(static_cast<int>(i * 2654435761u % 2600) - 1024);
    dicom = dir / "dicom", nrrd = dir / "ct.nrrd", nifti = dir / "ct.nii", metaimage = dir / "ct.mha";
    if (!lapnav::sim::write_dicom_series(dicom.string(), ct) || !lapnav::io::write_volume(nrrd.string(), ct) ||
        !lapnav::io::write_volume(nifti.string(), ct) || !lapnav::io::write_volume(metaimage.string(), ct))
      std::fprintf(stderr, "bench_volume_io: cannot write the test volumes under %s\n", dir.c_str());
  }
  ~Files() { fs::remove_all(dir); }
};

const Files& files() {
  static const Files f;
  return f;
}

// Every byte of the files into a buffer allocated for them: the least any loader does (on this
// machine, fresh memory's page faults cost more than the copy from the page cache).
std::size_t bare_read(const fs::path& path) {
  std::vector<fs::path> paths;
  if (fs::is_directory(path))
    for (const auto& e : fs::directory_iterator(path)) paths.push_back(e.path());
  else
    paths.push_back(path);
  std::size_t total = 0;
  for (const auto& p : paths) total += fs::file_size(p);
  const std::unique_ptr<char[]> buffer(new char[total]);
  std::size_t at = 0;
  for (const auto& p : paths) {
    const auto n = static_cast<std::streamsize>(fs::file_size(p));
    std::ifstream(p, std::ios::binary).read(buffer.get() + at, n);
    at += static_cast<std::size_t>(n);
  }
  benchmark::DoNotOptimize(buffer.get());
  return at;
}

void register_format(const char* name, const fs::path Files::*member) {
  benchmark::RegisterBenchmark((std::string("BM_BareRead/") + name).c_str(), [member](benchmark::State& st) {
    for (auto _ : st) benchmark::DoNotOptimize(bare_read(files().*member));
  });
  for (const bool in_child : {true, false})
    benchmark::RegisterBenchmark((std::string(in_child ? "BM_Load/" : "BM_LoadInProcess/") + name).c_str(),
                                 [member, in_child](benchmark::State& st) {
                                   lapnav::io::VolumeReadOptions options;
                                   options.in_child = in_child;
                                   for (auto _ : st) {
                                     auto v = lapnav::io::read_volume((files().*member).string(), options);
                                     if (!v) st.SkipWithError(v.error().message.c_str());
                                     benchmark::DoNotOptimize(v);
                                   }
                                 });
}

void write_report(const lapnav::bench::Timings& t, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return;
  std::fprintf(f, "format,load_ms,in_process_ms,bare_read_ms,ratio,in_process_ratio\n");
  std::printf("\n%-12s %10s %14s %12s %8s %12s\n", "512x512x90", "load ms", "in process ms", "bare read ms", "ratio",
              "in process");
  for (const char* name : {"dicom", "nrrd", "nifti", "metaimage"}) {
    const std::string load = std::string("BM_Load/") + name, in_process = std::string("BM_LoadInProcess/") + name,
                      bare = std::string("BM_BareRead/") + name;
    if (!t.count(load) || !t.count(in_process) || !t.count(bare)) continue;
    const double l = t.at(load).real_ns / 1e6, p = t.at(in_process).real_ns / 1e6, b = t.at(bare).real_ns / 1e6;
    std::fprintf(f, "%s,%.2f,%.2f,%.2f,%.2f,%.2f\n", name, l, p, b, l / b, p / b);
    std::printf("%-12s %10.2f %14.2f %12.2f %8.2f %12.2f\n", name, l, p, b, l / b, p / b);
  }
  std::fclose(f);
}

}  // namespace

int main(int argc, char** argv) {
  register_format("dicom", &Files::dicom);
  register_format("nrrd", &Files::nrrd);
  register_format("nifti", &Files::nifti);
  register_format("metaimage", &Files::metaimage);
  return lapnav::bench::run_benchmarks(argc, argv, "volume_loading.csv", write_report);
}
