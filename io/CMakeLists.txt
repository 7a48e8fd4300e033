add_library(io src/serial_capture.cpp src/pose_stream.cpp src/plus_sequence.cpp src/png.cpp src/camera_file.cpp src/fiducial_file.cpp src/csv_reader.cpp
            src/volume_file.cpp src/isolated_read.cpp src/dicom_series.cpp src/nrrd_file.cpp src/metaimage_file.cpp
            src/mcap_writer.cpp src/mcap_reader.cpp)
target_include_directories(io PUBLIC include)
target_link_libraries(io PUBLIC core core_calib PRIVATE PNG::PNG ZLIB::ZLIB PkgConfig::ZSTD lapnav::gdcm lapnav::itk_formats io_nifti)
# Apart: ITK's include folder carries its own nifti1_io.h and znzlib.h, which must not stand in
# for nifticlib's.
add_library(io_nifti STATIC src/nifti_file.cpp)
target_include_directories(io_nifti PRIVATE include)
target_link_libraries(io_nifti PUBLIC core PRIVATE lapnav::nifti)
