// NRRD (http://teem.sourceforge.net/nrrd/format.html) through NrrdIO, ITK's build of Teem's
// reader and writer: the library parses the header, finds detached data files (including
// `data file: name.%d first last step` lists), decodes and byte-swaps; the geometry is read
// here (ITK's own NRRD reader refuses `spacings` with a `space`, which VTK's headsq has):
//   space directions (per axis)  -> spacing = |v|, direction = v / |v|, origin = space origin;
//   spacings only                -> axis-aligned, origin 0 (with a warning when a space is named);
//   space RAS or LAS             -> flipped into LPS.
#include <NrrdIO.h>

#include <cmath>
#include <cstring>
#include <memory>

#include "lapnav/core/sentence.hpp"
#include "volume_formats.hpp"

namespace lapnav::io::detail {
namespace {

// NrrdIO's error stack as one line: its last entry says what was wrong.
std::string nrrd_error() {
  char* text = biffGetDone(NRRD);
  std::string all = text ? text : "unknown NRRD error";
  free(text);
  while (!all.empty() && (all.back() == '\n' || all.back() == ' ')) all.pop_back();
  const std::size_t line = all.rfind('\n');
  std::string last = line == std::string::npos ? all : all.substr(line + 1);
  // "[nrrd] _nrrdReadNrrdParseField: what" -> "what"
  if (const std::size_t name = last.find(": "); last.starts_with("[") && name != std::string::npos)
    last = last.substr(name + 2);
  return last;
}

int nrrd_type_of(core::VoxelType t) {
  switch (t) {
    case core::VoxelType::int8: return nrrdTypeChar;
    case core::VoxelType::uint8: return nrrdTypeUChar;
    case core::VoxelType::int16: return nrrdTypeShort;
    case core::VoxelType::uint16: return nrrdTypeUShort;
    case core::VoxelType::int32: return nrrdTypeInt;
    case core::VoxelType::uint32: return nrrdTypeUInt;
    case core::VoxelType::float32: return nrrdTypeFloat;
  }
  return nrrdTypeUnknown;
}

std::optional<core::VoxelType> voxel_type(int nrrd_type, std::vector<std::string>& warnings) {
  switch (nrrd_type) {
    case nrrdTypeChar: return core::VoxelType::int8;
    case nrrdTypeUChar: return core::VoxelType::uint8;
    case nrrdTypeShort: return core::VoxelType::int16;
    case nrrdTypeUShort: return core::VoxelType::uint16;
    case nrrdTypeInt: return core::VoxelType::int32;
    case nrrdTypeUInt: return core::VoxelType::uint32;
    case nrrdTypeFloat: return core::VoxelType::float32;
    case nrrdTypeDouble:
      warnings.push_back("its doubles are kept as floats (7 significant digits)");
      return core::VoxelType::float32;
    default: return std::nullopt;
  }
}

using NrrdPointer = std::unique_ptr<Nrrd, Nrrd* (*)(Nrrd*)>;

core::Result<NrrdPointer> load(const std::string& path, bool header_only) {
  NrrdPointer nrrd(nrrdNew(), nrrdNuke);
  const std::unique_ptr<NrrdIoState, NrrdIoState* (*)(NrrdIoState*)> io(nrrdIoStateNew(), nrrdIoStateNix);
  nrrdIoStateSet(io.get(), nrrdIoStateSkipData, header_only);
  if (nrrdLoad(nrrd.get(), path.c_str(), io.get())) return core::invalid(path, "NRRD: " + nrrd_error());
  return nrrd;
}

}  // namespace

core::Result<VolumeFile> read_nrrd(const std::string& path) {
  // The header alone first: sizes a corrupt header claims must not be allocated.
  auto header = load(path, true);
  if (!header) return header.error();
  if (header.value()->dim == 3 || header.value()->dim == 2) {
    core::VolumeGeometry sizes;
    sizes.size = {1, 1, 1};
    for (unsigned a = 0; a < header.value()->dim; ++a) sizes.size[a] = header.value()->axis[a].size;
    if (const auto why = sizes.invalid()) return core::invalid(path, *why);
  }
  auto loaded = load(path, false);
  if (!loaded) return loaded.error();
  const Nrrd& n = *loaded.value();
  VolumeFile out;
  out.format = "NRRD";
  if (n.dim != 3 && n.dim != 2)
    return core::invalid(
        path, "has " + std::to_string(n.dim) + " axes; a volume has 3 (vector, colour or time axes are not supported)");
  const std::optional<core::VoxelType> type = voxel_type(n.type, out.warnings);
  if (!type)
    return core::invalid(
        path, std::string("holds ").append(airEnumStr(nrrdType, n.type)).append(" voxels, which lapnav does not read"));

  core::VolumeGeometry g;
  g.size = {1, 1, 1};
  const bool anatomical = n.space == nrrdSpaceLeftPosteriorSuperior || n.space == nrrdSpaceRightAnteriorSuperior ||
                          n.space == nrrdSpaceLeftAnteriorSuperior || n.space == nrrdSpaceScannerXYZ;
  if (n.space != nrrdSpaceUnknown && !anatomical && n.spaceDim != 3)
    return core::invalid(
        path, std::string("is in the space '").append(airEnumStr(nrrdSpace, n.space)).append("', which is not 3D"));
  bool warned_no_directions = false;
  for (unsigned a = 0; a < n.dim; ++a) {
    g.size[a] = n.axis[a].size;
    double spacing = 0, direction[NRRD_SPACE_DIM_MAX];
    switch (nrrdSpacingCalculate(&n, a, &spacing, direction)) {
      case nrrdSpacingStatusDirection:
        g.spacing_mm[a] = spacing;
        g.direction.col(a) = Eigen::Vector3d(direction[0], direction[1], direction[2]);
        break;
      case nrrdSpacingStatusScalarWithSpace:
        if (!warned_no_directions)
          out.warnings.push_back(
              std::string("it gives 'spacings' with the space '")
                  .append(airEnumStr(nrrdSpace, n.space))
                  .append("' but no 'space directions': the axes are taken as L, P, S and the origin as 0"));
        warned_no_directions = true;
        [[fallthrough]];
      case nrrdSpacingStatusScalarNoSpace: g.spacing_mm[a] = spacing; break;
      default:
        return core::invalid(path, "axis " + std::to_string(a) +
                                       " has neither 'space directions' nor 'spacings': the voxel size is unknown");
    }
  }
  if (n.dim == 2) out.warnings.push_back("it is 2D: read as one slice 1 mm thick");
  if (n.spaceDim == 3) {
    double origin[NRRD_SPACE_DIM_MAX];
    if (nrrdSpaceOriginGet(&n, origin) == 3 && std::isfinite(origin[0]))
      g.origin_mm = Eigen::Vector3d(origin[0], origin[1], origin[2]);
  }
  if (n.space == nrrdSpaceRightAnteriorSuperior || n.space == nrrdSpaceLeftAnteriorSuperior) {
    const Eigen::Vector3d flip(n.space == nrrdSpaceRightAnteriorSuperior ? -1 : 1, -1, 1);
    g.origin_mm = flip.asDiagonal() * g.origin_mm;
    g.direction = flip.asDiagonal() * g.direction;
  } else if (n.space != nrrdSpaceUnknown && !anatomical && n.spaceDim == 3 && !warned_no_directions) {
    out.warnings.push_back(std::string("its space '")
                               .append(airEnumStr(nrrdSpace, n.space))
                               .append("' names no patient axes: taken as LPS"));
  }
  out.volume = core::Volume::zeros(g, *type);
  const std::size_t count = nrrdElementNumber(&n);
  if (count != g.voxel_count()) return core::invalid(path, "holds a different number of voxels from its sizes");
  if (n.type == nrrdTypeDouble) {
    auto voxels = out.volume.voxels<float>();
    const auto* source = static_cast<const double*>(n.data);
    for (std::size_t i = 0; i < count; ++i) voxels[i] = static_cast<float>(source[i]);
  } else {
    std::memcpy(out.volume.data.data(), n.data, out.volume.data.size());
  }
  return out;
}

// Attached (.nrrd) or detached (.nhdr beside a .raw, which NrrdIO names), raw encoding, in
// LPS with per-axis space directions (direction * spacing) and the space origin.
core::Status write_nrrd(const std::string& path, const core::Volume& volume) {
  const core::VolumeGeometry& g = volume.geometry;
  const std::unique_ptr<Nrrd, Nrrd* (*)(Nrrd*)> nrrd(nrrdNew(), nrrdNix);  // Nix: the voxels stay the volume's
  std::size_t sizes[3] = {g.size[0], g.size[1], g.size[2]};
  if (nrrdWrap_nva(nrrd.get(), const_cast<std::byte*>(volume.data.data()), nrrd_type_of(volume.type), 3, sizes) ||
      nrrdSpaceSet(nrrd.get(), nrrdSpaceLeftPosteriorSuperior))
    return core::invalid(path, "cannot be written as NRRD: " + nrrd_error());
  double origin[NRRD_SPACE_DIM_MAX] = {g.origin_mm.x(), g.origin_mm.y(), g.origin_mm.z()};
  nrrdSpaceOriginSet(nrrd.get(), origin);
  for (unsigned a = 0; a < 3; ++a) {
    for (unsigned r = 0; r < 3; ++r) nrrd->axis[a].spaceDirection[r] = g.direction(r, a) * g.spacing_mm[a];
    nrrd->axis[a].kind = nrrdKindDomain;
    nrrd->axis[a].center = nrrdCenterCell;
  }
  const std::unique_ptr<NrrdIoState, NrrdIoState* (*)(NrrdIoState*)> io(nrrdIoStateNew(), nrrdIoStateNix);
  nrrdIoStateEncodingSet(io.get(), nrrdEncodingRaw);
  if (nrrdSave(path.c_str(), nrrd.get(), io.get()))
    return core::invalid(path, "cannot be written as NRRD: " + nrrd_error());
  return {};
}

}  // namespace lapnav::io::detail
