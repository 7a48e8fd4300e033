// NIfTI-1 (https://nifti.nimh.nih.gov/nifti-1) through nifticlib. NIfTI's world is RAS; lapnav's
// is LPS, so x and y are negated both ways:  M_lps = diag(-1, -1, 1) M_ras.
// Reading takes the sform where it is set, else the qform, else the voxel sizes alone (the old
// ANALYZE way, said in a warning); scl_slope and scl_inter, when they change the values, are
// applied into float voxels. Writing sets both sform and qform (scanner anatomy).
#include <nifti1_io.h>

#include <Eigen/Core>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string_view>

#include "volume_formats.hpp"

namespace lapnav::io::detail {
namespace {

using NiftiPointer = std::unique_ptr<nifti_image, void (*)(nifti_image*)>;
const Eigen::Vector3d ras_to_lps(-1, -1, 1);

std::optional<core::VoxelType> voxel_type(int datatype) {
  switch (datatype) {
    case DT_UINT8: return core::VoxelType::uint8;
    case DT_INT8: return core::VoxelType::int8;
    case DT_UINT16: return core::VoxelType::uint16;
    case DT_INT16: return core::VoxelType::int16;
    case DT_UINT32: return core::VoxelType::uint32;
    case DT_INT32: return core::VoxelType::int32;
    case DT_FLOAT32: return core::VoxelType::float32;
    case DT_FLOAT64: return core::VoxelType::float32;  // kept as float, with a warning
    default: return std::nullopt;
  }
}

int datatype_of(core::VoxelType t) {
  switch (t) {
    case core::VoxelType::uint8: return DT_UINT8;
    case core::VoxelType::int8: return DT_INT8;
    case core::VoxelType::uint16: return DT_UINT16;
    case core::VoxelType::int16: return DT_INT16;
    case core::VoxelType::uint32: return DT_UINT32;
    case core::VoxelType::int32: return DT_INT32;
    case core::VoxelType::float32: return DT_FLOAT32;
  }
  return DT_UNKNOWN;
}

template <class T>
void rescale_into(const void* source, std::span<float> out, double slope, double intercept) {
  const T* s = static_cast<const T*>(source);
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = static_cast<float>(slope * static_cast<double>(s[i]) + intercept);
}

void rescale(const nifti_image& n, std::span<float> out, double slope, double intercept) {
  switch (n.datatype) {
    case DT_UINT8: return rescale_into<std::uint8_t>(n.data, out, slope, intercept);
    case DT_INT8: return rescale_into<std::int8_t>(n.data, out, slope, intercept);
    case DT_UINT16: return rescale_into<std::uint16_t>(n.data, out, slope, intercept);
    case DT_INT16: return rescale_into<std::int16_t>(n.data, out, slope, intercept);
    case DT_UINT32: return rescale_into<std::uint32_t>(n.data, out, slope, intercept);
    case DT_INT32: return rescale_into<std::int32_t>(n.data, out, slope, intercept);
    case DT_FLOAT32: return rescale_into<float>(n.data, out, slope, intercept);
    default: return rescale_into<double>(n.data, out, slope, intercept);
  }
}

// nifticlib fills voxel data that stops short of the header's size with zeros and carries on
// (with a warning at a higher debug level), so the data file's size is checked here: at least
// vox_offset plus the voxel bytes; for gzip, the uncompressed size its trailer records (RFC
// 1952: ISIZE, little-endian, mod 2^32).
bool whole_on_disk(const nifti_image& n) {
  const std::uint64_t needed =
      static_cast<std::uint64_t>(n.iname_offset) + n.nvox * static_cast<std::uint64_t>(n.nbyper);
  std::error_code ec;
  const std::uint64_t size = std::filesystem::file_size(n.iname, ec);
  if (ec) return false;
  if (!std::string_view(n.iname).ends_with(".gz")) return size >= needed;
  std::ifstream in(n.iname, std::ios::binary);
  unsigned char trailer[4] = {};
  in.seekg(-4, std::ios::end);
  in.read(reinterpret_cast<char*>(trailer), 4);
  const std::uint32_t isize =
      trailer[0] | trailer[1] << 8 | trailer[2] << 16 | static_cast<std::uint32_t>(trailer[3]) << 24;
  return in.gcount() == 4 && isize == static_cast<std::uint32_t>(needed);
}

}  // namespace

core::Result<VolumeFile> read_nifti(const std::string& path) {
  nifti_set_debug_level(0);  // lapnav says what was wrong, in one sentence
  NiftiPointer nifti(nifti_image_read(path.c_str(), 0), nifti_image_free);  // the header alone first
  if (!nifti) return core::invalid(path, "is not a readable NIfTI-1 file");
  nifti_image& n = *nifti;
  if (n.ndim < 2 || n.ndim > 7) return core::invalid(path, "has " + std::to_string(n.ndim) + " axes; a volume has 3");
  for (int a = 4; a <= n.ndim; ++a)
    if (n.dim[a] != 1)
      return core::invalid(
          path, "has " + std::to_string(n.ndim) + " axes; a volume has 3 (time series and vectors are not supported)");
  const std::optional<core::VoxelType> stored = voxel_type(n.datatype);
  if (!stored)
    return core::invalid(
        path,
        std::string("holds ").append(nifti_datatype_string(n.datatype)).append(" voxels, which lapnav does not read"));
  VolumeFile out;
  out.format = "NIfTI";
  core::VolumeGeometry g;
  g.size = {static_cast<std::size_t>(std::max(n.nx, 0)), static_cast<std::size_t>(std::max(n.ny, 1)),
            static_cast<std::size_t>(std::max(n.nz, 1))};
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const mat44* transform = n.sform_code > 0 ? &n.sto_xyz : n.qform_code > 0 ? &n.qto_xyz : nullptr;
  if (transform) {
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = transform->m[r][c];
    m.topRows<3>() = ras_to_lps.asDiagonal() * m.topRows<3>();
    for (int a = 0; a < 3; ++a) {
      g.spacing_mm[a] = m.col(a).head<3>().norm();
      if (g.spacing_mm[a] > 0) g.direction.col(a) = m.col(a).head<3>() / g.spacing_mm[a];
    }
    g.origin_mm = m.col(3).head<3>();
  } else {
    g.spacing_mm = Eigen::Vector3d(n.dx, n.dy, n.dz);
    out.warnings.push_back("it gives neither sform nor qform: the axes are taken as L, P, S and the origin as 0");
  }
  if (n.ndim == 2) out.warnings.push_back("it is 2D: read as one slice");
  if (const auto why = g.invalid()) return core::invalid(path, *why);
  if (!whole_on_disk(n) || nifti_image_load(&n) < 0) return core::invalid(path, std::string("NIfTI: ") + truncated);
  const bool rescaled = n.scl_slope != 0 && (n.scl_slope != 1 || n.scl_inter != 0);
  if (n.datatype == DT_FLOAT64) out.warnings.push_back("its doubles are kept as floats (7 significant digits)");
  if (rescaled || n.datatype == DT_FLOAT64) {
    out.volume = core::Volume::zeros(g, core::VoxelType::float32);
    rescale(n, out.volume.voxels<float>(), rescaled ? n.scl_slope : 1, rescaled ? n.scl_inter : 0);
  } else {
    out.volume = core::Volume::zeros(g, *stored);
    if (n.nvox * static_cast<std::size_t>(n.nbyper) != out.volume.data.size())
      return core::invalid(path, "holds a different number of voxels from its sizes");
    std::memcpy(out.volume.data.data(), n.data, out.volume.data.size());
  }
  return out;
}

core::Status write_nifti(const std::string& path, const core::Volume& volume) {
  nifti_set_debug_level(0);
  const core::VolumeGeometry& g = volume.geometry;
  const int dims[8] = {
      3, static_cast<int>(g.size[0]), static_cast<int>(g.size[1]), static_cast<int>(g.size[2]), 1, 1, 1, 1};
  NiftiPointer nifti(nifti_make_new_nim(dims, datatype_of(volume.type), 0), nifti_image_free);
  if (!nifti) return core::invalid(path, "cannot be written as NIfTI");
  nifti_image& n = *nifti;
  Eigen::Matrix4d m = g.index_to_physical();
  m.topRows<3>() = ras_to_lps.asDiagonal() * m.topRows<3>();  // the same flip takes LPS back to RAS
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) n.sto_xyz.m[r][c] = static_cast<float>(m(r, c));
  n.sform_code = n.qform_code = NIFTI_XFORM_SCANNER_ANAT;
  n.qto_xyz = n.sto_xyz;
  float dx = 0, dy = 0, dz = 0;
  nifti_mat44_to_quatern(n.sto_xyz, &n.quatern_b, &n.quatern_c, &n.quatern_d, &n.qoffset_x, &n.qoffset_y, &n.qoffset_z,
                         &dx, &dy, &dz, &n.qfac);
  n.dx = n.pixdim[1] = static_cast<float>(g.spacing_mm[0]);
  n.dy = n.pixdim[2] = static_cast<float>(g.spacing_mm[1]);
  n.dz = n.pixdim[3] = static_cast<float>(g.spacing_mm[2]);
  n.xyz_units = NIFTI_UNITS_MM;
  if (nifti_set_filenames(&n, path.c_str(), 0, 1))
    return core::invalid(path, "is not a NIfTI file name (.nii or .nii.gz)");
  n.data = const_cast<std::byte*>(volume.data.data());
  nifti_image_write(&n);  // says nothing of failure: the header is read back instead
  n.data = nullptr;       // the voxels stay the volume's
  const NiftiPointer back(nifti_image_read(path.c_str(), 0), nifti_image_free);
  if (!back || back->nvox != g.voxel_count()) return core::invalid(path, "cannot be written as NIfTI");
  return {};
}

}  // namespace lapnav::io::detail
