// Volume readers and writers: the real data sets of ../shared/data against the values
// SOURCES.md states, round trips through every format with an oblique geometry, the NIfTI
// RAS convention checked in the file's own bytes, and corrupted series and files refused with
// the file and the fault named.
#include <gdcmAttribute.h>
#include <gdcmReader.h>
#include <gdcmWriter.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <vector>

#include "lapnav/io/volume_file.hpp"
#include "lapnav/sim/dicom_writer.hpp"

namespace lapnav::io {
namespace {

namespace fs = std::filesystem;
const fs::path ct_data = fs::path(LAPNAV_SHARED_DATA) / "ct";

#define REQUIRE_DATA(path) \
  if (!fs::exists(path)) GTEST_SKIP() << "needs the data set " << (path)

class TempDir {
 public:
  TempDir()
      : path_(fs::temp_directory_path() /
              ("lapnav_volume_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  fs::path operator/(const std::string& name) const { return path_ / name; }
  const fs::path& path() const { return path_; }

 private:
  static inline int counter_ = 0;
  fs::path path_;
};

VolumeFile must_read(const fs::path& path, const VolumeReadOptions& options = {}) {
  auto r = read_volume(path.string(), options);
  if (!r) ADD_FAILURE() << r.error().message;
  return r ? r.value() : VolumeFile{};
}

std::string refusal(const fs::path& path, const VolumeReadOptions& options = {}) {
  auto r = read_volume(path.string(), options);
  EXPECT_FALSE(r) << path << " was read";
  return r ? "" : r.error().message;
}

void expect_geometry(const core::VolumeGeometry& g, std::array<std::size_t, 3> size, const Eigen::Vector3d& spacing,
                     const Eigen::Vector3d& origin, double origin_tolerance = 1e-5) {
  EXPECT_EQ(g.size, size);
  EXPECT_LT((g.spacing_mm - spacing).cwiseAbs().maxCoeff(), 1e-6) << g.spacing_mm.transpose();
  EXPECT_LT((g.origin_mm - origin).cwiseAbs().maxCoeff(), origin_tolerance) << g.origin_mm.transpose();
}

// ---- real data (SOURCES.md section 1) ----

TEST(RealVolumes, IgstkDicomSeriesHasTheStatedGeometryAndHounsfieldUnits) {
  const fs::path folder = ct_data / "igstk_E000192_ct_dicom";
  REQUIRE_DATA(folder);
  const VolumeFile f = must_read(folder);
  expect_geometry(f.volume.geometry, {512, 512, 5}, {0.671875, 0.671875, 5}, {-153.66406, -307.66406, -196});
  EXPECT_TRUE(f.volume.geometry.direction.isIdentity(1e-12));
  EXPECT_EQ(f.volume.units, "HU");
  EXPECT_EQ(f.volume.range(), std::make_pair(-1024.0, 1282.0));
  EXPECT_NE(f.description.find("Delay 5.0 B30f"), std::string::npos);
  // Slice k lies at z = -196 + 5k: the series is sorted along the normal, not by file name.
  for (std::size_t k = 0; k < 5; ++k)
    EXPECT_NEAR(f.volume.geometry.physical(Eigen::Vector3d(0, 0, static_cast<double>(k))).z(),
                -196.0 + 5.0 * static_cast<double>(k), 1e-9);
}

TEST(RealVolumes, OneFileOfASeriesReadsTheWholeSeries) {
  const fs::path file = ct_data / "igstk_E000192_ct_dicom" / "I0092934.dcm";
  REQUIRE_DATA(file);
  EXPECT_EQ(must_read(file).volume.geometry.size[2], 5u);
}

TEST(RealVolumes, IgstkMetaImageEqualsTheDicomSeriesVoxelForVoxel) {
  const fs::path mhd = ct_data / "igstk_E000192_ct_mhd" / "E000192_CT.mhd";
  REQUIRE_DATA(mhd);
  const VolumeFile m = must_read(mhd), d = must_read(ct_data / "igstk_E000192_ct_dicom");
  expect_geometry(m.volume.geometry, {512, 512, 5}, {0.671875, 0.671875, 5}, {-153.664, -307.664, -196});
  EXPECT_LT((m.volume.geometry.origin_mm - d.volume.geometry.origin_mm).norm(), 1e-2);  // the mhd's Offset is rounded
  ASSERT_EQ(m.volume.type, d.volume.type);
  EXPECT_EQ(m.volume.data, d.volume.data);
}

std::vector<std::int16_t> headsq_slice(int n) {  // quarter.n: 64 x 64 little-endian 16-bit
  std::ifstream in(ct_data / "vtk_headsq_quarter" / ("quarter." + std::to_string(n)), std::ios::binary);
  std::vector<std::int16_t> s(64 * 64);
  in.read(reinterpret_cast<char*>(s.data()), 8192);
  EXPECT_EQ(in.gcount(), 8192);
  return s;
}

TEST(RealVolumes, HeadsqDetachedNrrdReadsItsNumberedFilesInOrder) {
  const fs::path nhdr = ct_data / "vtk_headsq_quarter" / "quarter.nhdr";
  REQUIRE_DATA(nhdr);
  const VolumeFile f = must_read(nhdr);
  expect_geometry(f.volume.geometry, {64, 64, 93}, {3.2, 3.2, 1.5}, {0, 0, 0});
  ASSERT_EQ(f.volume.type, core::VoxelType::int16);
  EXPECT_EQ(f.volume.range(), std::make_pair(0.0, 3926.0));
  // `spacings` with a space but no `space directions`: read, and said.
  ASSERT_EQ(f.warnings.size(), 1u);
  EXPECT_NE(f.warnings[0].find("no 'space directions'"), std::string::npos);
  const auto voxels = f.volume.voxels<std::int16_t>();
  for (int n : {1, 47, 93}) {
    const auto slice = headsq_slice(n);
    EXPECT_TRUE(std::equal(slice.begin(), slice.end(), voxels.begin() + (n - 1) * 4096)) << "quarter." << n;
  }
}

TEST(RealVolumes, SlicerDicomHeadIsHeadsqInReverseSliceOrder) {
  const fs::path folder = ct_data / "slicer_CTHeadAxialDicom";
  REQUIRE_DATA(folder);
  const VolumeFile f = must_read(folder);  // the folder's licence text is not DICOM and is skipped
  expect_geometry(f.volume.geometry, {64, 64, 93}, {3.2, 3.2, 1.5}, {0, 0, 0});
  EXPECT_EQ(f.volume.units, "US");  // RescaleType: unspecified, not HU
  const auto voxels = f.volume.voxels<std::int16_t>();
  for (int k = 0; k < 93; ++k) {  // sorted slice k is CTHead(k+1) at z = 1.5 k, which is quarter.(93 - k)
    const auto slice = headsq_slice(93 - k);
    ASSERT_TRUE(std::equal(slice.begin(), slice.end(), voxels.begin() + k * 4096)) << "slice " << k;
  }
}

TEST(RealVolumes, SingleSliceTakesItsThicknessAndSaysSo) {
  const fs::path file = ct_data / "pydicom" / "CT_small.dcm";
  REQUIRE_DATA(file);
  const VolumeFile f = must_read(file);
  expect_geometry(f.volume.geometry, {128, 128, 1}, {0.661468, 0.661468, 5}, {-158.1358, -179.0358, -75.70});
  EXPECT_EQ(f.volume.units, "HU");
  ASSERT_EQ(f.warnings.size(), 1u);
  EXPECT_NE(f.warnings[0].find("one slice only"), std::string::npos);
}

TEST(RealVolumes, MetaImageMrAndCompressedUltrasound) {
  const fs::path mr = ct_data / "vtk_HeadMRVolume" / "HeadMRVolume.mhd",
                 us = ct_data / "plus_us_volume" / "SpinePhantomFreehandReconstructed.mha";
  REQUIRE_DATA(mr);
  REQUIRE_DATA(us);
  const VolumeFile m = must_read(mr);
  expect_geometry(m.volume.geometry, {48, 62, 42}, {4, 4, 4}, {0, 0, 0});
  EXPECT_EQ(m.volume.type, core::VoxelType::uint8);
  EXPECT_EQ(m.volume.range().second, 255.0);
  const VolumeFile u = must_read(us);
  expect_geometry(u.volume.geometry, {147, 106, 104}, {0.5, 0.5, 0.5}, {-74.5217, 165.573, 29.072});
  EXPECT_GT(u.volume.range().second, 0.0);  // inflated, not left empty
}

// ---- round trips ----

core::Volume oblique_volume(core::VoxelType type) {
  core::VolumeGeometry g;
  g.size = {9, 7, 5};
  g.spacing_mm = {0.6, 0.8, 2.5};
  g.origin_mm = {-123.25, 210.5, 1100.75};
  g.direction = Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  core::Volume v = core::Volume::zeros(g, type);
  for (std::size_t i = 0; i < g.voxel_count(); ++i) {
    const bool is_signed = type == core::VoxelType::int8 || type == core::VoxelType::int16 ||
                           type == core::VoxelType::int32 || type == core::VoxelType::float32;
    const double value = static_cast<double>(i % 200) - (is_signed ? 100 : 0);
    switch (type) {
      case core::VoxelType::uint8: v.voxels<std::uint8_t>()[i] = static_cast<std::uint8_t>(value); break;
      case core::VoxelType::int8: v.voxels<std::int8_t>()[i] = static_cast<std::int8_t>(value); break;
      case core::VoxelType::uint16: v.voxels<std::uint16_t>()[i] = static_cast<std::uint16_t>(value * 300); break;
      case core::VoxelType::int16: v.voxels<std::int16_t>()[i] = static_cast<std::int16_t>(value * 30); break;
      case core::VoxelType::uint32: v.voxels<std::uint32_t>()[i] = static_cast<std::uint32_t>(value * 1e6); break;
      case core::VoxelType::int32: v.voxels<std::int32_t>()[i] = static_cast<std::int32_t>(value * 1e6); break;
      case core::VoxelType::float32: v.voxels<float>()[i] = static_cast<float>(value * 0.37); break;
    }
  }
  return v;
}

void expect_same(const core::Volume& a, const core::Volume& b, double tolerance) {
  EXPECT_EQ(a.geometry.size, b.geometry.size);
  EXPECT_LT((a.geometry.spacing_mm - b.geometry.spacing_mm).cwiseAbs().maxCoeff(), tolerance);
  EXPECT_LT((a.geometry.origin_mm - b.geometry.origin_mm).cwiseAbs().maxCoeff(), tolerance * 1000);
  EXPECT_LT((a.geometry.direction - b.geometry.direction).cwiseAbs().maxCoeff(), tolerance);
  EXPECT_EQ(a.type, b.type);
  EXPECT_EQ(a.data, b.data);
}

TEST(VolumeRoundTrip, EveryFormatKeepsGeometryAndVoxels) {
  TempDir dir;
  const core::Volume v = oblique_volume(core::VoxelType::int16);
  // NIfTI keeps its geometry in 32-bit floats (its quaternion and offsets).
  for (const auto& [name, tolerance] : std::vector<std::pair<std::string, double>>{
           {"a.nrrd", 1e-9}, {"a.nhdr", 1e-9}, {"a.mhd", 1e-9}, {"a.mha", 1e-9}, {"a.nii", 1e-6}, {"a.nii.gz", 1e-6}}) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(write_volume((dir / name).string(), v));
    expect_same(v, must_read(dir / name).volume, tolerance);
  }
}

TEST(VolumeRoundTrip, EveryVoxelTypeThroughNrrdAndMetaImage) {
  TempDir dir;
  for (auto type : {core::VoxelType::uint8, core::VoxelType::int8, core::VoxelType::uint16, core::VoxelType::int16,
                    core::VoxelType::uint32, core::VoxelType::int32, core::VoxelType::float32})
    for (const char* name : {"t.nrrd", "t.mha"}) {
      SCOPED_TRACE(std::string(core::voxel_type_name(type)) + " " + name);
      const core::Volume v = oblique_volume(type);
      ASSERT_TRUE(write_volume((dir / name).string(), v));
      expect_same(v, must_read(dir / name).volume, 1e-9);
    }
}

TEST(VolumeRoundTrip, NiftiStoresRasInItsOwnHeader) {
  // An independent check of the convention: the sform rows in the file are LPS with x and y negated.
  TempDir dir;
  const core::Volume v = oblique_volume(core::VoxelType::int16);
  ASSERT_TRUE(write_volume((dir / "a.nii").string(), v));
  std::ifstream in(dir / "a.nii", std::ios::binary);
  std::vector<char> header(348);
  in.read(header.data(), 348);
  std::int16_t sform_code = 0;
  std::memcpy(&sform_code, header.data() + 254, 2);
  ASSERT_GT(sform_code, 0);
  const Eigen::Matrix4d lps = v.geometry.index_to_physical();
  for (int r = 0; r < 3; ++r) {
    float row[4];
    std::memcpy(row, header.data() + 280 + 16 * r, 16);
    const double sign = r < 2 ? -1 : 1;
    for (int c = 0; c < 4; ++c)
      EXPECT_NEAR(row[c], sign * lps(r, c), 1e-3 * (c == 3 ? 1000 : 1)) << "srow " << r << " " << c;
  }
}

TEST(VolumeRoundTrip, DicomSeriesFromTheSimulatorComesBackExactly) {
  TempDir dir;
  core::Volume v = oblique_volume(core::VoxelType::int16);  // HU from -3000.. is below -1024: shift up
  for (auto& x : v.voxels<std::int16_t>()) x = static_cast<std::int16_t>(x / 4);
  sim::DicomSeriesOptions options;
  options.reverse_file_order = true;  // file names against the slice order
  ASSERT_TRUE(sim::write_dicom_series(dir.path().string(), v, options));
  const VolumeFile f = must_read(dir.path());
  EXPECT_EQ(f.volume.units, "HU");
  expect_same(v, f.volume, 1e-5);  // DICOM decimal strings hold 16 characters
}

TEST(VolumeRoundTrip, WritingRefusesUnknownFormatsAndBadGeometry) {
  TempDir dir;
  core::Volume v = oblique_volume(core::VoxelType::int16);
  EXPECT_FALSE(write_volume((dir / "a.vtk").string(), v));
  v.geometry.spacing_mm[1] = -1;
  EXPECT_FALSE(write_volume((dir / "a.nrrd").string(), v));
}

// ---- corrupted DICOM series ----

class BrokenSeries : public ::testing::Test {
 protected:
  void SetUp() override {
    core::VolumeGeometry g;
    g.size = {16, 12, 6};
    g.spacing_mm = {0.7, 0.7, 2.0};
    g.origin_mm = {-100, -120, -300};
    ct_ = core::Volume::zeros(g, core::VoxelType::int16);
    ASSERT_TRUE(sim::write_dicom_series(dir_.path().string(), ct_));
    ASSERT_TRUE(read_volume(dir_.path().string()));  // sound before it is broken
  }
  fs::path slice(int k) const {
    char name[32];
    std::snprintf(name, sizeof name, "slice_%03d.dcm", k);
    return dir_ / name;
  }
  template <std::uint16_t G, std::uint16_t E>
  void rewrite(const fs::path& file, const gdcm::Attribute<G, E>& attribute) {
    gdcm::Reader reader;
    reader.SetFileName(file.c_str());
    ASSERT_TRUE(reader.Read());
    reader.GetFile().GetDataSet().Replace(attribute.GetAsDataElement());
    gdcm::Writer writer;
    writer.SetFile(reader.GetFile());
    writer.SetFileName(file.c_str());
    ASSERT_TRUE(writer.Write());
  }
  void move_slice(int k, const Eigen::Vector3d& offset) {
    const Eigen::Vector3d p = ct_.geometry.physical(Eigen::Vector3d(0, 0, k)) + offset;
    gdcm::Attribute<0x0020, 0x0032> position;
    for (unsigned a = 0; a < 3; ++a) position.SetValue(p[a], a);
    rewrite(slice(k), position);
  }
  std::string refused() { return refusal(dir_.path()); }

