#include "lapnav/sim/dicom_writer.hpp"

#include <gdcmAttribute.h>
#include <gdcmImageWriter.h>
#include <gdcmUIDGenerator.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

namespace lapnav::sim {

core::Status write_dicom_series(const std::string& folder, const core::Volume& ct, const DicomSeriesOptions& options) {
  if (ct.type != core::VoxelType::int16)
    return core::invalid("a synthetic DICOM series is written from an int16 volume");
  const core::VolumeGeometry& g = ct.geometry;
  const auto voxels = ct.voxels<std::int16_t>();
  const std::size_t pixels = g.size[0] * g.size[1];
  const std::string study_uid = options.series_uid + ".1", frame_uid = options.series_uid + ".2";
  for (std::size_t k = 0; k < g.size[2]; ++k) {
    gdcm::ImageWriter writer;
    gdcm::Image& image = writer.GetImage();
    image.SetNumberOfDimensions(2);
    image.SetDimension(0, static_cast<unsigned>(g.size[0]));
    image.SetDimension(1, static_cast<unsigned>(g.size[1]));
    gdcm::PixelFormat format(gdcm::PixelFormat::UINT16);
    format.SetBitsStored(12);  // as CT scanners store it: 0..4095, HU = stored + intercept
    format.SetHighBit(11);
    image.SetPixelFormat(format);
    image.SetPhotometricInterpretation(gdcm::PhotometricInterpretation::MONOCHROME2);
    const Eigen::Vector3d origin = g.physical(Eigen::Vector3d(0, 0, static_cast<double>(k)));
    for (unsigned a = 0; a < 3; ++a) image.SetOrigin(a, origin[a]);
    const double cosines[6] = {g.direction(0, 0), g.direction(1, 0), g.direction(2, 0),
                               g.direction(0, 1), g.direction(1, 1), g.direction(2, 1)};
    image.SetDirectionCosines(cosines);
    image.SetSpacing(0, g.spacing_mm[0]);  // between columns
    image.SetSpacing(1, g.spacing_mm[1]);  // between rows
    image.SetIntercept(options.intercept);
    image.SetSlope(1);
    std::vector<std::uint16_t> stored(pixels);
    for (std::size_t p = 0; p < pixels; ++p) {
      const double value = voxels[p + pixels * k] - options.intercept;
      if (value < 0 || value > 4095)
        return core::invalid("a voxel lies outside the 12 bits above the series' Rescale Intercept");
      stored[p] = static_cast<std::uint16_t>(value);
    }
    gdcm::DataElement pixel_data(gdcm::Tag(0x7fe0, 0x0010));
    pixel_data.SetByteValue(reinterpret_cast<const char*>(stored.data()),
                            static_cast<std::uint32_t>(stored.size() * 2));
    image.SetDataElement(pixel_data);

    gdcm::DataSet& ds = writer.GetFile().GetDataSet();
    gdcm::Attribute<0x0008, 0x0016> sop_class;
    sop_class.SetValue(gdcm::MediaStorage::GetMSString(gdcm::MediaStorage::CTImageStorage));
    ds.Replace(sop_class.GetAsDataElement());
    gdcm::Attribute<0x0028, 0x0004> photometric{"MONOCHROME2"};
    ds.Replace(photometric.GetAsDataElement());
    gdcm::Attribute<0x0008, 0x0060> modality{"CT"};
    ds.Replace(modality.GetAsDataElement());
    gdcm::Attribute<0x0008, 0x103e> description{options.description.c_str()};
    ds.Replace(description.GetAsDataElement());
    gdcm::Attribute<0x0020, 0x000d> study{study_uid.c_str()};
    ds.Replace(study.GetAsDataElement());
    gdcm::Attribute<0x0020, 0x000e> series{options.series_uid.c_str()};
    ds.Replace(series.GetAsDataElement());
    gdcm::Attribute<0x0020, 0x0052> frame{frame_uid.c_str()};
    ds.Replace(frame.GetAsDataElement());
    gdcm::Attribute<0x0020, 0x0013> instance{static_cast<int>(k + 1)};
    ds.Replace(instance.GetAsDataElement());
    gdcm::Attribute<0x0028, 0x1054> rescale_type{"HU"};
    ds.Replace(rescale_type.GetAsDataElement());
    gdcm::Attribute<0x0018, 0x0050> thickness{g.spacing_mm[2]};
    ds.Replace(thickness.GetAsDataElement());

    char name[32];
    std::snprintf(name, sizeof name, "slice_%03zu.dcm", options.reverse_file_order ? g.size[2] - 1 - k : k);
    writer.SetFileName((std::filesystem::path(folder) / name).c_str());
    if (!writer.Write()) return core::invalid(folder + "/" + name + ": cannot be written");
  }
  return {};
}

}  // namespace lapnav::sim
