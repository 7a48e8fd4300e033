// Loading a CT (issue 6): a synthetic 512 x 512 x 90 CT written as a DICOM series (90 files),
// NRRD, NIfTI and MetaImage, each loaded with read_volume against the bare read of the same
// files' bytes in the same process (ratio: what parsing, sorting, checking and rescaling add
// over the disk). Files are in the page cache after the first pass, so the bare read is memory
// speed and the ratio is the reader's own cost at its largest. Writes build/reports/volume_loading.csv.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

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
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<std::int16_t>(static_cast<int>(i * 2654435761u % 2600) - 1024);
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

std::size_t bare_read(const fs::path& path) {
  std::vector<char> buffer;
  std::size_t total = 0;
  const auto read = [&](const fs::path& p) {
    buffer.resize(fs::file_size(p));
    std::ifstream(p, std::ios::binary).read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    total += buffer.size();
  };
  if (fs::is_directory(path))
    for (const auto& e : fs::directory_iterator(path)) read(e.path());
  else
    read(path);
  return total;
}

void register_format(const char* name, const fs::path Files::*member) {
  benchmark::RegisterBenchmark((std::string("BM_BareRead/") + name).c_str(), [member](benchmark::State& st) {
    for (auto _ : st) benchmark::DoNotOptimize(bare_read(files().*member));
  });
  benchmark::RegisterBenchmark((std::string("BM_Load/") + name).c_str(), [member](benchmark::State& st) {
    for (auto _ : st) {
      auto v = lapnav::io::read_volume((files().*member).string());
      if (!v) st.SkipWithError(v.error().message.c_str());
      benchmark::DoNotOptimize(v);
    }
  });
}

void write_report(const lapnav::bench::Timings& t, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return;
  std::fprintf(f, "format,load_ms,bare_read_ms,ratio\n");
  std::printf("\n%-12s %10s %12s %8s\n", "512x512x90", "load ms", "bare read ms", "ratio");
  for (const char* name : {"dicom", "nrrd", "nifti", "metaimage"}) {
    const std::string load = std::string("BM_Load/") + name, bare = std::string("BM_BareRead/") + name;
    if (!t.count(load) || !t.count(bare)) continue;
    const double l = t.at(load).real_ns / 1e6, b = t.at(bare).real_ns / 1e6;
    std::fprintf(f, "%s,%.2f,%.2f,%.2f\n", name, l, b, l / b);
    std::printf("%-12s %10.2f %12.2f %8.2f\n", name, l, b, l / b);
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