  TempDir dir_;
  core::Volume ct_;
};

TEST_F(BrokenSeries, TruncatedSliceNamesTheFile) {
  fs::resize_file(slice(3), fs::file_size(slice(3)) - 100);
  const std::string why = refused();
  EXPECT_NE(why.find("slice_003.dcm"), std::string::npos) << why;
  EXPECT_NE(why.find("truncated"), std::string::npos) << why;
}

TEST_F(BrokenSeries, MissingSlice) {
  fs::remove(slice(2));
  const std::string why = refused();
  EXPECT_NE(why.find("missing 1 slice(s) between slice_001.dcm and slice_003.dcm"), std::string::npos) << why;
}

TEST_F(BrokenSeries, DuplicatedSlice) {
  fs::copy_file(slice(2), dir_ / "slice_002_again.dcm");
  const std::string why = refused();
  EXPECT_NE(why.find("same position"), std::string::npos) << why;
  EXPECT_NE(why.find("slice_002"), std::string::npos) << why;
}

TEST_F(BrokenSeries, NonUniformSpacing) {
  move_slice(5, Eigen::Vector3d(0, 0, 0.7));
  const std::string why = refused();
  EXPECT_NE(why.find("non-uniform slice spacing: slice_004.dcm and slice_005.dcm are 2.700 mm apart"),
            std::string::npos)
      << why;
}

TEST_F(BrokenSeries, GantryTiltTag) {
  rewrite(slice(0), gdcm::Attribute<0x0018, 0x1120>{12.5});
  const std::string why = refused();
  EXPECT_NE(why.find("gantry tilted by 12.50 degrees"), std::string::npos) << why;
}

TEST_F(BrokenSeries, SlicesSteppingSidewaysAsATiltedGantryLeavesThem) {
  for (int k = 1; k < 6; ++k) move_slice(k, Eigen::Vector3d(0, 2.0 * k * std::tan(0.1), 0));
  const std::string why = refused();
  EXPECT_NE(why.find("step sideways"), std::string::npos) << why;
  EXPECT_NE(why.find("5.73 degrees"), std::string::npos) << why;
}

TEST_F(BrokenSeries, OneSliceOrientedDifferently) {
  gdcm::Attribute<0x0020, 0x0037> orientation;
  const double cosines[6] = {1, 0, 0, 0, 0.8, 0.6};
  for (unsigned a = 0; a < 6; ++a) orientation.SetValue(cosines[a], a);
  rewrite(slice(4), orientation);
  const std::string why = refused();
  EXPECT_NE(why.find("slice_004.dcm: is oriented differently"), std::string::npos) << why;
}

TEST_F(BrokenSeries, MissingPositionTag) {
  gdcm::Reader reader;
  reader.SetFileName(slice(1).c_str());
  ASSERT_TRUE(reader.Read());
  reader.GetFile().GetDataSet().Remove(gdcm::Tag(0x0020, 0x0032));
  gdcm::Writer writer;
  writer.SetFile(reader.GetFile());
  writer.SetFileName(slice(1).c_str());
  ASSERT_TRUE(writer.Write());
  const std::string why = refused();
  EXPECT_NE(why.find("slice_001.dcm: has no usable Image Position (Patient)"), std::string::npos) << why;
}

TEST_F(BrokenSeries, MetaHeaderThatMakesGdcmAbortIsRefusedAndTheCallerLivesOn) {
  // (0002,0001)'s length made 4 MB, as tests/fuzz/fuzz_volume_files found: Debian's GDCM 3.0
  // fails an assertion and aborts. The read runs in a child process, so this one survives.
  std::fstream f(slice(3), std::ios::binary | std::ios::in | std::ios::out);
  char tag[8] = {};
  f.seekg(144);
  f.read(tag, 8);
  ASSERT_EQ(std::string(tag + 4, 2), "OB");  // the element where the fuzzer found it
  f.seekp(152);
  f.write("\x02\x00\x3f\x00", 4);
  f.close();
  const std::string why = refused();
  EXPECT_NE(why.find(dir_.path().string() + ": is corrupt: the format library reading it stopped"), std::string::npos)
      << why;
  // A text file beside it is judged alone, not by the neighbour that aborts (as in /etc).
  std::ofstream(dir_.path() / "notes.txt") << "not an image\n";
  const std::string text = refusal(dir_.path() / "notes.txt");
  EXPECT_NE(text.find("notes.txt: is not a volume lapnav reads"), std::string::npos) << text;
}

TEST_F(BrokenSeries, LengthThatMakesGdcmAllocateGigabytesIsGivenUpAtTheTimeLimit) {
  // (0008,0016)'s length made 4 GB, as the fuzzer found: GDCM allocates and zeroes what the
  // length claims before it finds the file short, seconds of work the read is not allowed.
  std::fstream f(slice(3), std::ios::binary | std::ios::in | std::ios::out);
  std::vector<char> bytes(512);
  f.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  const std::string tag("\x08\x00\x16\x00", 4);  // implicit VR little endian: tag, 32-bit length
  const auto at = std::search(bytes.begin(), bytes.end(), tag.begin(), tag.end()) - bytes.begin();
  ASSERT_LT(at, 500);
  f.clear();
  f.seekp(at + 4);
  f.write("\x00\x00\x00\xf0", 4);
  f.close();
  VolumeReadOptions options;
  options.time_limit_s = 0.2;
  const auto read = read_volume(dir_.path().string(), options);
  ASSERT_FALSE(read);
  EXPECT_NE(read.error().message.find("reading it took longer than 0.2 s and was given up"), std::string::npos)
      << read.error().message;
  options.time_limit_s = std::nan("");
  EXPECT_FALSE(read_volume(dir_.path().string(), options));
}

TEST_F(BrokenSeries, TwoSeriesAreListedAndOneCanBeChosen) {
  TempDir other;
  sim::DicomSeriesOptions second;
  second.series_uid = "1.2.826.0.1.3680043.8.498.2";
  second.description = "second";
  ASSERT_TRUE(sim::write_dicom_series(other.path().string(), ct_, second));
  for (const auto& e : fs::directory_iterator(other.path()))
    fs::copy_file(e.path(), dir_ / ("b_" + e.path().filename().string()));
  const std::string why = refused();
  EXPECT_NE(
      why.find("holds 2 series; choose one by its UID: 1.2.826.0.1.3680043.8.498.1 (CT 'lapnav synthetic', 6 files); "
               "1.2.826.0.1.3680043.8.498.2 (CT 'second', 6 files)"),
      std::string::npos)
      << why;
  EXPECT_EQ(must_read(dir_.path(), {second.series_uid}).volume.geometry.size[2], 6u);
  EXPECT_NE(refusal(dir_.path(), {"1.2.3"}).find("no series with UID 1.2.3"), std::string::npos);
}

TEST(BrokenFiles, FolderWithoutDicomAndPathsThatAreNotVolumes) {
  TempDir dir;
  std::ofstream(dir / "notes.txt") << "not an image\n";
  EXPECT_NE(refusal(dir.path()).find("holds no DICOM file"), std::string::npos);
  EXPECT_NE(refusal(dir / "notes.txt").find("is not a volume lapnav reads"), std::string::npos);
  EXPECT_NE(refusal(dir / "absent.nrrd").find("does not exist"), std::string::npos);
}

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

TEST(BrokenFiles, NrrdHeadersAndData) {
  TempDir dir;
  const std::string header =
      "NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nspace: left-posterior-superior\n"
      "space directions: (1,0,0) (0,1,0) (0,0,2)\nspace origin: (0,0,0)\nendian: little\nencoding: raw\n";
  write_text(dir / "short.nrrd", header + "\n" + std::string(20, '\0'));  // 48 bytes needed
  EXPECT_NE(refusal(dir / "short.nrrd").find("short.nrrd: NRRD"), std::string::npos);
  write_text(dir / "detached.nhdr", header + "data file: absent.raw\n");
  EXPECT_FALSE(read_volume((dir / "detached.nhdr").string()));
  write_text(dir / "garbage.nrrd", "NRRD0004\ndimension: three\n");
  EXPECT_NE(refusal(dir / "garbage.nrrd").find("garbage.nrrd: NRRD: "), std::string::npos);
  write_text(dir / "4d.nrrd",
             "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 2 2 2 2\nspacings: 1 1 1 1\nencoding: raw\n\n" +
                 std::string(16, '\1'));
  EXPECT_NE(refusal(dir / "4d.nrrd").find("has 4 axes"), std::string::npos);
  write_text(dir / "nospacing.nrrd",
             "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n" + std::string(8, '\1'));
  EXPECT_NE(refusal(dir / "nospacing.nrrd").find("the voxel size is unknown"), std::string::npos);
  write_text(dir / "ok.nrrd", header + "\n" + std::string(48, '\0'));
  EXPECT_TRUE(read_volume((dir / "ok.nrrd").string()));
}

TEST(BrokenFiles, MetaImageAndNiftiTruncated) {
  TempDir dir;
  const core::Volume v = oblique_volume(core::VoxelType::int16);
  ASSERT_TRUE(write_volume((dir / "a.mhd").string(), v));
  fs::resize_file(dir / "a.raw", fs::file_size(dir / "a.raw") / 2);
  EXPECT_NE(refusal(dir / "a.mhd").find("a.mhd: MetaImage: "), std::string::npos);
  fs::remove(dir / "a.raw");
  EXPECT_FALSE(read_volume((dir / "a.mhd").string()));
  ASSERT_TRUE(write_volume((dir / "b.nii").string(), v));
  fs::resize_file(dir / "b.nii", fs::file_size(dir / "b.nii") - 200);
  EXPECT_NE(refusal(dir / "b.nii").find("b.nii: "), std::string::npos);
  write_text(dir / "c.nii", std::string(400, 'x'));
  EXPECT_NE(refusal(dir / "c.nii").find("is not a readable NIfTI-1 file"), std::string::npos);
}

TEST(BrokenFiles, MetaImageKeyThatOverflowsMetaIOIsRefusedAndTheCallerLivesOn) {
  // A header key longer than MetaIO's 255-byte field name, as tests/fuzz/fuzz_volume_files
  // found: ITK 5.2's MetaIO strcpy()s it into the name and glibc's fortify check aborts. The
  // read runs in a child process, so this one survives.
  TempDir dir;
  write_text(dir / "long.mha", "ObjectType = Image\nNDims = 3\n" + std::string(300, 'A') +
                                   " = 1\nDimSize = 2 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n" +
                                   std::string(8, '\0'));
  EXPECT_NE(refusal(dir / "long.mha").find("long.mha: is corrupt: the format library reading it stopped"),
            std::string::npos);
}

TEST(BrokenFiles, NonFiniteVoxelsAreRefusedWithTheirIndex) {
  TempDir dir;
  core::Volume v = oblique_volume(core::VoxelType::float32);
  v.voxels<float>()[v.geometry.linear(2, 1, 3)] = std::nanf("");
  ASSERT_TRUE(write_volume((dir / "nan.nrrd").string(), v));
  EXPECT_NE(refusal(dir / "nan.nrrd").find("voxel (2, 1, 3) is not a number"), std::string::npos);
}

}  // namespace
}  // namespace lapnav::io
