// libFuzzer: volume files from a disk or a colleague, corrupt or not. The input is written as a
// NRRD, a MetaImage, a NIfTI-1 and a DICOM file (in a folder of its own, which then holds one
// file) and read; nothing may crash, and what reads has a usable geometry, exactly the voxels
// its sizes need and no non-finite voxel. NRRD and NIfTI are read in this process, so that
// their libraries' faults are found; DICOM and MetaImage in the child process lapnav always
// reads in, because their libraries abort on some corrupt headers, which the fuzzer found and
// test_volume_files keeps: GDCM fails its assertions (kept in Debian's build) on some meta
// headers, and ITK 5.2's MetaIO overflows its field name on a long key (glibc aborts). DICOM
// reads are given a second: a corrupt length makes GDCM allocate and zero gigabytes, which
// lapnav gives up at its time limit (tested in test_volume_files), and would slow the run to a
// crawl.
// The seeds, a small oblique volume in each format, are written into the corpus folder the
// run is given (its first argument that is not an option) when it is empty.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>

#include "lapnav/io/volume_file.hpp"
#include "lapnav/sim/dicom_writer.hpp"

namespace fs = std::filesystem;

namespace {

const fs::path& folder() {
  static const fs::path f = [] {
    const fs::path p = fs::temp_directory_path() / ("lapnav_fuzz_volume_" + std::to_string(::getpid()));
    fs::create_directories(p / "dicom");
    return p;
  }();
  return f;
}

void check(const fs::path& path, bool in_child) {
  lapnav::io::VolumeReadOptions options;
  options.in_child = in_child;
  options.time_limit_s = 1;
  auto v = lapnav::io::read_volume(path.string(), options);
  if (!v) return;
  const lapnav::core::Volume& volume = v.value().volume;
  if (volume.geometry.invalid()) __builtin_trap();
  if (volume.data.size() != volume.geometry.voxel_count() * lapnav::core::voxel_bytes(volume.type)) __builtin_trap();
  if (volume.type == lapnav::core::VoxelType::float32)
    for (const float x : volume.voxels<float>())
      if (!std::isfinite(x)) __builtin_trap();
}

void write_seeds(const fs::path& corpus) {
  lapnav::core::VolumeGeometry g;
  g.size = {4, 3, 2};
  g.spacing_mm = {0.7, 0.8, 2.0};
  g.origin_mm = {10, -20, 30};
  g.direction << 0, 0, 1, 0.8, -0.6, 0, 0.6, 0.8, 0;
  lapnav::core::Volume v = lapnav::core::Volume::zeros(g, lapnav::core::VoxelType::int16);
  for (std::size_t i = 0; i < g.voxel_count(); ++i)
    v.voxels<std::int16_t>()[i] = static_cast<std::int16_t>(100 * static_cast<int>(i) - 1000);
  for (const char* name : {"seed.nrrd", "seed.mha", "seed.nii"})
    (void)lapnav::io::write_volume((corpus / name).string(), v);
  const fs::path dicom = folder() / "seed_dicom";
  fs::create_directories(dicom);
  (void)lapnav::sim::write_dicom_series(dicom.string(), v);
  for (const auto& e : fs::directory_iterator(dicom))
    fs::copy_file(e.path(), corpus / ("seed_" + e.path().filename().string()));
  fs::remove_all(dicom);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  for (int i = 1; i < *argc; ++i) {
    const fs::path corpus = (*argv)[i];
    if ((*argv)[i][0] == '-') continue;
    std::error_code ec;
    if (fs::is_directory(corpus, ec) && fs::is_empty(corpus, ec)) write_seeds(corpus);
    break;
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  for (const char* name : {"v.nrrd", "v.mha", "v.nii", "dicom/v.dcm"}) {
    const fs::path path = folder() / name;
    std::ofstream(path, std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    const bool dicom = name == std::string("dicom/v.dcm"), isolated = dicom || name == std::string("v.mha");
    check(dicom ? folder() / "dicom" : path, isolated);
  }
  return 0;
}
